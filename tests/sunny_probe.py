"""A sunny light probe for the mksource tests and measurements (tests/test_mksource.py).

gensky's clear sky with its sun (+s), 35 degrees up and 60 degrees west of south, seen as an
angular map from the sky's centre with `pyrad demo`'s view and flip (PROBE_VIEW, PROBE_FLIP),
made BY RADIANCE. One rpict ray a pixel hits or misses a sun smaller than a pixel by chance,
so the sky is rendered with -dv- (the sun disc invisible) and the sun's energy, gensky's
radiance x its solid angle, is put back into the four pixels around its direction (bilinear
weights: each pixel then holds its mean radiance, as a supersampled capture would).

The tutorial's IBL scene (scenes/scene_ibl.rad) lit by it, the sun behind the balls on the
camera's left, is the scene the issue's "sunny probe" measurements use.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import ibl_probe as ibl
from pyrad.commands.demo import PROBE_FLIP, PROBE_VIEW, scene_with_probe
from pyrad.image import read_picture, write_picture
from pyrad.probes.extract import pixel_grid
from pyrad.probes.mappings import direction_to_angular

REPO = Path(__file__).resolve().parent.parent
GENSKY = "gensky -ang 35 60 +s"
SKY = f"!{GENSKY}\n\n" + ibl.SKY_GLOWS
PROBE_NAME = "sunny_probe.hdr"
SCENE_NAME = "scene_ibl_sunny.rad"


def gensky_sun(text: str) -> tuple[float, np.ndarray, float]:
    """gensky's sun: radiance, direction in gensky's world (x east, y north, z up), angle."""
    words = text.split()
    light = words.index("solar", words.index("light"))
    radiance = float(words[light + 4])
    source = words.index("source")
    reals = [float(w) for w in words[source + 4:source + 8]]
    return radiance, np.array(reals[:3]), reals[3]


def tutorial_direction(sky_direction) -> np.ndarray:
    """gensky's (x, y, z) in the tutorial's world: (x, z, -y) (pyrad demo's PROBE_VIEW)."""
    x, y, z = sky_direction
    d = np.array([x, z, -y], np.float64)
    return d / np.linalg.norm(d)


def add_sun(picture: np.ndarray, direction, energy: float) -> None:
    """Put a point sun's energy (radiance x solid angle) into the four pixels of an angular
    map (rows, cols, 3; top row first) around its direction, in proportion to the bilinear
    weights of colorpict's positions (pixel k at k / (n - 1), rows from the bottom)."""
    n = picture.shape[0]
    u, v = direction_to_angular(np.asarray(direction, np.float64)[None])
    cu, cv = float(u[0]) * (n - 1), float(v[0]) * (n - 1)
    _, omega = pixel_grid(n, n)
    c0, r0 = int(cu), int(cv)
    for dc in (0, 1):
        for dr in (0, 1):
            weight = (1 - abs(cu - c0 - dc)) * (1 - abs(cv - r0 - dr))
            row = n - 1 - (r0 + dr)
            picture[row, c0 + dc] += weight * energy / omega[row, c0 + dc]


def make_probe(radiance, work: Path, size: int = 128) -> Path:
    """work/PROBE_NAME: Radiance's sky with -dv-, flipped, plus the sun (kept if there)."""
    work = Path(work)
    probe = work / PROBE_NAME
    if probe.exists():
        return probe
    (work / "sunny_sky.rad").write_text(SKY)
    (work / "sunny_sky.oct").write_bytes(radiance.run("oconv", "sunny_sky.rad", cwd=work).stdout)
    raw = radiance.run("rpict", "-w", "-dv-", *PROBE_VIEW.split(), "-x", size, "-y", size,
                       "-ps", 1, "sunny_sky.oct", cwd=work).stdout
    (work / "sunny_unflipped.hdr").write_bytes(raw)
    (work / "sunny_sky.hdr").write_bytes(
        radiance.run("pflip", *PROBE_FLIP.split(), "sunny_unflipped.hdr", cwd=work).stdout)
    rgb, header = read_picture(work / "sunny_sky.hdr")
    sky = radiance.run(*GENSKY.split(), cwd=work).stdout.decode()
    sun_radiance, sun_direction, angle = gensky_sun(sky)
    energy = sun_radiance * 2 * math.pi * (1 - math.cos(math.radians(angle) / 2))
    rgb = rgb.astype(np.float64)
    add_sun(rgb, tutorial_direction(sun_direction), energy)
    write_picture(probe, rgb.astype(np.float32), header)
    return probe


def stage_scene(radiance, work: Path, size: int = 128) -> Path:
    """work/ with the tutorial's IBL scene lit by the sunny probe and camera.vp."""
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    make_probe(radiance, work, size)
    (work / "camera.vp").write_bytes((REPO / "scenes" / "camera.vp").read_bytes())
    scene = work / SCENE_NAME
    scene.write_text(scene_with_probe((REPO / "scenes" / "scene_ibl.rad").read_text(),
                                      PROBE_NAME))
    return scene
