"""plastic and metal (pyrad.materials.normal) against Radiance's rtrace and analytic results.

The oracle scenes hold one distant source (the sun) and, per material, a large floor tile
with a ball above it. rtrace runs with noise-free settings: -dj 0 (sun sampled at its
centre), -ds 0, and -ss 0, under which Radiance still sends a rough surface's SPECULAR ray
but exactly in the mirror direction; with -st 1 rough speculars are below threshold and join
the ambient term instead. A SPECULAR or ambient ray never counts the sun (the direct
calculation does), so every value is deterministic and pyrad must agree to 1%.
Sampled lobes (-ss 1, -ss 8) are compared by averages over many rays.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrad.errors import SceneError
from pyrad.render.plugins import implementation, load_implementations
from pyrad.scene.types import TYPES
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams, apply_render_option
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

SUN = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
SUN_RADIANCE = 1e3
SUN_OMEGA = 2 * math.pi * (1 - math.cos(math.radians(0.25)))
NOISE_FREE = ["-dj", "0", "-ds", "0", "-ss", "0"]

PLASTICS = [f"plastic 0 0 5 .6 .5 .4 {spec} {rough}"
            for rough in (0, 0.05, 0.2) for spec in (0, 0.05, 0.1, 0.2)]
METALS = [f"metal 0 0 5 .7 .5 .3 {spec} {rough}"
          for rough in (0, 0.05, 0.2) for spec in (0, 0.05, 0.5, 1)]
TILE = 20.0


def sun_text() -> str:
    return ("void light sun 0 0 3 1e3 1e3 1e3\n"
            "sun source s 0 0 4 {:.12g} {:.12g} {:.12g} 0.5\n".format(*SUN))


def tiles_scene(materials: list[str]) -> str:
    """One floor tile (z = 0) and one ball per material, in a row along x."""
    lines = [sun_text()]
    for k, material in enumerate(materials):
        kind, *args = material.split()
        x0 = k * TILE
        lines.append(f"void {kind} m{k} {' '.join(args)}")
        lines.append(f"m{k} polygon floor{k} 0 0 12 {x0} 0 0 {x0 + TILE} 0 0 "
                     f"{x0 + TILE} {TILE} 0 {x0} {TILE} 0")
        lines.append(f"m{k} sphere ball{k} 0 0 4 {x0 + 10} 10 1 0.5")
    return "\n".join(lines) + "\n"


def tile_rays(k: int) -> np.ndarray:
    """Rays (origin, direction) at tile k: incidence 0..85 degrees from four azimuths, rays
    near the mirror direction of the sun, one ray into the ball's shadow, rays at the ball."""
    x0 = k * TILE
    target = np.array([x0 + 5.0, 5.0, 0.0])
    rays = []
    for theta in np.radians(np.arange(0, 86, 5)):
        for phi in np.radians([0, 90, 180, 215]):
            d = -np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                           math.cos(theta)])
            rays.append([*(target - 2 * d), *d])
    mirror = np.array([SUN[0], SUN[1], -SUN[2]])
    for tilt in (0.0, 0.01, 0.03, 0.06, 0.12, 0.25):
        d = mirror + [tilt, 0.0, 0.0]
        d /= np.linalg.norm(d)
        rays.append([*(target - 2 * d), *d])
    ball = np.array([x0 + 10, 10, 1.0])
    shadow = ball - SUN * (ball[2] / SUN[2])
    rays.append([*(shadow + [0, 0, 2]), 0, 0, -1])
    for a in np.radians(np.arange(0, 80, 10)):
        rays.append([ball[0] - 2, ball[1], ball[2] + 0.45 * math.sin(a), 1, 0, 0])
        rays.append([ball[0] + 0.45 * math.sin(a), ball[1] - 2, ball[2] + 0.2, 0, 1, 0])
    return np.array(rays)


def rtrace(radiance, tmp_path, text: str, rays: np.ndarray, options: list[str]) -> np.ndarray:
    scene = tmp_path / "scene.rad"
    scene.write_text(text)
    octree = radiance.run("oconv", scene).stdout
    (tmp_path / "scene.oct").write_bytes(octree)
    data = "".join(" ".join(f"{v:.17g}" for v in row) + "\n" for row in rays).encode()
    out = radiance.run("rtrace", "-h", "-ov", *options, tmp_path / "scene.oct", input=data)
    return np.array([[float(w) for w in line.split()] for line in out.stdout.decode().splitlines()])


def pyrad_params(options: list[str]) -> RenderParams:
    params = RenderParams.for_rtrace()
    i = 0
    while i < len(options):
        used = apply_render_option(params, options, i)
        assert used, options[i]
        i += used
    return params


def pyrad_trace(text: str, rays: np.ndarray, options: list[str]) -> np.ndarray:
    ctx = RenderContext(compile_scene(read_scene_text(text, "scene.rad")),
                        pyrad_params(options))
    return ctx.trace(RayBatch.primary(rays[:, :3], rays[:, 3:]), slots=len(rays))


def assert_close(ours: np.ndarray, theirs: np.ndarray, rel=0.01, floor=1e-6):
    scale = np.maximum(np.abs(theirs), floor)
    worst = np.max(np.abs(ours - theirs) / scale)
    row = int(np.argmax(np.max(np.abs(ours - theirs) / scale, axis=1)))
    assert worst <= rel, f"worst relative error {worst:.3g} at row {row}: " \
        f"pyrad {ours[row]} Radiance {theirs[row]}"


# ----- Radiance oracle ---------------------------------------------------------------------

@pytest.mark.oracle
@pytest.mark.parametrize("options", [
    NOISE_FREE + ["-st", "1"],                                # rough specular below threshold
    NOISE_FREE + ["-st", "0", "-av", ".1", ".2", ".3"],       # sampled (mirror-direction) lobe
    NOISE_FREE + ["-st", ".07", "-av", ".05", ".05", ".05"],  # threshold between specularities
], ids=["st1", "st0-av", "st07-av"])
def test_rtrace_agreement_all_materials(radiance, tmp_path, options):
    materials = PLASTICS + METALS
    rays = np.concatenate([tile_rays(k) for k in range(len(materials))])
    text = tiles_scene(materials)
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    assert theirs.shape == ours.shape
    assert theirs.max() > 100          # some mirror rays do see the sun
    assert_close(ours, theirs)


@pytest.mark.oracle
@pytest.mark.parametrize("back_visible", ["-bv+", "-bv-"])
def test_back_face(radiance, tmp_path, back_visible):
    """Rays from below the floor: -bv+ flips the surface toward the ray (the sun is then
    behind it: only ambient), -bv- lets the ray through to the sun."""
    text = tiles_scene(["plastic 0 0 5 .6 .5 .4 .05 0", "metal 0 0 5 .7 .5 .3 .9 .1"])
    rays = []
    for k in range(2):
        for offset in (0.0, 0.004, 0.5):
            d = SUN + [offset, 0, 0]
            d /= np.linalg.norm(d)
            target = np.array([k * TILE + 3.0, 3.0, 0.0])
            rays.append([*(target - 2 * d), *d])
    rays = np.array(rays)
    options = NOISE_FREE + ["-av", ".1", ".2", ".3", back_visible]
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    assert_close(ours, theirs)
    if back_visible == "-bv-":
        assert theirs[0, 0] == pytest.approx(SUN_RADIANCE, rel=1e-3)


@pytest.mark.oracle
def test_irradiance_mode(radiance, tmp_path):
    """-i: every opaque surface becomes Radiance's Lambertian plastic of reflectance PI."""
    text = tiles_scene(["metal 0 0 5 .7 .5 .3 .9 0", "plastic 0 0 5 .2 .2 .2 0 .1"])
    rays = np.concatenate([tile_rays(0), tile_rays(1)])
    options = NOISE_FREE + ["-i+", "-av", ".01", ".02", ".03"]
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    assert_close(ours, theirs)
    lit = SUN_RADIANCE * SUN_OMEGA * SUN[2] + math.pi * np.array([.01, .02, .03])
    assert ours[0] == pytest.approx(lit, rel=1e-6)     # normal incidence on the floor


@pytest.fixture
def constant_textures(monkeypatch):
    """Stand-ins for texfunc/colorfunc with constant expressions (the pattern engineer's
    real ones evaluate .cal); they add the perturbation / scale the colour as Radiance's do."""
    load_implementations()

    class ConstantTexture:
        def __init__(self, record, ctx):
            self.vector = np.array([float(s) for s in record.strings[:3]])

        def apply(self, ctx, shading):
            shading.pert = shading.pert + self.vector

    class ConstantColour(ConstantTexture):
        def apply(self, ctx, shading):
            shading.pcol = shading.pcol * self.vector

    monkeypatch.setattr(TYPES["texfunc"], "impl", ConstantTexture)
    monkeypatch.setattr(TYPES["colorfunc"], "impl", ConstantColour)


@pytest.mark.oracle
@pytest.mark.parametrize("options", [NOISE_FREE + ["-st", "1", "-av", ".1", ".1", ".1"],
                                     NOISE_FREE + ["-st", "0", "-bv+"]], ids=["st1", "st0"])
def test_texture_and_pattern(radiance, tmp_path, constant_textures, options):
    """A constant normal perturbation and a constant pattern colour, on the front and back
    (the perturbation flips with the surface) of plastic and metal."""
    materials = ["plastic 0 0 5 .6 .5 .4 .05 0", "metal 0 0 5 .7 .5 .3 .9 0",
                 "plastic 0 0 5 .6 .5 .4 .05 .1", "metal 0 0 5 .7 .5 .3 .8 .05"]
    text = sun_text() + "void texfunc tilt 4 0.15 -0.1 0.05 . 0 0\n" \
        "tilt colorfunc tint 4 .5 .8 1 . 0 0\n"
    rays = []
    for k, material in enumerate(materials):
        kind, *args = material.split()
        x0 = k * TILE
        text += f"tint {kind} m{k} {' '.join(args)}\n"
        text += (f"m{k} polygon floor{k} 0 0 12 {x0} 0 0 {x0 + TILE} 0 0 "
                 f"{x0 + TILE} {TILE} 0 {x0} {TILE} 0\n")
        text += f"m{k} sphere ball{k} 0 0 4 {x0 + 10} 10 1 0.5\n"
        rays.append(tile_rays(k))
        below = np.array([x0 + 3.0, 3.0, 0.0])
        rays.append(np.array([[*(below - 2 * d), *d] for d in
                              (np.array([0.1, 0.2, 1]) / np.linalg.norm([0.1, 0.2, 1]),)]))
    rays = np.concatenate(rays)
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    assert_close(ours, theirs)


@pytest.mark.oracle
@pytest.mark.parametrize("material,sampling", [
    ("metal 0 0 5 .7 .5 .3 .9 .15", "1"),
    ("plastic 0 0 5 .6 .5 .4 .2 .1", "1"),
    ("metal 0 0 5 .7 .5 .3 .9 .2", "8"),
])
def test_sampled_lobe_mean(radiance, tmp_path, material, sampling):
    """Sampled SPECULAR rays (-ss 1 one per hit, -ss 8 eight with the W-G-M-D weights) see
    a glowing quarter of the sky (a glow source, never sampled directly); the mean over many
    rays must agree with Radiance's mean."""
    kind, *args = material.split()
    text = ("void glow skyglow 0 0 4 1 1 1 0\n"
            "skyglow source sky 0 0 4 1 0 0.4 90\n"
            f"void {kind} m {' '.join(args)}\n"
            "m polygon floor 0 0 12 -50 -50 0 50 -50 0 50 50 0 -50 50 0\n")
    d = np.array([0.5, 0.0, -1.0]) / np.linalg.norm([0.5, 0, -1])
    n = 20000
    rays = np.tile([*(np.array([0.0, 0.0, 0.0]) - 2 * d), *d], (n, 1))
    options = ["-dj", "0", "-ds", "0", "-st", "0", "-ss", sampling, "-lr", "8", "-lw", "1e-4"]
    theirs = rtrace(radiance, tmp_path, text, rays, options).mean(axis=0)
    ours = pyrad_trace(text, rays, options)
    spread = math.sqrt(2) * ours.std(axis=0) / math.sqrt(n)     # both means are noisy
    assert ours.std(axis=0).max() > 0       # really sampled
    assert np.all(np.abs(ours.mean(axis=0) - theirs) <= 4 * spread + 0.002 * theirs), \
        (ours.mean(axis=0), theirs)


# ----- analytic results ----------------------------------------------------------------------

@pytest.mark.parametrize("options", [NOISE_FREE + ["-lw", "0", "-lr", "8", "-st", "1"],
                                     NOISE_FREE + ["-lw", "0", "-lr", "8", "-st", "0", "-av", ".1", ".2",
                                                   ".3"]])
def test_like_materials_shaded_together_give_what_each_gives_alone(monkeypatch, options):
    """Small groups of plastic and metal hits shade as one group per smoothness
    (RenderContext._merged_groups, NormalMaterial.shade_together); where nothing is random
    (-dj 0 -ds 0 -ss 0, and -lw 0 -lr 8: no Russian roulette) that changes no value beyond the
    order of additions."""
    from pyrad.materials.normal import NormalMaterial
    from pyrad.render import integrator
    materials = PLASTICS + METALS
    text = tiles_scene(materials)
    rays = np.vstack([tile_rays(k) for k in range(len(materials))])
    assert len(rays) <= integrator.MERGE_ROWS
    merged = []
    together = NormalMaterial.shade_together

    def counting(ctx, shading, models, counts):
        merged.append(len(models))
        together(ctx, shading, models, counts)
    monkeypatch.setattr(NormalMaterial, "shade_together", staticmethod(counting))
    joined = pyrad_trace(text, rays, options)
    assert merged and max(merged) >= 8          # smooth and rough groups of many modifiers
    monkeypatch.setattr(integrator, "MERGE_ROWS", 0)
    apart = pyrad_trace(text, rays, options)
    np.testing.assert_allclose(joined, apart, rtol=1e-12, atol=1e-15)


def test_lambertian_plane_is_rho_e_over_pi():
    rho = np.array([0.2, 0.5, 0.8])
    av = np.array([0.03, 0.02, 0.01])
    text = sun_text() + f"void plastic lamb 0 0 5 {rho[0]} {rho[1]} {rho[2]} 0 0\n" \
        "lamb polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0\n"
    theta = np.radians(np.arange(0, 86, 5))
    d = -np.stack([np.sin(theta), np.zeros_like(theta), np.cos(theta)], axis=1)
    rays = np.concatenate([np.array([1.0, 2.0, 0.0]) - 3 * d, d], axis=1)
    values = pyrad_trace(text, rays, NOISE_FREE + ["-av", *map(str, av)])
    irradiance = SUN_RADIANCE * SUN_OMEGA * SUN[2]
    expected = rho * irradiance / math.pi + rho * av
    np.testing.assert_allclose(values, np.broadcast_to(expected, values.shape), rtol=1e-9)


def test_shadow_rays_are_blocked():
    """An opaque plastic between a point and the sun leaves only the ambient term."""
    text = sun_text() + "void plastic white 0 0 5 .5 .5 .5 0 0\n" \
        "white polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0\n" \
        "void metal roof 0 0 5 .5 .5 .5 .9 0\n" \
        "roof polygon lid 0 0 12 -10 -10 1 10 -10 1 10 10 1 -10 10 1\n"
    rays = np.array([[0, 0, 0.5, 0, 0, -1], [50, 0, 0.5, 0, 0, -1]], float)
    values = pyrad_trace(text, rays, NOISE_FREE + ["-av", ".2", ".2", ".2"])
    np.testing.assert_allclose(values[0], 0.5 * 0.2, rtol=1e-12)
    assert values[1, 0] > values[0, 0] + 0.5 * SUN_RADIANCE * SUN_OMEGA * SUN[2] / math.pi * 0.99


def test_perfect_mirror_sees_sun_with_fresnel_colour():
    """metal spec 1, roughness 0: the mirror ray brings the sun times Radiance 6's estimate
    f + colour (1 - f), f = exp(-5.85 cos) - 0.00202943064."""
    text = sun_text() + "void metal chrome 0 0 5 .8 .6 .4 1 0\n" \
        "chrome polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0\n"
    d = np.array([SUN[0], SUN[1], -SUN[2]])
    values = pyrad_trace(text, np.array([[*(-2 * d), *d]]), NOISE_FREE)
    f = math.exp(-5.85 * SUN[2]) - 0.00202943064
    expected = SUN_RADIANCE * (f + np.array([.8, .6, .4]) * (1 - f))
    np.testing.assert_allclose(values[0], expected, rtol=1e-9)


# ----- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("args", ["0 0 4 .5 .5 .5 0", "0 0 6 .5 .5 .5 0 0 0"])
def test_bad_number_of_arguments(args):
    text = sun_text() + f"void plastic bad {args}\n" \
        "bad polygon floor 0 0 12 -1 -1 0 1 -1 0 1 1 0 -1 1 0\n"
    with pytest.raises(SceneError, match="bad number of arguments|needs 5 real|argument"):
        pyrad_trace(text, np.array([[0, 0, 1, 0, 0, -1.0]]), NOISE_FREE)


def test_models_are_registered_opaque():
    load_implementations()
    for name in ("plastic", "metal"):
        assert TYPES[name].light is False
        assert TYPES[name].transparent is False
    assert implementation("plastic2") is None and implementation("metal2") is None
