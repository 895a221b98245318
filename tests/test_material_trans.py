"""trans (pyrad.materials.trans) against Radiance's rtrace.

Deterministic comparisons use noise-free settings: -dj 0 -ds 0 (the sun sampled at its
centre), -ss 0 (a rough surface's SPECULAR rays go exactly in the mirror and the transmitted
directions) and -lr 12 -lw 1e-9 (a fixed depth instead of rtrace's Russian roulette, whose
draws differ); -st 0, 0.2 and 1 put the rough parts above and below the threshold. Radiance
prints 7 significant digits; pyrad must agree to 1e-5. The sampled lobes (-ss 1, -ss 8) and
source jitter (-dj) are compared by means over many rays, within 4 standard deviations of
the two means' difference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrad.errors import SceneError
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams, apply_render_option
from pyrad.render.plugins import implementation
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text
from pyrad.scene.types import TYPES

NOISE_FREE = ["-dr", "0", "-dj", "0", "-ds", "0", "-ss", "0", "-lr", "12", "-lw", "1e-9",
              "-av", ".1", ".2", ".3"]
REL = 1e-5
SUN_DIRECTION = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
SUN = "void light sun 0 0 3 1e3 1e3 1e3\nsun source s 0 0 4 0.3 0.2 1 0.5\n"
# A pane and a ball of the trans under test, over a floor, beside a wall and a glossy ball.
ROOM = """void plastic red 0 0 5 .7 .2 .2 0 0
void plastic blue 0 0 5 .2 .2 .7 .05 0
tm polygon pane 0 0 12 -10 -10 2 10 -10 2 10 10 2 -10 10 2
tm sphere ball 0 0 4 3 3 4 1
red polygon floor 0 0 12 -10 -10 0 10 -10 0 10 10 0 -10 10 0
blue sphere b2 0 0 4 -3 -2 1 0.8
red polygon wall 0 0 12 -6 -10 0 -6 10 0 -6 10 8 -6 -10 8
"""
MATERIALS = [
    "void trans tm 0 0 7 .6 .5 .4 .05 0 .5 .6",       # smooth: Fresnel, TRANS and mirror rays
    "void trans tm 0 0 7 .6 .5 .4 0 0 .8 1",          # clear, no reflection
    "void trans tm 0 0 7 .6 .5 .4 0 0 1 1",           # 100% pure specular transmission
    "void trans tm 0 0 7 .6 .5 .4 .05 .1 .5 .6",      # rough: both lobes
    "void trans tm 0 0 7 .6 .5 .4 .05 .15 .7 .2",     # rough, mostly translucent
    "void trans tm 0 0 7 .6 .5 .4 .03 .05 1 0",       # rough reflection, diffuse transmission
]


def room_rays(n: int = 400, seed: int = 3) -> np.ndarray:
    """Random rays through the room (both sides of the pane, shadows through it), rays
    looking at the sun through the pane from below, and rays at the sun's image from above."""
    rng = np.random.default_rng(seed)
    origin = rng.uniform(-5, 5, (n, 3))
    origin[:, 2] = rng.uniform(0.3, 7, n)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    at_sun = [[x, x / 2, 1, *SUN_DIRECTION] for x in np.linspace(-4, 4, 9)]
    image = SUN_DIRECTION * [1, 1, -1]
    at_image = [[x - 3 * image[0], -3 * image[1], 2 - 3 * image[2], *image]
                for x in np.linspace(-4, 4, 9)]
    return np.vstack([np.hstack([origin, direction]), at_sun, at_image])


def rtrace(radiance, tmp_path, text: str, rays: np.ndarray, options: list[str]) -> np.ndarray:
    """Radiance's rtrace -ov values for the rays (origin, direction per row)."""
    scene = tmp_path / "scene.rad"
    scene.write_text(text)
    (tmp_path / "scene.oct").write_bytes(radiance.run("oconv", scene).stdout)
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


def assert_close(ours: np.ndarray, theirs: np.ndarray, rel: float = REL, floor: float = 1e-6):
    assert ours.shape == theirs.shape
    error = np.abs(ours - theirs) / np.maximum(np.abs(theirs), floor)
    row = int(np.argmax(error.max(axis=1)))
    assert error.max() <= rel, f"worst relative error {error.max():.3g} at row {row}: " \
        f"pyrad {ours[row]} Radiance {theirs[row]}"


def assert_same_mean(ours: np.ndarray, theirs: np.ndarray):
    """Means of two samples of the same random quantity agree within 4 standard deviations
    of their difference (both are noisy)."""
    n = len(ours)
    spread = np.sqrt(ours.var(axis=0) / n + theirs.var(axis=0) / n)
    assert ours.std(axis=0).max() > 0 and theirs.std(axis=0).max() > 0    # really sampled
    assert np.all(np.abs(ours.mean(axis=0) - theirs.mean(axis=0)) <= 4 * spread + 1e-9), \
        (ours.mean(axis=0), theirs.mean(axis=0), spread)


# ----- Radiance oracle: deterministic -------------------------------------------------------

@pytest.mark.oracle
@pytest.mark.parametrize("material", MATERIALS)
@pytest.mark.parametrize("extra", [["-st", "0", "-bv+"], ["-st", ".2", "-bv-"], ["-st", "1"]],
                         ids=["st0", "st.2-bv-", "st1"])
def test_rtrace_agreement(radiance, tmp_path, material, extra):
    text = SUN + material + "\n" + ROOM
    rays = room_rays()
    options = NOISE_FREE + extra
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    assert (theirs.max(axis=1) > 0).mean() > 0.4     # most rays find something
    assert_close(ours, theirs)


@pytest.mark.oracle
@pytest.mark.parametrize("material", [MATERIALS[0], MATERIALS[3]], ids=["smooth", "rough"])
@pytest.mark.parametrize("threshold", ["0", "1"])
def test_texture_and_pattern(radiance, tmp_path, material, threshold):
    """A constant normal perturbation and pattern colour, seen from both sides: the
    perturbation flips with the surface and bends the transmitted direction."""
    text = SUN + "void texfunc tilt 4 0.15 -0.1 0.05 . 0 0\n" \
        "tilt colorfunc tint 4 .5 .8 1 . 0 0\n" + material.replace("void", "tint", 1) + \
        "\n" + ROOM
    rays = room_rays(seed=4)
    options = NOISE_FREE + ["-st", threshold]
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    assert_close(pyrad_trace(text, rays, options), theirs)


@pytest.mark.oracle
@pytest.mark.parametrize("material", [MATERIALS[0], MATERIALS[4], MATERIALS[5]],
                         ids=["smooth", "rough", "diffuse-transmission"])
def test_ambient_from_both_sides(radiance, tmp_path, material):
    """-ab 1 between two uniform glowing half skies (bright warm above, dim blue below):
    every hemisphere sample of one side sees that side's sky, so the ambient value of
    each side is exact and the front and back are told apart."""
    text = ("void glow above 0 0 4 1 .8 .6 0\nabove source up 0 0 4 0 0 1 180\n"
            "void glow below 0 0 4 .1 .2 .4 0\nbelow source down 0 0 4 0 0 -1 180\n"
            + material + "\n"
            "tm polygon pane 0 0 12 -1e4 -1e4 0 1e4 -1e4 0 1e4 1e4 0 -1e4 1e4 0\n")
    angles = np.radians([0, 20, 40, 60, 80])
    rays = [[0, 0, 1, math.sin(a), 0, -math.cos(a)] for a in angles] + \
        [[0, 0, -1, math.sin(a), 0, math.cos(a)] for a in angles]
    rays = np.array(rays)
    options = ["-dr", "0", "-ab", "1", "-aa", "0", "-ad", "64", "-as", "0", "-ss", "0",
               "-st", ".2", "-av", ".05", ".05", ".05", "-lr", "12", "-lw", "1e-9"]
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    assert_close(pyrad_trace(text, rays, options), theirs)


# ----- Radiance oracle: sampled ------------------------------------------------------------

@pytest.mark.oracle
@pytest.mark.parametrize("sampling", ["1", "8"])
def test_sampled_lobes_mean(radiance, tmp_path, sampling):
    """SPECULAR rays into both lobes of a rough trans (one per hit with -ss 1, eight with
    -ss 8) see small glowing discs straight above and below; the fraction of each lobe
    that lands on its disc must agree with Radiance's."""
    text = ("void glow above 0 0 4 1 .8 .6 0\nabove source up 0 0 4 0 0 1 20\n"
            "void glow below 0 0 4 .1 .2 .4 0\nbelow source down 0 0 4 0 0 -1 20\n"
            "void trans tm 0 0 7 .6 .5 .4 .1 .15 .8 .7\n"
            "tm polygon pane 0 0 12 -1e4 -1e4 0 1e4 -1e4 0 1e4 1e4 0 -1e4 1e4 0\n")
    d = np.array([0.1, 0.0, -1.0]) / np.linalg.norm([0.1, 0.0, -1.0])
    n = 20000
    rays = np.tile([*(-2 * d), *d], (n, 1))
    options = ["-dr", "0", "-dj", "0", "-ds", "0", "-st", "0", "-ss", sampling,
               "-lr", "12", "-lw", "1e-4", "-av", "0", "0", "0"]
    assert_same_mean(pyrad_trace(text, rays, options),
                     rtrace(radiance, tmp_path, text, rays, options))


@pytest.mark.oracle
def test_jittered_source_through_rough_trans(radiance, tmp_path):
    """-dj .7: the sun (5 degrees) sampled at jittered points through a rough trans, seen
    4 degrees off the transmitted direction; Radiance widens the transmitted lobe by the
    whole source size whatever -dj (unlike the reflected lobe of flat surfaces)."""
    text = ("void light sun 0 0 3 1e3 1e3 1e3\nsun source s 0 0 4 0 0 -1 5\n"
            "void trans tm 0 0 7 .6 .5 .4 .05 .03 .7 .8\n"
            "tm polygon pane 0 0 12 -1e3 -1e3 0 1e3 -1e3 0 1e3 1e3 0 -1e3 1e3 0\n")
    d = np.array([math.sin(math.radians(4)), 0, -1.0])
    d /= np.linalg.norm(d)
    n = 20000
    rays = np.tile([*(-2 * d), *d], (n, 1))
    options = ["-dr", "0", "-dj", ".7", "-ds", "0", "-ss", "0", "-st", "1", "-av", "0", "0",
               "0", "-lr", "12", "-lw", "1e-9"]
    assert_same_mean(pyrad_trace(text, rays, options),
                     rtrace(radiance, tmp_path, text, rays, options))


# ----- analytic results ----------------------------------------------------------------------

def test_clear_pane_passes_the_sun_and_its_shadow_rays():
    """trans 0 0 1 1 (no reflection, all transmitted specularly): the sun seen through it
    and a floor lit through it both lose exactly the colour."""
    color = np.array([.6, .5, .4])
    text = SUN + "void trans clear 0 0 7 .6 .5 .4 0 0 1 1\n" \
        "clear polygon pane 0 0 12 -100 -100 1 100 -100 1 100 100 1 -100 100 1\n" \
        "void plastic white 0 0 5 .5 .5 .5 0 0\n" \
        "white polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0\n"
    rays = np.array([[0, 0, 0.5, *SUN_DIRECTION], [0, 0, 0.5, 0, 0, -1]])
    values = pyrad_trace(text, rays, ["-dr", "0", "-dj", "0", "-ds", "0", "-av", "0", "0",
                                      "0"])
    np.testing.assert_allclose(values[0], 1e3 * color, rtol=1e-12)
    omega = 2 * math.pi * (1 - math.cos(math.radians(0.25)))
    np.testing.assert_allclose(values[1], 0.5 / math.pi * 1e3 * omega * SUN_DIRECTION[2]
                               * color, rtol=1e-9)


def test_rough_trans_stops_shadow_rays():
    """A rough pane passes source light only through the direct calculation's
    transmitted lobe at its own hit points: a shadow ray from the floor below stops at it,
    leaving the floor only its ambient light."""
    text = SUN + "void trans frosted 0 0 7 .6 .5 .4 0 .1 1 1\n" \
        "frosted polygon pane 0 0 12 -100 -100 1 100 -100 1 100 100 1 -100 100 1\n" \
        "void plastic white 0 0 5 .5 .5 .5 0 0\n" \
        "white polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0\n"
    value = pyrad_trace(text, np.array([[0, 0, 0.5, 0, 0, -1]]),
                        ["-dr", "0", "-dj", "0", "-ds", "0", "-ss", "0", "-av", ".2", ".2",
                         ".2"])
    np.testing.assert_allclose(value[0], 0.5 * 0.2, rtol=1e-12)


# ----- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("arguments,message", [
    ("0 0 5 .5 .5 .5 0 0", "trans needs 7 real arguments, got 5"),
    ("0 0 8 .5 .5 .5 0 0 .5 .5 1", "trans needs 7 real arguments, got 8"),
])
def test_bad_number_of_arguments(arguments, message):
    text = SUN + f"void trans bad {arguments}\n" \
        "bad polygon pane 0 0 12 -1 -1 0 1 -1 0 1 1 0 -1 1 0\n"
    with pytest.raises(SceneError, match=rf"^bad\.rad:3: {message}"):
        compile_scene(read_scene_text(text, "bad.rad"))


def test_model_checks_its_own_arguments():
    """The model refuses a record with the wrong count too (compiled scenes are read back
    from files pyrad did not necessarily write)."""
    from pyrad.scene.compiled import ModifierRecord
    record = ModifierRecord(type="trans", name="odd", kind="material", modifier=-1,
                            strings=[], reals=[.5] * 6, file="odd.rad", line=7)
    with pytest.raises(SceneError, match=r"^odd\.rad:7: trans 'odd': bad number of arguments"):
        implementation("trans")(record, None)


def test_registered_transparent_and_flipping():
    assert implementation("trans") is not None
    info = TYPES["trans"]
    assert info.transparent and info.flips_surface and not info.light
