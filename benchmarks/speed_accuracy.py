"""Benchmark: speed against accuracy, pyrad rpict and Radiance's rpict side by side (a script,
not a test; issue 16 item 3).

    python benchmarks/speed_accuracy.py [--quick] [--repeat N] [--seeds N] [--size N]
                                        [--cache DIR] [--out DIR] [--scenes a,b]

For each scene and each method and setting, both engines render the same picture (--size,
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
  probeseq     the probe-sequence ground truth: HOOK, not wired in yet (probeseq_hook below)

Methods (METHODS), the tutorial's other settings (-ab 1 -ar 5000 -st 0 -ss 1 -lw 0 -lr 8):
  cache        the irradiance cache at a ladder of -aa/-ad/-as (the tutorial's among them)
  no cache     -aa 0 at a ladder of -ad
  mksource     the cache ladder on `pyrad mksource`'s scene: the probe's sun pulled out as
               distant light sources (sunny scene only; mksource_scene below)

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
the machine, the summary) and speed_accuracy.json (every render). --quick: 160x160, two
points a curve, two repeats, three seeds (about 5 minutes on a quiet 2-core machine once the
references are cached; the references, six renders a scene, take about 15 minutes a scene
on a busy one). matplotlib draws the chart (pip install -e '.[bench]').
"""

from __future__ import annotations

import argparse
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

import ibl_probe as ibl                          # noqa: E402  (tests/: probe, settings)
import picture_compare as pc                     # noqa: E402
import seed_statistics                           # noqa: E402
import timing                                    # noqa: E402
from bench_ambient import reduce_like             # noqa: E402
from pyrad.commands.demo import PROBE_FLIP, PROBE_VIEW, scene_with_probe  # noqa: E402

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


def probeseq_hook(oracle, work: Path):
    """HOOK(probeseq): the probe-sequence ground truth (scenes/probeseq/make_dataset.py, on
    main) is not wired in yet. To wire it: stage its yard and probes (make_dataset.make_probes),
    take its reference render as the reference, and add the methods of a scene with a
    sequence: probeseq's method argument 0, 1 and 2 at the cache and no-cache ladders,
    `--diffuse-preview sh|voronoi` (after `pyrad probeseq precompute`), and the mksource
    ladder on `pyrad mksource`'s scene of the sequence (make_dataset.mksource_light: the sun a
    distant source whose strength is looked up along the path by a probesource pattern, the
    residual sequence for the ambient rays; its time once, as for the sunny scene), pyrad only
    (Radiance has neither probeseq nor probesource). Until then benchmarks/bench_probeseq.py
    measures the mksource rows against projection on the same dataset. Returns the reason it
    is not measured (None once wired in)."""
    if not (SCENES_DIR / "probeseq" / "make_dataset.py").exists():
        return ("not measured: scenes/probeseq/ (branch groundtruth) is not on main; "
                "see probeseq_hook")
    return ("not measured: scenes/probeseq/ is on main but not wired into this script yet; "
            "see probeseq_hook")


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
    """Every method and setting of the scene, both engines alternately at each setting and
    repeat (a shared machine drifts in speed within minutes: alternation spreads it evenly)."""
    octrees = {e: engines.octree(staged, e, staged.scene_file) for e in ("pyrad", "Radiance")}
    staged.start_up = start_up(engines, staged, octrees)
    log(f"  start-up (8x8 -ab 0): pyrad {staged.start_up['pyrad']:.2f} s, Radiance "
        f"{staged.start_up['Radiance']:.2f} s")
    points = []
    size = ["-x", str(args.size), "-y", str(args.size), "-vf", "camera.vp"]
    methods = [(ladder, octrees) for ladder in METHODS]
    if staged.mksource_file:
        methods.append((MKSOURCE, {e: engines.octree(staged, e, staged.mksource_file)
                                   for e in octrees}))
    for ladder, octrees in methods:
        if args.methods and ladder.family not in args.methods:
            continue
        for settings in (ladder.quick if args.quick else ladder.full):
            pair = [Point(staged.name, e, ladder.family, settings) for e in octrees]
            renders = max(args.repeat, args.seeds) if settings == ladder.spread else args.repeat
            for repeat in range(renders):
                for point in pair:
                    words = [*COMMON, *settings, *size, "-u+", "-t", "100000"]
                    out = staged.work / f"render_{point.engine}.hdr"
                    r = engines.render(point.engine, words, octrees[point.engine],
                                       staged.work, out)
                    reduced = reduce_like(engines.oracle, out, ref_values, staged.work)
                    error = pc.compare_arrays(ref_values, reduced)
                    r.update(rms=error.rms, max=error.max)
                    point.renders.append(r)
            log(side_by_side(pair))
            points += pair
    return points


def side_by_side(pair: list[Point]) -> str:
    ours, theirs = (p.summary() for p in pair)
    return (f"  {pair[0].family:9} {pair[0].label:32} pyrad {ours['seconds']:6.2f} s "
            f"RMS {ours['rms']:.4f} ({ours['rms_min']:.4f}-{ours['rms_max']:.4f}) | Radiance "
            f"{theirs['seconds']:6.2f} s RMS {theirs['rms']:.4f} ({theirs['rms_min']:.4f}-"
            f"{theirs['rms_max']:.4f}) | time x{ours['seconds'] / theirs['seconds']:.2f} "
            f"error x{ours['rms'] / theirs['rms']:.2f}")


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
    lines = ["| method | settings | pyrad s | pyrad RMS (seeds min-max) | Radiance s | "
             "Radiance RMS (seeds min-max) | time ratio | error ratio |",
             "|---|---|---|---|---|---|---|---|"]
    mine = [p for p in points if p.scene == scene]
    for ours in (p for p in mine if p.engine == "pyrad"):
        theirs = next(p for p in mine if p.engine == "Radiance" and p.family == ours.family
                      and p.settings == ours.settings)
        a, b = ours.summary(), theirs.summary()
        lines.append(f"| {ours.family} | `{ours.label}` | {a['seconds']:.2f} | {a['rms']:.4f} "
                     f"({a['rms_min']:.4f}-{a['rms_max']:.4f}) | {b['seconds']:.2f} | "
                     f"{b['rms']:.4f} ({b['rms_min']:.4f}-{b['rms_max']:.4f}) | "
                     f"{a['seconds'] / b['seconds']:.2f} | {a['rms'] / b['rms']:.2f} |")
    return lines


def summary_lines(scene: str, points: list[Point]) -> list[str]:
    """The best point of each engine and pyrad's error against Radiance's at equal time."""
    mine = [p for p in points if p.scene == scene]
    ours = [p for p in mine if p.engine == "pyrad"]
    theirs = [p for p in mine if p.engine == "Radiance"]
    lines = []
    for name, group in (("pyrad", ours), ("Radiance", theirs)):
        best = min(group, key=lambda p: p.summary()["rms"])
        s = best.summary()
        lines.append(f"- best {name}: {best.family} `{best.label}`, {s['seconds']:.2f} s, "
                     f"RMS {s['rms']:.4f}")
    ratios = equal_time_ratios(ours, theirs)
    if ratios:
        text = ", ".join(f"{r:.2f} at {t:.1f} s" for t, r in ratios)
        geo = math.exp(statistics.mean(math.log(r) for _, r in ratios))
        lines.append(f"- pyrad's error / Radiance's at equal time (lower envelopes, log-log "
                     f"interpolated): {text}; geometric mean {geo:.2f}")
    else:
        lines.append("- pyrad's fastest point is faster than all of Radiance's: no equal-time "
                     "comparison")
    for ladder in (*METHODS, MKSOURCE):
        pair = [p for p in mine if p.family == ladder.family and p.settings == ladder.spread]
        if len(pair) == 2:
            ours, theirs = sorted(pair, key=lambda p: p.engine != "pyrad")
            a, b = ours.summary(), theirs.summary()
            spread = seed_statistics.compare_spreads([r["rms"] for r in ours.renders],
                                                     [r["rms"] for r in theirs.renders])
            lines.append(f"- seed spread, {ladder.family} `{' '.join(ladder.spread)}` over "
                         f"{spread.seeds[0]} and {spread.seeds[1]} seeds: pyrad RMS "
                         f"{a['rms_min']:.4f}-{a['rms_max']:.4f} (std {a['rms_std']:.4f}), "
                         f"Radiance {b['rms_min']:.4f}-{b['rms_max']:.4f} (std "
                         f"{b['rms_std']:.4f}): x{spread.ratio:.2f}, pyrad's std "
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
             f" (the direct part: the light source's sub-pixel images in the balls).", ""]
    for name, info in meta["scenes"].items():
        lines += [f"## {info['title']}", ""]
        lines += [f"- {note}" for note in info["notes"]]
        if info.get("hook"):
            lines += [f"- {info['hook']}", ""]
            continue
        lines += [f"- pyrad's converged render against the reference: RMS "
                  f"{info['converged_rms']:.4f} (max {info['converged_max']:.3f})",
                  f"- start-up, an 8x8 -ab 0 picture: pyrad "
                  f"{info['start_up_seconds']['pyrad']:.2f} s, Radiance "
                  f"{info['start_up_seconds']['Radiance']:.2f} s"]
        lines += summary_lines(name, points) + [""] + scene_table(name, points) + [""]
    path.write_text("\n".join(lines) + "\n")


STYLE = {"cache": ("tab:blue", "o"), "no cache": ("tab:orange", "s"),
         "mksource": ("tab:green", "^")}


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
    from matplotlib.ticker import FormatStrFormatter
    for axis in (ax.xaxis, ax.yaxis):       # plain numbers: "2", "0.1", not 2x10^0
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(FormatStrFormatter("%g"))
    ax.set_xlabel("wall seconds")
    ax.set_ylabel("RMS relative error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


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
                        "methods (comma-separated: cache, no cache, mksource)")
    parser.add_argument("--append", action="store_true", help="add to --out's "
                        "speed_accuracy.json (its other scenes and methods are kept) and "
                        "redraw the chart and tables from the whole")
    parser.add_argument("--redraw", action="store_true", help="only redraw the chart and "
                        "tables from --out's speed_accuracy.json")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="where the staged "
                        "scenes and the converged references are kept between runs")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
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
        if name == "probeseq":
            reason = probeseq_hook(oracle, work)
            meta["scenes"][name] = {"title": "probe-sequence ground truth", "notes": [],
                                    "hook": reason}
            log(f"probeseq: HOOK, {reason}")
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
    meta["elapsed_minutes"] = (time.time() - started) / 60
    meta["load_end"] = " ".join(f"{x:.1f}" for x in os.getloadavg())
    args.out.mkdir(parents=True, exist_ok=True)
    if args.append:
        meta, points = appended(args.out / "speed_accuracy.json", meta, points)
    write_json(args.out / "speed_accuracy.json", meta, points)
    write_markdown(args.out / "speed_accuracy.md", meta, points, staged)
    write_chart(args.out / "speed_accuracy.png", meta, points)
    log((args.out / "speed_accuracy.md").read_text())
    log(f"wrote {args.out}/speed_accuracy.png, .md, .json in {meta['elapsed_minutes']:.1f} min")


if __name__ == "__main__":
    main()
