"""Benchmark: speed against accuracy, pyrad rpict and Radiance's rpict side by side (a script,
not a test; issue 16 item 3).

    python benchmarks/speed_accuracy.py [--quick] [--repeat N] [--seeds N] [--size N]
                                        [--cache DIR] [--out DIR] [--scenes a,b]
                                        [--methods a,b] [--append | --redraw]

For each scene and each method and setting, both engines (on probeseq, pyrad alone for the
methods Radiance lacks) render the same picture (--size,
default 256x256, -vf camera.vp, so 256x171) in fresh processes, alternately, --repeat times
(default 3) with a fresh random seed each time (-u+), --seeds times (default 5) at each
method's spread setting (the tutorial's cache settings; no cache -ad 64); each render's
wall time (the whole command, pyrad's start-up included) and its RMS relative error against a
converged reference after the 128x128 reduction (radcompare's measure, tests/picture_compare.py;
the render reduced to exactly the reference's reduced size, as benchmarks/bench_ambient.py
does). A point of the chart is the median time and median error of its repeats; the spread of
the errors over the seeds (min-max) is its error bar and a column of the table. Whether
pyrad's spread over the seeds (the errors' standard deviation) is above Radiance's is decided
by tests/seed_statistics.compare_spreads: an F test at compare_means' 0.135 % level, which with
five seeds each calls a ratio above only beyond x6.8 (equal engines reach x2.5 one time in
twenty); benchmarks/seed_spread.py measures one setting with as many seeds as it takes. A
start-up time (an 8x8 -ab 0 picture) is measured per scene and engine.

Scenes (SCENES):
  traditional  the tutorial with its light source (scenes/scene.rad), -ab 1
  overcast     the tutorial's IBL scene lit by Radiance's overcast probe (tests/ibl_probe.py)
  sunny        the same lit by a clear sky with its sun inside the probe (gensky +s,
               SUNNY_GENSKY; make_sunny_probe)
  probeseq     the probe-sequence ground truth (scenes/probeseq/make_dataset.py: a yard whose
               slatted fence throws bars of sun across a path of probes; virtual objects lit
               by the probes only), its own reference, settings and measure (below)

Methods (METHODS), the tutorial's other settings (-ab 1 -ar 5000 -st 0 -ss 1 -lw 0 -lr 8):
  cache        the irradiance cache at a ladder of -aa/-ad/-as (the tutorial's among them)
  no cache     -aa 0 at a ladder of -ad
  mksource     the cache ladder on `pyrad mksource`'s scene: the probe's sun pulled out as
               distant light sources (sunny scene only; mksource_scene below)

The probeseq scene (stage_probeseq; the dataset's functions through bench_probeseq.py): 81
angular-map probes of 256x256 along the straight path (made once in --cache, kept while
yard.rad and their settings are the same: about a minute), the objects (objects.rad) lit by
them, rendered at --size x --size (its camera is square: 256x256 by default, 160x160 with
--quick; the dataset's own renders are 256x256 too) with the dataset's settings (-ps 1 -ab 1
-av 0.8 -dj 1, -ar 5000) and each ladder's -aa -ad -as. Its methods (PROBESEQ_METHODS), one
curve each: the single central probe (colorpict) at the cache and no-cache ladders, by both
engines; pyrad only (Radiance has neither probeseq nor probesource): the sequence's
projection at both ladders, nearest at the tutorial's cache point, --diffuse-preview sh and
voronoi (one point each; `pyrad probeseq precompute` once beforehand, its time noted), and
`pyrad mksource`'s scene of the sequence at the cache ladder (the sun a distant source looked
up along the path, the residual sequence for the ambient rays; mksource's time noted once).
Its reference is the dataset's: the objects in the real yard (make_dataset.reference_picture,
pyrad, 512x512 -aa 0 -ad 1024, -aE the ground and the fence; PROBESEQ_REFERENCE), made once
and kept under a key of the scene files and the settings, and Radiance's render at the same
settings is compared with it (the engines' references differ by 0.035 RMS). Its error is the
dataset's: radcompare's RMS over the reduced pixels wholly object (make_dataset.object_rms;
the probes cannot know the objects' shadows on the ground, a floor under every method near
0.08). 109 renders, 28 of them Radiance's, at 256x256: 16.2 minutes measured on a 2-core
machine busy with other work (load 5-7) once the dataset was cached (the dataset and the two
references first, once: about 3.5 minutes); with --quick 160x160, 42 renders, about 5
minutes (7.9 with the dataset).

The reference: Radiance, no cache (-aa 0 -ad 256 -as 0 -lw 1e-4 -ss 8, 6x supersampled, its
direct part 16x; REFERENCE_*), made once and kept in --cache
(default ~/.cache/pyrad-speed-accuracy) keyed by the scene files' contents and the settings;
pyrad's own converged render at the same settings is made once too and its difference from
the reference reported. For the sunny scene neither engine converges with the sun in the
probe (a 256-ray hemisphere finds a 6e-4 sr spot about once in 30), so the reference is the
same sky split the way a renderer can converge it: the probe without the sun (-dv-) plus the
sun as a distant light source; see sunny_reference_scene for what that leaves out.

Outputs in --out (default benchmarks/results/): speed_accuracy.png (one panel per scene, log
time against log error, one curve per engine and method), speed_accuracy.md (the tables,
the machine, the summary; a method only pyrad renders has "—" in Radiance's columns) and
speed_accuracy.json (every render). --append adds this run's scenes and methods to --out's
JSON (e.g. `--scenes probeseq --append`) and redraws from the whole; --redraw only redraws.
--quick: 160x160, two points a curve, two repeats, three seeds (about 5 minutes on a quiet
2-core machine once the references are cached, and 5 more for probeseq; the references, six
renders a scene, take about 15 minutes a scene on a busy one). matplotlib draws the chart
(pip install -e '.[bench]').
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "benchmarks"))

import bench_probeseq as bp                      # noqa: E402  (its make_dataset: bp.md)
import ibl_probe as ibl                          # noqa: E402  (tests/: probe, settings)
import picture_compare as pc                     # noqa: E402
import seed_statistics                           # noqa: E402
import timing                                    # noqa: E402
from bench_ambient import reduce_like             # noqa: E402
from pyrad.api import option_words             # noqa: E402
from pyrad.commands.demo import PROBE_FLIP, PROBE_VIEW, scene_with_probe  # noqa: E402

md = bp.md                                       # scenes/probeseq/make_dataset.py

SCENES_DIR = REPO / "scenes"
DEFAULT_CACHE = Path.home() / ".cache" / "pyrad-speed-accuracy"
DEFAULT_OUT = REPO / "benchmarks" / "results"

# Everything but the ambient accuracy settings is the tutorial's (scenes/commands.sh).
COMMON = ["-ab", "1", "-ar", "5000", "-st", "0", "-ss", "1", "-lw", "0", "-lr", "8"]
REF_SIZE = 128              # the reference's final size (128x85 for the tutorial's view)
# The converged reference: no irradiance cache, Russian roulette practically off, dense
# specular sampling (tests/ibl_probe.py's CONVERGED_AMBIENT, but 6x supersampled at -ad 256
# rather than 3x at -ad 1024: the same 9216 ambient rays an output pixel). The light source's
# images in the steel and crystal balls are a few hundredths of an output pixel, found or
# missed by chance by a render's pixel rays however converged its ambient light (measured:
# two engines' 6x references differed by 0.14 RMS on the traditional scene, all of it 1% of
# the pixels, 0.022 RMS without them). So the reference is the sum of two parts, each
# reduced to 128 by the comparison rule (a linear filter; -r 1 is in output pixels, the same
# kernel for every picture): the direct and specular part, -ab 0 at DIRECT_SUPERSAMPLE x (256
# rays an output pixel find those images in proportion to their size), plus the ambient
# part, the -ab 1 render less an -ab 0 render of the same pixel rays (-pj 0: no jitter, so
# the two find the same images and they cancel).
REFERENCE_SUPERSAMPLE = 6
DIRECT_SUPERSAMPLE = 16
REFERENCE_AMBIENT = ["-ab", "1", "-aa", "0", "-ad", "256", "-as", "0", "-lw", "1e-4", "-ss", "8",
                     "-st", "0", "-lr", "8"]
REFERENCE_PARTS = {          # name: (-ab, supersampling, pixel jitter), sign in the sum
    "ambient_ab1": (("1", REFERENCE_SUPERSAMPLE, "0"), 1),
    "ambient_ab0": (("0", REFERENCE_SUPERSAMPLE, "0"), -1),
    "direct": (("0", DIRECT_SUPERSAMPLE, "0.67"), 1),
}


@dataclass(frozen=True)
class Ladder:
    """One method's settings, cheapest first: each entry is a list of rpict words."""

    family: str
    full: tuple
    quick: tuple
    spread: list          # the setting rendered with --seeds seeds (its spread is reported)


def cache_point(aa: float, ad: int, as_: int) -> list[str]:
    return ["-aa", str(aa), "-ad", str(ad), "-as", str(as_)]


def no_cache_point(ad: int) -> list[str]:
    return ["-aa", "0", "-ad", str(ad), "-as", "0"]


TUTORIAL_POINT = cache_point(0.08, 128, 64)
METHODS = (
    Ladder("cache",
           full=(cache_point(0.2, 32, 16), cache_point(0.12, 64, 32), TUTORIAL_POINT,
                 cache_point(0.06, 192, 96)),
           quick=(cache_point(0.15, 64, 32), TUTORIAL_POINT), spread=TUTORIAL_POINT),
    Ladder("no cache",
           full=tuple(no_cache_point(ad) for ad in (16, 32, 64, 128)),
           quick=(no_cache_point(16), no_cache_point(64)), spread=no_cache_point(64)),
)

# The sunny probe's sky: gensky's clear sky with its sun (+s), sun 35 degrees up in the
# south-east, behind the tutorial camera's left shoulder (the camera looks west), so the balls'
# lit sides and shadows are in view. gensky's axes: x east, y north, z up.
SUNNY_GENSKY = ["-ang", "35", "-45", "+s"]
SKY_GLOWS = "\n" + ibl.SKY_GLOWS
SUN_SAMPLES = 4096           # directions over the sun's disc to spread its energy


# ---------------------------------------------------------------------------------------------
# scenes
@dataclass
class Staged:
    """A scene ready to render: a directory with everything a render reads; the octrees the
    methods render (pyrad's and Radiance's) and the reference's scene (the same file except
    for the sunny scene)."""

    name: str
    title: str
    work: Path
    scene_file: str
    reference_file: str
    notes: list = field(default_factory=list)
    start_up: dict = field(default_factory=dict)
    mksource_file: str | None = None
    # a scene of its own kind (probeseq): its methods, each (Ladder, {engine: scene file}),
    # the words every render of it shares instead of COMMON, and its error measure (picture
    # -> {"rms", "max"}) instead of compare_arrays over the whole picture
    methods: list | None = None
    common: list = field(default_factory=lambda: list(COMMON))
    error: object = None


def stage_traditional(oracle, work: Path) -> Staged:
    for name in ("scene.rad", "camera.vp"):
        shutil.copyfile(SCENES_DIR / name, work / name)
    return Staged("traditional", "tutorial, light source (scene.rad)", work, "scene.rad",
                  "scene.rad")


def stage_overcast(oracle, work: Path) -> Staged:
    scene = ibl.stage_ibl_scene(oracle, work)
    return Staged("overcast", "tutorial IBL, overcast probe", work, scene.name, scene.name)


def stage_sunny(oracle, work: Path) -> Staged:
    """The sunny probe (sun inside) and its split reference scene; see make_sunny_probe."""
    shutil.copyfile(SCENES_DIR / "camera.vp", work / "camera.vp")
    sun = make_sunny_probe(oracle, work)
    ibl_text = (SCENES_DIR / "scene_ibl.rad").read_text()
    (work / "scene_sunny.rad").write_text(scene_with_probe(ibl_text, "sunny_probe.hdr"))
    (work / "scene_sunny_split.rad").write_text(sunny_reference_scene(ibl_text, sun))
    staged = Staged("sunny", "tutorial IBL, sunny probe (sun inside)", work, "scene_sunny.rad",
                    "scene_sunny_split.rad")
    staged.notes.append(
        f"sun: gensky {' '.join(SUNNY_GENSKY)}, radiance {sun.radiance:.4g}, "
        f"{sun.solid_angle:.3g} sr, spread over {sun.pixels} probe pixels of 512x512")
    return staged


@dataclass(frozen=True)
class Sun:
    direction: tuple         # tutorial world (y up)
    radiance: float          # gensky's `light solar` value (grey)
    solid_angle: float
    pixels: int = 0


def gensky_sun(oracle, work: Path) -> Sun:
    """gensky's sun for SUNNY_GENSKY: its radiance and direction, turned into the tutorial's
    world (pyrad demo's probe frame: sky = (x, -z, y) of the tutorial, so tutorial =
    (sky x, sky z, -sky y))."""
    text = oracle.run("gensky", *SUNNY_GENSKY).stdout.decode()
    words = text.split("solar source sun")[1].split()
    sx, sy, sz, angle = map(float, words[3:7])
    radiance = float(text.split("void light solar")[1].split()[3])
    omega = 2 * math.pi * (1 - math.cos(math.radians(angle / 2)))
    return Sun((sx, sz, -sy), radiance, omega)


def make_sunny_probe(oracle, work: Path, size: int = ibl.PROBE_SIZE) -> Sun:
    """sunny_probe.hdr: the sky rendered as pyrad demo renders its sunset probe, but with the
    sun invisible (-dv-: a 0.5-degree sun is a fraction of a 0.7-degree pixel, which one ray
    a pixel hits or misses by chance), then the sun's energy L * omega put back: SUN_SAMPLES
    directions spread over its disc, each adding L * omega / SUN_SAMPLES over the solid angle
    of the pixel it falls in, so each pixel holds its mean radiance. Also residual_probe.hdr,
    the probe without the sun (for the reference). Both are kept once made: rpict's pixel
    jitter differs run by run, and the references' cache key holds the probes' bytes."""
    sun = gensky_sun(oracle, work)
    if (work / "sunny_probe.hdr").exists() and (work / "residual_probe.hdr").exists():
        residual = pc.picture_values(oracle, work / "residual_probe.hdr").astype(np.float64)
        return Sun(sun.direction, sun.radiance, sun.solid_angle,
                   add_sun(residual, sun)[1])
    (work / "sunny_sky.rad").write_text(
        f"!gensky {' '.join(SUNNY_GENSKY)}\n{SKY_GLOWS}")
    (work / "sunny_sky.oct").write_bytes(oracle.run("oconv", "sunny_sky.rad", cwd=work).stdout)
    raw = oracle.run("rpict", "-w", "-dv-", *PROBE_VIEW.split(), "-x", size, "-y", size,
                     "-ps", 1, "sunny_sky.oct", cwd=work).stdout
    (work / "residual_unflipped.hdr").write_bytes(raw)
    (work / "residual_probe.hdr").write_bytes(
        oracle.run("pflip", *PROBE_FLIP.split(), "residual_unflipped.hdr", cwd=work).stdout)
    residual = pc.picture_values(oracle, work / "residual_probe.hdr").astype(np.float64)
    probe, pixels = add_sun(residual, sun)
    write_picture(oracle, probe, work / "sunny_probe.hdr")
    return Sun(sun.direction, sun.radiance, sun.solid_angle, pixels)


def sun_disc(sun: Sun, count: int) -> np.ndarray:
    """``count`` unit directions spread evenly (equal solid angle, a Fibonacci spiral) over the
    sun's disc."""
    axis = np.asarray(sun.direction) / np.linalg.norm(sun.direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    k = np.arange(count) + 0.5
    cos_max = 1 - sun.solid_angle / (2 * math.pi)
    cos_t = 1 - (1 - cos_max) * k / count
    sin_t = np.sqrt(1 - cos_t ** 2)
    phi = k * math.pi * (3 - math.sqrt(5))
    return (cos_t[:, None] * axis + sin_t[:, None] * (np.cos(phi)[:, None] * e1
                                                       + np.sin(phi)[:, None] * e2))


def add_sun(residual: np.ndarray, sun: Sun) -> tuple[np.ndarray, int]:
    """The probe with the sun's energy added where angmap.cal looks up the disc's directions
    (u = .5 + Dx r, v = .5 + Dy r, r = acos(Dz) / (2 pi d); which is where rpict -vta and
    pflip -h put them). A pixel of an n x n angular map covers (1/n)^2 of (u, v), whose solid
    angle is 4 pi^2 sinc(theta/pi) per unit area (sin(theta) dtheta dphi with theta = pi r)."""
    n = residual.shape[0]
    d = sun_disc(sun, SUN_SAMPLES)
    theta = np.arccos(np.clip(d[:, 2], -1, 1))
    r = theta / (2 * math.pi * np.hypot(d[:, 0], d[:, 1]))
    u, v = 0.5 + d[:, 0] * r, 0.5 + d[:, 1] * r
    column = np.minimum((u * n).astype(int), n - 1)
    row = np.minimum(((1 - v) * n).astype(int), n - 1)          # top row first
    pixel_omega = 4 * math.pi ** 2 * np.sinc(theta / math.pi) / n ** 2
    added = np.zeros(residual.shape[:2])
    np.add.at(added, (row, column), sun.radiance * sun.solid_angle / SUN_SAMPLES / pixel_omega)
    probe = residual + added[..., None]
    return probe, int(np.count_nonzero(added))


def write_picture(oracle, values: np.ndarray, path: Path) -> None:
    """A float (H, W, 3) array as a Radiance picture, by Radiance's pvalue -r."""
    height, width = values.shape[:2]
    data = np.ascontiguousarray(values, dtype=np.float32).tobytes()
    path.write_bytes(oracle.run("pvalue", "-r", "-h", "-df", "-y", height, "+x", width,
                                input=data).stdout)


def sunny_reference_scene(ibl_text: str, sun: Sun) -> str:
    """The sunny scene as a renderer converges it: the residual probe for the ambient rays and
    the sun as a distant light source (gensky's, turned into the tutorial's world) for shadow
    rays. This is what Radiance's mksource makes of the probe, and it is not quite the probe's
    own limit: Radiance hides a light source from rays that come from ambient rays, so sun
    reaching diffuse surfaces only by way of the metal and glass balls and the pedestal's
    specular top is left out, and Radiance gives source light on the pure-specular pedestal top
    a Fresnel factor ambient light does not get (issue 16 item 1 measured 0.125 and 0.063 RMS
    for the two on the tutorial scene). Errors near that level on this panel are the
    reference's, not the method's."""
    x, y, z = sun.direction
    return (scene_with_probe(ibl_text, "residual_probe.hdr")
            + f"\n# the sun pulled out of the probe (speed_accuracy.py)\n"
            f"void light solar\n0\n0\n3 {sun.radiance:.6g} {sun.radiance:.6g} "
            f"{sun.radiance:.6g}\n\nsolar source sun\n0\n0\n4 {x:.6f} {y:.6f} {z:.6f} 0.5\n")


# The probe-sequence ground truth (scenes/probeseq/make_dataset.py, through
# bench_probeseq.py's helpers): its straight path of probes, the dataset's render settings
# (-ps 1 -ab 1 -av 0.8 -dj 1, no -st/-lw/-lr of COMMON: the reference's own) with each
# ladder's -aa -ad -as, and its own converged reference and measure (object pixels only).
PROBESEQ_PROBES = md.FULL           # 81 angular-map probes of 256x256, 0.05 m apart
PROBESEQ_REFERENCE = dataclasses.replace(md.FULL, size=512, divisions=1024)
PROBESEQ_COMMON = [*option_words({k: v for k, v in md.FULL.render_options.items()
                                  if k not in ("aa", "ad", "as_", "u", "x", "y")}),
                   "-ar", "5000"]
PREVIEW = "--diffuse-preview"
PROBESEQ_METHODS = (           # (Ladder, variant, engines); single points as one-point ladders
    (dataclasses.replace(METHODS[0], family="single cache"), "straight_single",
     ("pyrad", "Radiance")),
    (dataclasses.replace(METHODS[1], family="single no cache"), "straight_single",
     ("pyrad", "Radiance")),
    (dataclasses.replace(METHODS[0], family="projection cache"), "straight_projection",
     ("pyrad",)),
    (dataclasses.replace(METHODS[1], family="projection no cache"), "straight_projection",
     ("pyrad",)),
    (Ladder("nearest cache", full=(TUTORIAL_POINT,), quick=(TUTORIAL_POINT,),
            spread=TUTORIAL_POINT), "straight_nearest", ("pyrad",)),
    (Ladder("SH preview", full=([PREVIEW, "sh"],), quick=([PREVIEW, "sh"],), spread=[]),
     "straight_projection", ("pyrad",)),
    (Ladder("voronoi preview", full=([PREVIEW, "voronoi"],), quick=([PREVIEW, "voronoi"],),
            spread=[]), "straight_projection", ("pyrad",)),
    (dataclasses.replace(METHODS[0], family="mksource"), "straight_mksource", ("pyrad",)),
)


def stage_probeseq(engines, work: Path, log) -> tuple[Staged, np.ndarray, dict]:
    """The probe-sequence ground truth staged in ``work``: the straight path's probes (made
    once, kept while their key holds), one scene file a variant (its light and objects.rad),
    pyrad mksource's scene and the previews' diffuse data (both made each run: their time is
    noted once), the dataset's reference (pyrad, made once and kept under a key of the
    scene files and the settings) reduced to 128, and Radiance's converged render at the same
    settings against it. Returns the staged scene, the reduced reference and the scene's
    converged-render entries of the report."""
    from pyrad.image import read_picture, write_picture
    shutil.copyfile(md.HERE / "camera.vp", work / "camera.vp")
    (work / "excluded.txt").write_text("\n".join(md.EXCLUDED) + "\n")
    notes = []
    probes = stage_probes(work, PROBESEQ_PROBES, log)
    notes.append(f"dataset: {probes} (make_dataset.make_angular_probes); the lit renders hold "
                 "objects.rad and the probes' light only (a glow on a 360-degree source)")
    files = {}
    for variant in dict.fromkeys(v for _, v, _ in PROBESEQ_METHODS):
        v = next(x for x in bp.BENCH_VARIANTS if x.name == variant)
        started = time.perf_counter()
        light = bp.light_file(work, v, PROBESEQ_PROBES.probes)
        seconds = time.perf_counter() - started
        files[variant] = f"probeseq_{variant}.rad"
        (work / files[variant]).write_text(light.read_text() + "\n"
                                           + (md.HERE / "objects.rad").read_text())
        if v.method == "mksource":
            sources = light.read_text().count(" source mksource_source")
            notes.append(f"mksource: `pyrad mksource -o straight_mksource_residual.seq "
                         f"straight_mksource_input.rad` (make_dataset.mksource_light, its "
                         f"defaults: -t the top 2% of the probes' envelope, -a 15): the sun a "
                         f"distant source looked up along the path (probesource), the "
                         f"residual sequence for the ambient rays; {sources} source(s), "
                         f"{seconds:.1f} s once")
    seconds = bp.precompute_diffuse(work / "straight.seq")
    notes.append(f"previews: `pyrad probeseq precompute straight.seq` (SH coefficients and "
                 f"voronoi radiance, straight.diffuse.npz) {seconds:.1f} s once, then the "
                 f"projection scene with {PREVIEW} sh|voronoi (-aa -ad -as unused)")
    reference_words = bp.rpict_words(PROBESEQ_REFERENCE)
    digest = ibl.scene_digest(md.HERE, ["yard.rad", "objects.rad", "camera.vp"])
    # the key: the files' contents, the settings (the view file by name, not by where the
    # checkout is) and the surfaces left out of the ambient calculation
    settings = " ".join(map(str, reference_words)).replace(str(md.HERE / "camera.vp"),
                                                            "camera.vp")
    key = hashlib.sha256(f"{digest} {settings} -aE {' '.join(md.EXCLUDED)}".encode()
                         ).hexdigest()[:16]
    picture = work / f"reference_pyrad_{key}.hdr"
    reference_seconds = 0.0
    if not picture.exists():
        log(f"  probeseq: the dataset's reference, pyrad {' '.join(reference_words)} -aE "
            f"excluded.txt (once)")
        started = time.perf_counter()
        rgb, header = md.reference_picture(work, PROBESEQ_REFERENCE)
        reference_seconds = time.perf_counter() - started
        write_picture(work / "reference.part", rgb, header)
        (work / "reference.part").replace(picture)
    reference = md.reduce(*read_picture(picture)).astype(np.float64)
    mask = md.object_mask(work, PROBESEQ_REFERENCE)
    radiance = work / f"radiance_converged_{key}.hdr"
    if not radiance.exists():
        log("  probeseq: Radiance's rpict at the reference's settings (once)")
        bp.radiance_render(engines.oracle, work, f"converged_{key}",
                           [md.HERE / "yard.rad", md.HERE / "objects.rad"],
                           [*reference_words, "-aE", "excluded.txt"])
    check = probeseq_error(radiance, reference, mask)
    r = PROBESEQ_REFERENCE
    notes.append(f"reference: the dataset's, the objects in the real yard "
                 f"(make_dataset.reference_picture: pyrad, {r.size}x{r.size} -ab 1 -aa 0 -ad "
                 f"{r.divisions} -as {r.divisions // 2} -av {md.AMBIENT_VALUE:g} -dj 1 -u-, "
                 f"-aE the ground and the fence); error: RMS over the {int(mask.sum())} "
                 f"reduced pixels wholly object (make_dataset.object_rms; the probes cannot "
                 f"know the objects' shadows on the ground, a floor under every method)")
    notes.append(f"settings: `{' '.join(PROBESEQ_COMMON)}` (the dataset's) with each "
                 f"ladder's -aa -ad -as, --size x --size (-vf scenes/probeseq/camera.vp is "
                 f"square: 256x256 at the default --size); "
                 f"Radiance renders the single probe only (it has neither probeseq nor "
                 f"probesource)")
    methods = [(ladder, {e: files[variant] for e in engines_of})
               for ladder, variant, engines_of in PROBESEQ_METHODS]
    staged = Staged("probeseq", "probe-sequence ground truth (scenes/probeseq)", work,
                    files["straight_single"], "", notes=notes, methods=methods,
                    common=list(PROBESEQ_COMMON),
                    error=lambda picture: probeseq_error(picture, reference, mask))
    info = {"converged_engine": "Radiance", "converged_rms": check["rms"],
            "converged_max": check["max"], "reference_seconds": reference_seconds}
    return staged, reference, info


def stage_probes(work: Path, settings, log) -> str:
    """The straight path's probes in ``work`` (make_dataset.make_angular_probes), made unless
    those there were made from the same yard.rad and settings: what they are."""
    what = (f"{settings.probes} angular-map probes of {settings.probe_size}x"
            f"{settings.probe_size} along the straight path")
    inputs = repr((what, md.PROBE_VIEW, md.AMBIENT_VALUE, md.SUN_SAMPLES, md.SUN_RADIANCE))
    key = hashlib.sha256((md.HERE / "yard.rad").read_bytes() + inputs.encode()
                         ).hexdigest()[:16]
    stamp = work / "straight.key"
    pictures = [work / f"straight/probe_{k:03d}.hdr" for k in range(settings.probes)]
    if stamp.exists() and stamp.read_text().strip() == key and \
            (work / "straight.seq").exists() and all(p.exists() for p in pictures):
        return what
    log(f"  probeseq: {what} (make_dataset, once)")
    stamp.unlink(missing_ok=True)
    md.oconv([md.HERE / "yard.rad"], work / "yard.oct")
    md.make_angular_probes(work, "straight", md.straight_path(settings.probes),
                           settings.probe_size)
    stamp.write_text(key + "\n")
    return what


def probeseq_error(picture: Path, reference: np.ndarray, mask: np.ndarray) -> dict:
    """The dataset's measure of a picture against its reduced reference: radcompare's RMS
    relative error over the object pixels after the 128x128 reduction, and the largest."""
    from pyrad.image import read_picture
    test = md.reduce(*read_picture(picture))
    return {"rms": md.object_rms(reference, test, mask),
            "max": float(md.relative_differences(reference, test)[mask].max())}


def mksource_scene(staged: Staged, log):
    """`pyrad mksource` on the sunny scene: its sun (and the bright sky round it) become
    distant light sources, the probe the residual; both engines render the scene it prints.
    Run once per run (its time is noted, not added to the renders', as oconv's is not). The
    overcast probe has no concentrated source to pull out, so it is not measured with it."""
    if not (REPO / "pyrad" / "commands" / "mksource.py").exists():
        return "mksource: not measured, `pyrad mksource` is not on main"
    if staged.name != "sunny":
        return None
    name = f"{Path(staged.scene_file).stem}_mksource.rad"
    started = time.perf_counter()
    with open(staged.work / name, "wb") as out:
        subprocess.run([sys.executable, "-m", "pyrad", "mksource", "-o",
                        "sunny_mksource_residual.hdr", staged.scene_file], cwd=staged.work,
                       stdout=out, check=True)
    seconds = time.perf_counter() - started
    sources = (staged.work / name).read_text().count(" source mksource_source")
    staged.mksource_file = name
    staged.notes.append(f"mksource: `pyrad mksource -o sunny_mksource_residual.hdr "
                        f"{staged.scene_file}` (defaults -t: the top 2% of the probe's solid "
                        f"angle, -a 15): {sources} distant sources, {seconds:.1f} s once")
    log(f"  {staged.notes[-1]}")
    return None


MKSOURCE = Ladder("mksource", full=METHODS[0].full, quick=METHODS[0].quick,
                  spread=TUTORIAL_POINT)


SCENES = {"traditional": stage_traditional, "overcast": stage_overcast, "sunny": stage_sunny}


# ---------------------------------------------------------------------------------------------
# octrees and references
class Engines:
    """The two rpicts, run the same way: a fresh process, wall clock of the whole command."""

    def __init__(self, oracle):
        self.oracle = oracle
        self.last_seed_second = -1

    def command(self, engine: str) -> tuple[list[str], dict | None]:
        if engine == "pyrad":
            return [sys.executable, "-m", "pyrad", "rpict"], None
        return [str(self.oracle.bindir / "rpict")], self.oracle.env()

    def octree(self, staged: Staged, engine: str, scene_file: str) -> str:
        """The engine's octree of ``scene_file`` (made once per run; Radiance's rpict rereads
        the scene files, so both stay in the staged directory)."""
        name = f"{engine}_{Path(scene_file).stem}.oct"
        if engine == "Radiance":
            pc.radiance_oconv(self.oracle, staged.work, scene_file, name=name)
        else:
            with open(staged.work / name, "wb") as out:
                subprocess.run([sys.executable, "-m", "pyrad", "oconv", scene_file],
                               cwd=staged.work, stdout=out, check=True)
        return name

    def render(self, engine: str, words: list[str], octree: str, work: Path,
               output: Path) -> dict:
        """One timed render: seconds, peak MiB, rays."""
        command, env = self.command(engine)
        if engine == "Radiance" and "-u+" in words:
            self._new_seed_second()
        seconds, peak, rays = timing.timed_render([*command, *words, octree], output, work,
                                                  env)
        return {"seconds": seconds, "peak": peak, "rays": rays}

    def _new_seed_second(self) -> None:
        """Radiance seeds -u+ from the clock in whole seconds: never two renders in one."""
        while int(time.time()) == self.last_seed_second:
            time.sleep(0.05)
        self.last_seed_second = int(time.time())


def reference_words(bounces: str = "1", supersample: int = REFERENCE_SUPERSAMPLE,
                    jitter: str = "0") -> list[str]:
    words = list(REFERENCE_AMBIENT)
    words[words.index("-ab") + 1] = bounces
    size = str(supersample * REF_SIZE)
    return [*words, "-vf", "camera.vp", "-x", size, "-y", size, "-ps", "1", "-pj", jitter]


def scene_files(staged: Staged, scene_file: str) -> list[str]:
    """The files a render of ``scene_file`` reads (for the cache key)."""
    names = [scene_file, "camera.vp"]
    names += sorted(p.name for p in staged.work.glob("*_probe.hdr"))
    return names


def converged(engines: Engines, staged: Staged, engine: str, log) -> tuple[np.ndarray, float]:
    """The engine's converged picture of the reference scene reduced to 128 (the sum of
    REFERENCE_PARTS) and the seconds its renders took (0 for those already in the cache)."""
    total, seconds = None, 0.0
    for part, ((bounces, supersample, jitter), sign) in REFERENCE_PARTS.items():
        picture, took = converged_part(engines, staged, engine,
                                       reference_words(bounces, supersample, jitter), log)
        values = pc.reduce_picture(engines.oracle, picture, staged.work).astype(np.float64)
        total = sign * values if total is None else total + sign * values
        seconds += took
    return np.maximum(total, 0.0), seconds


def converged_part(engines: Engines, staged: Staged, engine: str, words: list[str], log
                   ) -> tuple[Path, float]:
    """One render of the reference scene, kept in the cache under a key of the scene's
    contents, the engine and the settings: (picture, seconds, 0 when cached)."""
    digest = ibl.scene_digest(staged.work, scene_files(staged, staged.reference_file))
    key = hashlib.sha256((digest + engine + " ".join(words)).encode()).hexdigest()[:16]
    picture = staged.work / f"converged_{engine}_{key}.hdr"
    if picture.exists():
        return picture, 0.0
    log(f"  {staged.name}: {engine}'s rpict {' '.join(words)} (for the reference, once)")
    octree = engines.octree(staged, engine, staged.reference_file)
    part = staged.work / f"converged_{engine}.part"
    r = engines.render(engine, words, octree, staged.work, part)
    part.replace(picture)
    return picture, r["seconds"]


# ---------------------------------------------------------------------------------------------
# the measurements
@dataclass
class Point:
    scene: str
    engine: str
    family: str
    settings: list
    renders: list = field(default_factory=list)

    @property
    def label(self) -> str:
        return " ".join(self.settings)

    def summary(self) -> dict:
        rms = [r["rms"] for r in self.renders]
        seconds = [r["seconds"] for r in self.renders]
        return {"seconds": statistics.median(seconds), "rms": statistics.median(rms),
                "rms_min": min(rms), "rms_max": max(rms),
                "rms_spread": max(rms) - min(rms),
                "rms_std": statistics.stdev(rms) if len(rms) > 1 else 0.0}


def start_up(engines: Engines, staged: Staged, octrees: dict, repeat: int = 3) -> dict:
    """Each engine's median wall time for an 8x8 -ab 0 picture of the scene: what a command
    costs before it renders (pyrad: Python, numba's cached kernels, the scene, the workers)."""
    words = ["-ab", "0", "-x", "8", "-y", "8", "-vf", "camera.vp"]
    out = staged.work / "start_up.hdr"
    return {e: statistics.median(engines.render(e, words, octrees[e], staged.work, out)
                                 ["seconds"] for _ in range(repeat)) for e in octrees}


def measure_scene(engines: Engines, staged: Staged, ref_values, args, log) -> list[Point]:
    """Every method and setting of the scene, the engines that render it alternately at each
    setting and repeat (a shared machine drifts in speed within minutes: alternation spreads
    it evenly)."""
    octrees = {e: engines.octree(staged, e, staged.scene_file) for e in ("pyrad", "Radiance")}
    staged.start_up = start_up(engines, staged, octrees)
    log(f"  start-up (8x8 -ab 0): pyrad {staged.start_up['pyrad']:.2f} s, Radiance "
        f"{staged.start_up['Radiance']:.2f} s")
    points = []
    size = ["-x", str(args.size), "-y", str(args.size), "-vf", "camera.vp"]
    if staged.methods is not None:
        methods = [(ladder, {e: engines.octree(staged, e, name) for e, name in files.items()})
                   for ladder, files in staged.methods]
    else:
        methods = [(ladder, octrees) for ladder in METHODS]
        if staged.mksource_file:
            methods.append((MKSOURCE, {e: engines.octree(staged, e, staged.mksource_file)
                                       for e in octrees}))
    for ladder, scene_octrees in methods:
        if args.methods and ladder.family not in args.methods:
            continue
        for settings in (ladder.quick if args.quick else ladder.full):
            pair = [Point(staged.name, e, ladder.family, settings) for e in scene_octrees]
            renders = max(args.repeat, args.seeds) if settings == ladder.spread else args.repeat
            for repeat in range(renders):
                for point in pair:
                    words = [*staged.common, *settings, *size, "-u+", "-t", "100000"]
                    out = staged.work / f"render_{point.engine}.hdr"
                    r = engines.render(point.engine, words, scene_octrees[point.engine],
                                       staged.work, out)
                    if staged.error is not None:
                        r.update(staged.error(out))
                    else:
                        reduced = reduce_like(engines.oracle, out, ref_values, staged.work)
                        error = pc.compare_arrays(ref_values, reduced)
                        r.update(rms=error.rms, max=error.max)
                    point.renders.append(r)
            log(side_by_side(pair))
            points += pair
    return points


def side_by_side(pair: list[Point]) -> str:
    """One setting's line of the log: each engine's median time and error, and their ratios
    when both rendered it."""
    cells = []
    for point in pair:
        s = point.summary()
        cells.append(f"{point.engine} {s['seconds']:6.2f} s RMS {s['rms']:.4f} "
                     f"({s['rms_min']:.4f}-{s['rms_max']:.4f})")
    line = f"  {pair[0].family:9} {pair[0].label:32} " + " | ".join(cells)
    if len(pair) == 2:
        ours, theirs = (p.summary() for p in pair)
        line += (f" | time x{ours['seconds'] / theirs['seconds']:.2f} "
                 f"error x{ours['rms'] / theirs['rms']:.2f}")
    return line


# ---------------------------------------------------------------------------------------------
# comparing curves
def front(points: list[Point]) -> list[tuple[float, float]]:
    """The lower envelope of (seconds, rms) over points: what the engine reaches at best in a
    given time, whatever the method."""
    pairs = sorted((p.summary()["seconds"], p.summary()["rms"]) for p in points)
    best, out = math.inf, []
    for seconds, rms in pairs:
        if rms < best:
            best = rms
            out.append((seconds, rms))
    return out


def error_at(curve: list[tuple[float, float]], seconds: float) -> float | None:
    """The curve's error at ``seconds``, interpolated in log-log (a step after its last point:
    more time never makes a front worse); None before its first point."""
    if not curve or seconds < curve[0][0]:
        return None
    for (t0, e0), (t1, e1) in zip(curve, curve[1:]):
        if t0 <= seconds <= t1:
            w = math.log(seconds / t0) / math.log(t1 / t0) if t1 > t0 else 0.0
            return math.exp((1 - w) * math.log(e0) + w * math.log(e1))
    return curve[-1][1]


def equal_time_ratios(ours: list[Point], theirs: list[Point]) -> list[tuple[float, float]]:
    """At each of pyrad's front points, pyrad's error over Radiance's front's at that time:
    (seconds, ratio); below 1 pyrad is ahead."""
    theirs_front = front(theirs)
    out = []
    for seconds, rms in front(ours):
        other = error_at(theirs_front, seconds)
        if other is not None:
            out.append((seconds, rms / other))
    return out


# ---------------------------------------------------------------------------------------------
# reports
def machine() -> dict:
    cpu = "unknown"
    if Path("/proc/cpuinfo").exists():
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "platform": platform.platform(),
            "PYRAD_PROCESSES": os.environ.get("PYRAD_PROCESSES", "default (one per CPU)")}


def radiance_version(oracle) -> str:
    out = oracle.run("rpict", "-version")
    return (out.stdout or out.stderr).decode().strip()


def appended(path: Path, meta: dict, points: list[Point]) -> tuple[dict, list[Point]]:
    """An earlier run's JSON with this run's points added (replacing its points of the same
    scene, engine, method and settings) and this run's scene notes merged in."""
    old = json.loads(path.read_text())
    new_keys = {(p.scene, p.engine, p.family, p.label) for p in points}
    kept = [Point(r["scene"], r["engine"], r["method"], r["settings"].split(), r["renders"])
            for r in old.pop("points")
            if (r["scene"], r["engine"], r["method"], r["settings"]) not in new_keys]
    for name, info in meta["scenes"].items():
        if old["scenes"].get(name, {}).get("hook"):     # a scene measured for the first time
            old["scenes"][name] = info
        merged = old["scenes"].setdefault(name, info)
        # a note of the new run replaces the old one on the same subject ("mksource: ...")
        subjects = {note.split(":")[0] for note in info["notes"]}
        merged["notes"] = [n for n in merged["notes"] if n.split(":")[0] not in subjects]
        merged["notes"] = list(dict.fromkeys(merged["notes"] + info["notes"]))
    old.setdefault("appended", []).append({k: meta[k] for k in ("command", "date", "size",
                                                                "repeat", "load_start",
                                                                "load_end",
                                                                "elapsed_minutes")})
    return old, kept + points


def write_json(path: Path, meta: dict, points: list[Point]) -> None:
    rows = [{"scene": p.scene, "engine": p.engine, "method": p.family, "settings": p.label,
             **p.summary(), "renders": p.renders} for p in points]
    path.write_text(json.dumps({**meta, "points": rows}, indent=1) + "\n")


def scene_table(scene: str, points: list[Point]) -> list[str]:
    """One row a method and setting; an engine that does not render it (pyrad's sequence
    methods: Radiance has no probeseq) shows "—"."""
    lines = ["| method | settings | pyrad s | pyrad RMS (seeds min-max) | Radiance s | "
             "Radiance RMS (seeds min-max) | time ratio | error ratio |",
             "|---|---|---|---|---|---|---|---|"]
    mine = [p for p in points if p.scene == scene]
    for family, label in dict.fromkeys((p.family, p.label) for p in mine):
        cells, found = [], {}
        for engine in ("pyrad", "Radiance"):
            point = next((p for p in mine if p.engine == engine and p.family == family
                          and p.label == label), None)
            if point is None:
                cells += ["—", "—"]
                continue
            found[engine] = a = point.summary()
            cells += [f"{a['seconds']:.2f}",
                      f"{a['rms']:.4f} ({a['rms_min']:.4f}-{a['rms_max']:.4f})"]
        if len(found) == 2:
            a, b = found["pyrad"], found["Radiance"]
            cells += [f"{a['seconds'] / b['seconds']:.2f}", f"{a['rms'] / b['rms']:.2f}"]
        else:
            cells += ["—", "—"]
        lines.append(f"| {family} | `{label}` | " + " | ".join(cells) + " |")
    return lines


LADDERS = (*METHODS, MKSOURCE, *(ladder for ladder, _, _ in PROBESEQ_METHODS))


def summary_lines(scene: str, points: list[Point]) -> list[str]:
    """The best point of each engine and pyrad's error against Radiance's at equal time (over
    all methods, and over the methods both render when pyrad has more)."""
    mine = [p for p in points if p.scene == scene]
    ours = [p for p in mine if p.engine == "pyrad"]
    theirs = [p for p in mine if p.engine == "Radiance"]
    lines = []
    for name, group in (("pyrad", ours), ("Radiance", theirs)):
        if not group:
            lines.append(f"- best {name}: — (no render)")
            continue
        best = min(group, key=lambda p: p.summary()["rms"])
        s = best.summary()
        lines.append(f"- best {name}: {best.family} `{best.label}`, {s['seconds']:.2f} s, "
                     f"RMS {s['rms']:.4f}")
    shared = {p.family for p in theirs}
    comparisons = [("", ours)]
    if {p.family for p in ours} - shared:
        comparisons = [("; all of pyrad's methods against Radiance's", ours),
                       (f"; only the methods both render, {', '.join(sorted(shared))}",
                        [p for p in ours if p.family in shared])]
    for what, group in comparisons:
        ratios = equal_time_ratios(group, theirs) if theirs else []
        if ratios:
            text = ", ".join(f"{r:.2f} at {t:.1f} s" for t, r in ratios)
            geo = math.exp(statistics.mean(math.log(r) for _, r in ratios))
            lines.append(f"- pyrad's error / Radiance's at equal time (lower envelopes, "
                         f"log-log interpolated{what}): {text}; geometric mean {geo:.2f}")
        elif theirs:
            lines.append(f"- pyrad's fastest point{what.replace(';', ',')} is faster than all "
                         "of Radiance's: no equal-time comparison")
    for family in dict.fromkeys(p.family for p in mine):
        ladder = next((x for x in LADDERS if x.family == family and x.spread), None)
        if ladder is None:
            continue
        found = {p.engine: p for p in mine
                 if p.family == ladder.family and p.settings == ladder.spread}
        if "pyrad" not in found:
            continue
        a = found["pyrad"].summary()
        text = (f"- seed spread, {ladder.family} `{' '.join(ladder.spread)}` over "
                f"{len(found['pyrad'].renders)} seeds: pyrad RMS {a['rms_min']:.4f}-"
                f"{a['rms_max']:.4f} (std {a['rms_std']:.4f}), Radiance ")
        if "Radiance" not in found:
            lines.append(text + "— (not rendered)")
            continue
        b = found["Radiance"].summary()
        spread = seed_statistics.compare_spreads([r["rms"] for r in found["pyrad"].renders],
                                                 [r["rms"] for r in found["Radiance"].renders])
        lines.append(text + f"{b['rms_min']:.4f}-{b['rms_max']:.4f} (std {b['rms_std']:.4f}) "
                     f"over {spread.seeds[1]} seeds: x{spread.ratio:.2f}, pyrad's std "
                     f"{spread.verdict()}")
    return lines


def write_markdown(path: Path, meta: dict, points: list[Point], staged: dict) -> None:
    m = meta["machine"]
    lines = ["# Speed against accuracy (benchmarks/speed_accuracy.py)", "",
             f"Command: `{meta['command']}`; {meta['date']}; {meta['elapsed_minutes']:.1f} min.",
             f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy "
             f"{m['numpy']}, {meta['radiance']}; pyrad workers: {m['PYRAD_PROCESSES']}; load "
             f"average at start {meta['load_start']}, at end {meta['load_end']}.",
             *[f"Added by `{a['command']}` ({a['date']}, {a['elapsed_minutes']:.1f} min, load "
               f"{a['load_start']} to {a['load_end']})." for a in meta.get("appended", [])],
             f"Pictures {meta['size']}x{meta['size']} (-vf camera.vp), {meta['repeat']} "
             f"repeats a point with fresh seeds (-u+): median wall time (whole command), median "
             f"RMS relative error after the 128x128 reduction, min-max over the seeds.",
             f"Common settings: `{' '.join(COMMON)}`; reference: Radiance, the 128x128 "
             f"reductions of `{' '.join(reference_words())}` less the same at -ab 0 (the "
             f"ambient part) plus `{' '.join(reference_words('0', DIRECT_SUPERSAMPLE, '0.67'))}`"
             f" (the direct part: the light source's sub-pixel images in the balls); the "
             f"probe-sequence scene has its own settings, reference and measure (its notes).",
             ""]
    for name, info in meta["scenes"].items():
        lines += [f"## {info['title']}", ""]
        lines += [f"- {note}" for note in info["notes"]]
        if info.get("hook"):
            lines += [f"- {info['hook']}", ""]
            continue
        lines += [f"- {info.get('converged_engine', 'pyrad')}'s converged render against the "
                  f"reference: RMS {info['converged_rms']:.4f} (max "
                  f"{info['converged_max']:.3f})",
                  f"- start-up, an 8x8 -ab 0 picture: pyrad "
                  f"{info['start_up_seconds']['pyrad']:.2f} s, Radiance "
                  f"{info['start_up_seconds']['Radiance']:.2f} s"]
        lines += summary_lines(name, points) + [""] + scene_table(name, points) + [""]
    path.write_text("\n".join(lines) + "\n")


STYLE = {"cache": ("tab:blue", "o"), "no cache": ("tab:orange", "s"),
         "mksource": ("tab:green", "^"),
         # probeseq: a colour a probe method, a marker a ladder
         "single cache": ("tab:red", "o"), "single no cache": ("tab:red", "s"),
         "projection cache": ("tab:blue", "o"), "projection no cache": ("tab:blue", "s"),
         "nearest cache": ("tab:purple", "o"), "SH preview": ("tab:brown", "D"),
         "voronoi preview": ("tab:pink", "D")}


def write_chart(path: Path, meta: dict, points: list[Point]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(meta["scenes"])
    columns = 2
    rows = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6 * columns, 4.6 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        info = meta["scenes"][name]
        ax.set_title(info["title"], fontsize=10)
        if info.get("hook"):
            ax.text(0.5, 0.5, info["hook"], ha="center", va="center", wrap=True, fontsize=9,
                    transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        plot_scene(ax, [p for p in points if p.scene == name])
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    m = meta["machine"]
    fig.suptitle(f"pyrad vs Radiance rpict: wall time vs RMS relative error (128x128), "
                 f"{meta['size']}x{meta['size']}, median of {meta['repeat']} seeds; "
                 f"{m['cpu']}, {m['cores']} cores, {meta['date']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_scene(ax, points: list[Point]) -> None:
    for family in dict.fromkeys(p.family for p in points):
        for engine, line in (("pyrad", "-"), ("Radiance", "--")):
            group = [p for p in points if p.family == family and p.engine == engine]
            if not group:
                continue
            s = [p.summary() for p in group]
            color, marker = STYLE.get(family, ("tab:grey", "x"))
            x = [v["seconds"] for v in s]
            y = [v["rms"] for v in s]
            err = [[v["rms"] - v["rms_min"] for v in s], [v["rms_max"] - v["rms"] for v in s]]
            ax.errorbar(x, y, yerr=err, color=color, marker=marker, linestyle=line,
                        mfc="white" if engine == "Radiance" else color, capsize=2,
                        label=f"{engine} {family}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    from matplotlib.ticker import FormatStrFormatter, FuncFormatter
    for axis, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        axis.set_major_formatter(FormatStrFormatter("%g"))   # "2", "0.1", not 2x10^0
        # every minor tick labelled on a short axis; on one spanning more than 4x only the
        # 2s and 5s (the rest would overlap)
        wide = max(limits) / min(limits) > 4
        axis.set_minor_formatter(FuncFormatter(
            lambda v, _, wide=wide: "" if wide and round(v / 10 ** math.floor(math.log10(v)))
            not in (2, 5) else f"{v:g}"))
    ax.set_xlabel("wall seconds")
    ax.set_ylabel("RMS relative error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8 if len(ax.get_legend_handles_labels()[1]) <= 6 else 6.5)


# ---------------------------------------------------------------------------------------------
def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="small pictures, two points a curve, two repeats (~5 min)")
    parser.add_argument("--size", type=int, help="picture size (default 256, 2x the 128 "
                        "comparison; quick 160)")
    parser.add_argument("--repeat", type=int, help="renders a point per engine, each with a "
                        "fresh seed (default 3; quick 2)")
    parser.add_argument("--seeds", type=int, help="renders per engine, each with a fresh "
                        "seed, at each method's spread setting (Ladder.spread; default 5, "
                        "quick 3)")
    parser.add_argument("--scenes", default=",".join([*SCENES, "probeseq"]),
                        help="comma-separated subset of " + ", ".join([*SCENES, "probeseq"]))
    parser.add_argument("--methods", type=lambda text: text.split(","), help="only these "
                        "methods (comma-separated: cache, no cache, mksource; on probeseq "
                        + ", ".join(ladder.family for ladder, _, _ in PROBESEQ_METHODS) + ")")
    parser.add_argument("--append", action="store_true", help="add to --out's "
                        "speed_accuracy.json (its other scenes and methods are kept) and "
                        "redraw the chart and tables from the whole")
    parser.add_argument("--redraw", action="store_true", help="only redraw the chart and "
                        "tables from --out's speed_accuracy.json")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="where the staged "
                        "scenes and the converged references are kept between runs")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    unknown = set(args.scenes.split(",")) - {*SCENES, "probeseq"}
    if unknown:
        parser.error(f"--scenes: unknown {', '.join(sorted(unknown))}")
    args.size = args.size or (160 if args.quick else 256)
    args.seeds = args.seeds or (3 if args.quick else 5)
    args.repeat = args.repeat or (2 if args.quick else 3)
    return args


def log(text: str) -> None:
    print(text, flush=True)


def redraw(out: Path) -> None:
    """The chart and tables again from --out's JSON (after a change to the reports)."""
    data = json.loads((out / "speed_accuracy.json").read_text())
    points = [Point(r["scene"], r["engine"], r["method"], r["settings"].split(), r["renders"])
              for r in data.pop("points")]
    for info in data["scenes"].values():      # notes of runs before mksource was wired in
        if any(n.startswith("mksource: `") for n in info["notes"]):
            info["notes"] = [n for n in info["notes"] if not n.startswith("mksource: not")]
    write_markdown(out / "speed_accuracy.md", data, points, {})
    write_chart(out / "speed_accuracy.png", data, points)


def main() -> None:
    args = parse_args()
    if args.redraw:
        redraw(args.out)
        return
    started = time.time()
    oracle = timing.Oracle()
    engines = Engines(oracle)
    meta = {"command": "python " + " ".join(["benchmarks/speed_accuracy.py", *sys.argv[1:]]),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": machine(),
            "radiance": radiance_version(oracle), "size": args.size, "repeat": args.repeat,
            "load_start": " ".join(f"{x:.1f}" for x in os.getloadavg()), "scenes": {}}
    log(f"{meta['machine']['cpu']}, {meta['machine']['cores']} cores; {meta['radiance']}")
    points, staged = [], {}
    for name in args.scenes.split(","):
        work = args.cache / name
        work.mkdir(parents=True, exist_ok=True)
        scene_started = time.time()
        if name == "probeseq":
            log("probeseq: the probe-sequence ground truth")
            s, ref_values, info = stage_probeseq(engines, work, log)
            log(f"  Radiance's converged render against the dataset's reference: RMS "
                f"{info['converged_rms']:.4f} (max {info['converged_max']:.3f})")
            staged[name] = s
            meta["scenes"][name] = {"title": s.title, "notes": s.notes, **info}
            points += measure_scene(engines, s, ref_values, args, log)
            meta["scenes"][name]["start_up_seconds"] = s.start_up
            log(f"  probeseq: {(time.time() - scene_started) / 60:.1f} min")
            continue
        s = SCENES[name](oracle, work)
        reason = mksource_scene(s, log)
        if reason and s.name == "sunny":
            s.notes.append(reason)
        staged[name] = s
        log(f"{s.name}: {s.title}")
        ref_values, ref_seconds = converged(engines, s, "Radiance", log)
        ours, our_seconds = converged(engines, s, "pyrad", log)
        check = pc.compare_arrays(ref_values, ours)
        log(f"  pyrad's converged render against Radiance's reference: {check}")
        meta["scenes"][name] = {"title": s.title, "notes": s.notes,
                                "converged_rms": check.rms, "converged_max": check.max,
                                "reference_seconds": ref_seconds,
                                "pyrad_converged_seconds": our_seconds}
        points += measure_scene(engines, s, ref_values, args, log)
        meta["scenes"][name]["start_up_seconds"] = s.start_up
        log(f"  {name}: {(time.time() - scene_started) / 60:.1f} min")
    meta["elapsed_minutes"] = elapsed = (time.time() - started) / 60
    meta["load_end"] = " ".join(f"{x:.1f}" for x in os.getloadavg())
    args.out.mkdir(parents=True, exist_ok=True)
    if args.append and (args.out / "speed_accuracy.json").exists():
        meta, points = appended(args.out / "speed_accuracy.json", meta, points)
    write_json(args.out / "speed_accuracy.json", meta, points)
    write_markdown(args.out / "speed_accuracy.md", meta, points, staged)
    write_chart(args.out / "speed_accuracy.png", meta, points)
    log((args.out / "speed_accuracy.md").read_text())
    log(f"wrote {args.out}/speed_accuracy.png, .md, .json; this run {elapsed:.1f} min")


if __name__ == "__main__":
    main()
