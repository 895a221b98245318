"""mirror (pyrad.materials.mirror) against Radiance's rtrace, and its refusals.

The oracle scenes hold the sun, flat and curved mirrors, diffuse and rough plastic. rtrace runs
with -dr 0 (no virtual sources: pyrad has none yet) and noise-free settings: -dj 0 -ds 0 (the
sun sampled at its centre) and -ss 0 -st 0 (a rough surface's SPECULAR ray goes exactly in
the mirror direction, so rays of that type reach the mirrors deterministically). Radiance
prints 7 significant digits; pyrad must agree to 1e-5.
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

NOISE_FREE = ["-dr", "0", "-dj", "0", "-ds", "0", "-ss", "0", "-st", "0", "-lr", "12",
              "-lw", "1e-9", "-av", ".1", ".2", ".3"]
REL = 1e-5
SUN = "void light sun 0 0 3 1e3 1e3 1e3\nsun source s 0 0 4 0.3 0.2 1 0.5\n"
OTHERS = """void plastic red 0 0 5 .7 .2 .2 0 0
void plastic alt 0 0 5 .2 .7 .2 0 0
void plastic rough 0 0 5 .3 .3 .3 .1 .1
void texfunc tilt 4 0.15 -0.1 0.05 . 0 0
tilt colorfunc tint 4 .5 .8 1 . 0 0
"""
GEOMETRY = """mir polygon floor 0 0 12 -10 -10 0 10 -10 0 10 10 0 -10 10 0
mir sphere ball 0 0 4 0 0 3 1
mir ring disc 0 0 8 -3 -3 5 0.3 0.2 -1 0 1.5
red polygon ceiling 0 0 12 -10 -10 8 -10 10 8 0 10 8 0 -10 8
rough sphere rball 0 0 4 3 0 1 1
rough polygon wall 0 0 12 -6 -10 0 -6 10 0 -6 10 8 -6 -10 8
red polygon north 0 0 12 -10 10 0 10 10 0 10 10 8 -10 10 8
red polygon south 0 0 12 -10 -10 0 -10 -10 8 10 -10 8 10 -10 0
red polygon east 0 0 12 10 -10 0 10 -10 8 10 10 8 10 10 0
"""


def random_rays(n: int = 400, seed: int = 1) -> np.ndarray:
    """Rays from random points between the floor and the ceiling in random directions
    (front and back faces of every surface, shadows, mirror chains), rays that see the
    sun in the floor mirror, and rays at the backs of the disc and of the ball (from its
    centre)."""
    rng = np.random.default_rng(seed)
    origin = rng.uniform(-4, 4, (n, 3))
    origin[:, 2] = rng.uniform(0.5, 7, n)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    sun_in_floor = np.array([0.3, 0.2, -1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    for x in np.linspace(1, 4, 7):
        target = np.array([x, -x / 2, 0.0])
        origin = np.vstack([origin, target - 3 * sun_in_floor])
        direction = np.vstack([direction, sun_in_floor])
    backs = [[-3, -3, 7, 0, 0, -1], [-2.5, -3, 7, 0, 0, -1], [-3, -2, 7, -0.3, -0.3, -1]]
    backs += [[0, 0, 3, *axis] for axis in np.vstack([np.eye(3), -np.eye(3)])]
    backs = np.array(backs, float)
    backs[:, 3:] /= np.linalg.norm(backs[:, 3:], axis=1, keepdims=True)
    return np.vstack([np.hstack([origin, direction]), backs])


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


def render_context(text: str, params: RenderParams, name: str = "scene.rad") -> RenderContext:
    return RenderContext(compile_scene(read_scene_text(text, name)), params)


def pyrad_trace(text: str, rays: np.ndarray, options: list[str]) -> np.ndarray:
    ctx = render_context(text, pyrad_params(options))
    return ctx.trace(RayBatch.primary(rays[:, :3], rays[:, 3:]), slots=len(rays))


def assert_close(ours: np.ndarray, theirs: np.ndarray, rel: float = REL, floor: float = 1e-6):
    assert ours.shape == theirs.shape
    error = np.abs(ours - theirs) / np.maximum(np.abs(theirs), floor)
    row = int(np.argmax(error.max(axis=1)))
    assert error.max() <= rel, f"worst relative error {error.max():.3g} at row {row}: " \
        f"pyrad {ours[row]} Radiance {theirs[row]}"


def mirror_scene(mirror: str) -> str:
    return SUN + OTHERS + mirror + "\n" + GEOMETRY


# ----- Radiance oracle ---------------------------------------------------------------------

@pytest.mark.oracle
@pytest.mark.parametrize("mirror", [
    "void mirror mir 0 0 3 .8 .6 .4",
    "void mirror mir 1 alt 0 3 .8 .6 .4",       # alternate material for most rays
    "void mirror mir 1 void 0 3 .8 .6 .4",      # alternate: transparent
    "tint mirror mir 0 0 3 .8 .6 .4",           # pattern colour and normal perturbation
], ids=["plain", "alternate", "alternate-void", "textured"])
@pytest.mark.parametrize("extra", [[], ["-bv-"]], ids=["bv+", "bv-"])
def test_rtrace_agreement(radiance, tmp_path, mirror, extra):
    text = mirror_scene(mirror)
    rays = random_rays()
    options = NOISE_FREE + extra
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    assert (theirs.max(axis=1) > 0).mean() > 0.4     # most rays find something
    if mirror == "void mirror mir 0 0 3 .8 .6 .4":
        assert theirs.max() > 100        # the rays aimed at the sun's image in the floor
    assert_close(ours, theirs, rel=REL)


@pytest.mark.oracle
def test_outer_texture_reaches_the_alternate(radiance, tmp_path):
    """A texture met before the mirror in the chain (surface -> texture -> mirror) applies
    to the mirrored rays and to the alternate material alike."""
    text = SUN + OTHERS + "void mirror mir 1 alt 0 3 .8 .6 .4\n" \
        "mir texfunc bump 4 0.1 0.05 0 . 0 0\n" + GEOMETRY.replace("mir polygon", "bump polygon")
    rays = random_rays(seed=2)
    theirs = rtrace(radiance, tmp_path, text, rays, NOISE_FREE)
    assert_close(pyrad_trace(text, rays, NOISE_FREE), theirs, rel=REL)


@pytest.mark.oracle
def test_ambient_rays_see_the_mirror_not_the_alternate(radiance, tmp_path):
    """-ab 1 under a uniform sky: a small grey disc facing a huge mirror floor with an
    alternate material sees, in every hemisphere sample, the mirror reflecting the sky (so
    0.5 x mirror colour, exactly); the alternate (0.2 0.7 0.2 x -av) would give far less."""
    text = """void glow skyglow 0 0 4 1 1 1 0
skyglow source sky 0 0 4 0 0 1 360
void plastic alt 0 0 5 .2 .7 .2 0 0
void mirror mir 1 alt 0 3 .8 .6 .4
mir polygon floor 0 0 12 -1e4 -1e4 0 1e4 -1e4 0 1e4 1e4 0 -1e4 1e4 0
void plastic grey 0 0 5 .5 .5 .5 0 0
grey ring disc 0 0 8 0 0 1  0 0 -1  0 0.01
"""
    rays = np.array([[0, 0, 0.5, 0, 0, 1.0], [0.001, 0.002, 0.5, 0, 0, 1.0]])
    options = ["-dr", "0", "-dj", "0", "-ds", "0", "-ab", "1", "-aa", "0", "-ad", "256",
               "-as", "0", "-av", ".1", ".2", ".3"]
    theirs = rtrace(radiance, tmp_path, text, rays, options)
    ours = pyrad_trace(text, rays, options)
    expected = 0.5 * np.array([.8, .6, .4])
    np.testing.assert_allclose(ours, np.broadcast_to(expected, ours.shape), rtol=1e-9)
    assert_close(ours, theirs, rel=REL)


# ----- analytic results ----------------------------------------------------------------------

def test_reflection_coefficient_and_shadows():
    """A mirror roof over a white floor: the roof casts a shadow (a shadow ray aimed at a
    real source stops at a mirror: relaying is the virtual sources' job), and a ray looking
    up at the roof sees the shadowed floor times the mirror colour; with a void alternate
    the roof lets every ray through."""
    floor = "void plastic white 0 0 5 .5 .5 .5 0 0\n" \
        "white polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0\n"
    roof = "roof polygon lid 0 0 12 -10 -10 1 -10 10 1 10 10 1 10 -10 1\n"   # faces down
    rays = np.array([[0, 0, 0.5, 0, 0, -1], [0, 0, 0.5, 0, 0, 1]], float)
    options = ["-dr", "0", "-dj", "0", "-ds", "0", "-av", ".2", ".2", ".2"]
    opaque = pyrad_trace(SUN + floor + "void mirror roof 0 0 3 .8 .6 .4\n" + roof, rays,
                         options)
    np.testing.assert_allclose(opaque[0], 0.5 * 0.2, rtol=1e-12)     # only ambient
    np.testing.assert_allclose(opaque[1], 0.5 * 0.2 * np.array([.8, .6, .4]), rtol=1e-12)
    clear = pyrad_trace(SUN + floor + "void mirror roof 1 void 0 3 .8 .6 .4\n" + roof, rays,
                        options)
    sun_omega = 2 * math.pi * (1 - math.cos(math.radians(0.25)))
    sunlit = 0.5 / math.pi * 1e3 * sun_omega / np.linalg.norm([0.3, 0.2, 1.0])
    np.testing.assert_allclose(clear[0], 0.5 * 0.2 + sunlit, rtol=1e-9)
    np.testing.assert_allclose(clear[1], 0.0, atol=1e-12)            # the sky above: black


# ----- virtual sources (-dr) -----------------------------------------------------------------

@pytest.mark.parametrize("defaults", [RenderParams.for_rtrace, RenderParams.for_rpict],
                         ids=["rtrace-dr2", "rpict-dr1"])
def test_flat_mirror_with_relays_is_refused(defaults):
    """rtrace's default -dr 2 and rpict's -dr 1 ask for virtual sources, which pyrad does
    not make yet: refused naming the mirror's file:line, never rendered without them."""
    text = SUN + "void mirror mir 0 0 3 .8 .6 .4\n" + \
        "mir polygon floor 0 0 12 -10 -10 0 10 -10 0 10 10 0 -10 10 0\n"
    params = defaults()
    assert params.direct_relays > 0
    # refused when the render starts, as Radiance makes its virtual sources then: whether
    # or not a ray would meet the mirror
    with pytest.raises(SceneError, match=r"^mirrors\.rad:3: mirror 'mir': virtual light "
                       r"sources from mirrors are not implemented yet .*render with -dr 0"):
        render_context(text, params, "mirrors.rad")


def test_relays_refused_on_the_command_line(tmp_path, pyrad_cli):
    scene = tmp_path / "room.rad"
    scene.write_text(SUN + "void mirror glass_wall 0 0 3 .9 .9 .9\n"
                     "glass_wall ring r 0 0 8 0 0 0 0 0 1 0 5\n")
    compiled = pyrad_cli("oconv", scene, check=True).stdout
    (tmp_path / "room.oct").write_bytes(compiled)
    result = pyrad_cli("rtrace", "-h", "-dr", "1", tmp_path / "room.oct", input=b"0 0 1 0 0 -1\n")
    assert result.returncode == 1
    message = result.stderr.decode()
    assert f"{scene}:3: mirror 'glass_wall': virtual light sources" in message
    assert "render with -dr 0" in message
    fine = pyrad_cli("rtrace", "-h", "-dr", "0", tmp_path / "room.oct",
                     input=b"0 0 1 0 0 -1\n", check=True)
    assert fine.stdout.split() == [b"0.000000e+00"] * 3     # the black sky, mirrored


def test_curved_mirror_makes_no_virtual_sources(capsys):
    """Radiance makes virtual sources from polygons and rings only; a mirror ball renders
    at -dr 1 with Radiance's warning."""
    text = SUN + "void mirror chrome 0 0 3 .8 .8 .8\nchrome sphere ball 0 0 4 0 0 0 1\n"
    ctx = render_context(text, RenderParams.for_rpict())
    d = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    value = ctx.trace(RayBatch.primary([2 * d], [-d]), slots=1)   # sees the sun reflected
    np.testing.assert_allclose(value[0], 0.8 * 1e3, rtol=1e-9)
    assert "secondary sources not supported" in capsys.readouterr().err


# ----- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("arguments,message", [
    ("0 0 2 .8 .8", "mirror needs 3 real arguments, got 2"),
    ("0 0 4 .8 .8 .8 1", "mirror needs 3 real arguments, got 4"),
    ("2 alt other 0 3 .8 .8 .8", "mirror needs 0 or 1 string arguments, got 2"),
])
def test_bad_number_of_arguments(arguments, message):
    text = "void plastic alt 0 0 5 .5 .5 .5 0 0\nvoid plastic other 0 0 5 .5 .5 .5 0 0\n" \
        f"void mirror bad {arguments}\n"
    with pytest.raises(SceneError, match=rf"^bad\.rad:3: {message}"):
        compile_scene(read_scene_text(text, "bad.rad"))


def test_alternate_with_own_patterns_is_refused():
    """Radiance never applies a mirror's own patterns to its alternate material's rays;
    pyrad's integrator applies them before the material, so the pair is refused."""
    text = SUN + OTHERS + "tint mirror mir 1 alt 0 3 .8 .6 .4\n" + GEOMETRY
    with pytest.raises(SceneError, match=r"^scene\.rad:8: mirror 'mir': an alternate "
                       "material together with patterns or textures of the mirror's own "
                       r"\('tint'\) is not supported yet"):
        pyrad_trace(text, random_rays(20), NOISE_FREE)


def test_registered_opaque_virtual_light():
    assert implementation("mirror") is not None
    info = TYPES["mirror"]
    assert info.virtual_light and not info.light and not info.transparent
    assert not info.flips_surface           # the back is black, never turned to the ray
    assert pyrad_params(NOISE_FREE).direct_relays == 0
