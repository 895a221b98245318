"""dielectric, interface and glass: analytic optics, invariants, and agreement with rtrace.

Analytic truth: Fresnel's equations in their textbook form (Rs, Rp from Snell's law), the
normal-incidence reflectance ((n-1)/(n+1))^2, Brewster's angle (Rp = 0), total internal
reflection beyond the critical angle, Snell's law for the refracted direction, and radiance
conservation: a clear dielectric in a uniform environment of radiance 1 looks exactly 1.
Oracle: rtrace -ab 0 -lr 8 -lw 1e-5 on spheres, slabs, interfaces and panes in front of
glowing backgrounds of different colours, and rtrace -I under a crystal ball lit by a distant
source (shadow rays refracted through it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pyrad.errors import SceneError
from pyrad.render.interaction import Shading
from pyrad.render.plugins import implementation, load_implementations
from pyrad.scene.types import TYPES
from pyrad.materials.dielectric import Dielectric, Glass, fresnel
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.rays import REFLECTED, REFRACTED, SHADOW, RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.compiled import ModifierRecord
from pyrad.scene.reader import read_scene_text

load_implementations()


# ----- helpers ------------------------------------------------------------------------------

def textbook_reflectance(theta_i: float, n1: float, n2: float) -> float:
    """Unpolarized Fresnel reflectance (Rs + Rp) / 2, 1 under total internal reflection."""
    sin_t = n1 / n2 * math.sin(theta_i)
    if sin_t >= 1.0:
        return 1.0
    ci, ct = math.cos(theta_i), math.sqrt(1 - sin_t * sin_t)
    rs = ((n1 * ci - n2 * ct) / (n1 * ci + n2 * ct)) ** 2
    rp = ((n1 * ct - n2 * ci) / (n1 * ct + n2 * ci)) ** 2
    return 0.5 * (rs + rp)


class Recorder:
    """Stands in for RenderContext: records the rays a material spawns."""

    def __init__(self, params=None):
        self.params = params or RenderParams.for_rtrace()
        self.spawned = []

    def spawn(self, shading, rtype, direction, coef, origin=None, tmax=None, source=None,
              cext=None):
        self.spawned.append((rtype, np.asarray(direction), np.asarray(coef), shading, cext))

    def of_type(self, rtype):
        return [s for s in self.spawned if s[0] == rtype]


def record(kind: str, reals) -> ModifierRecord:
    return ModifierRecord(type=kind, name="m", kind="material", modifier=-1, strings=[],
                          reals=list(reals), file="t.rad", line=3)


def plane_shading(directions, normal=(0.0, 0.0, 1.0), crtype=1) -> Shading:
    d = np.asarray(directions, np.float64).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    n = len(d)
    rays = RayBatch.primary(np.zeros((n, 3)) + [0, 0, 1], d)
    rays.crtype[:] = crtype
    return Shading(rays, np.zeros((n, 3)), np.tile(normal, (n, 1)).astype(float),
                   np.ones(n), np.zeros(n, np.int64), np.zeros((n, 2)))


def incidence(theta_deg: float, from_inside=False):
    """A ray direction hitting the z=0 plane (normal +z) at this angle."""
    t = math.radians(theta_deg)
    return (math.sin(t), 0.0, math.cos(t) if from_inside else -math.cos(t))


def context(text: str, **options) -> RenderContext:
    params = RenderParams.for_rtrace()
    params.max_depth, params.min_weight = 8, 1e-5
    for key, value in options.items():
        setattr(params, key, value)
    return RenderContext(compile_scene(read_scene_text(text, "t.rad")), params)


def pyrad_values(text: str, rays, **options) -> np.ndarray:
    rays = np.asarray(rays, np.float64)
    d = rays[:, 3:] / np.linalg.norm(rays[:, 3:], axis=1, keepdims=True)
    return context(text, **options).trace(RayBatch.primary(rays[:, :3], d))


def rtrace_values(radiance, tmp_path, text: str, rays, *options) -> np.ndarray:
    (tmp_path / "s.rad").write_text(text)
    octree = radiance.run("oconv", "s.rad", cwd=tmp_path).stdout
    (tmp_path / "s.oct").write_bytes(octree)
    lines = "\n".join(" ".join(f"{v:.12g}" for v in ray) for ray in rays) + "\n"
    out = radiance.run("rtrace", "-h", "-ab", "0", "-ov", "-lr", "8", "-lw", "1e-5", *options,
                       "s.oct", input=lines.encode(), cwd=tmp_path).stdout
    return np.array(out.split(), float).reshape(-1, 3)


def assert_close(pyrad, radiance, rel=0.01):
    pyrad, radiance = np.asarray(pyrad), np.asarray(radiance)
    assert np.isfinite(pyrad).all()
    scale = np.maximum(np.abs(radiance), 1e-3)
    worst = np.max(np.abs(pyrad - radiance) / scale)
    assert worst <= rel, f"worst relative difference {worst:.3g}\n{np.c_[pyrad, radiance]}"


BACKGROUND = """
void glow sky 0 0 4 1 1 1 0
sky source everywhere 0 0 4 0 0 1 360
void glow red 0 0 4 2 0.5 0.2 0
red polygon wall 0 0 12  0 -40 -10  40 -40 -10  40 40 -10  0 40 -10
"""


# ----- Fresnel and Snell, analytically --------------------------------------------------------

@pytest.mark.parametrize("n", [1.33, 1.5, 2.4])
def test_normal_incidence_reflectance(n):
    expected = ((n - 1) / (n + 1)) ** 2
    for ratio in (1 / n, n):            # entering and leaving
        refl, cos2, total = fresnel(np.array([1.0]), np.array([ratio]))
        assert refl[0] == pytest.approx(expected, rel=1e-12)
        assert cos2[0] == pytest.approx(1.0) and not total[0]


@pytest.mark.parametrize("n", [1.33, 1.5, 1.7])
def test_brewster_angle_leaves_only_the_perpendicular_half(n):
    theta = math.atan(n)                 # Brewster's angle from outside: Rp = 0
    ct = math.sqrt(1 - (math.sin(theta) / n) ** 2)
    rs = ((math.cos(theta) - n * ct) / (math.cos(theta) + n * ct)) ** 2
    refl, _, _ = fresnel(np.array([math.cos(theta)]), np.array([1 / n]))
    assert refl[0] == pytest.approx(0.5 * rs, rel=1e-10)
    # and from inside, at atan(1/n)
    theta_in = math.atan(1 / n)
    refl_in, _, _ = fresnel(np.array([math.cos(theta_in)]), np.array([n]))
    ct_in = math.sqrt(1 - (n * math.sin(theta_in)) ** 2)
    rs_in = ((n * math.cos(theta_in) - ct_in) / (n * math.cos(theta_in) + ct_in)) ** 2
    assert refl_in[0] == pytest.approx(0.5 * rs_in, rel=1e-10)


@settings(max_examples=200, deadline=None)
@given(theta=st.floats(0.0, 89.0), n=st.floats(1.01, 3.0), inside=st.booleans())
def test_fresnel_matches_textbook(theta, n, inside):
    n1, n2 = (n, 1.0) if inside else (1.0, n)
    refl, _, total = fresnel(np.array([math.cos(math.radians(theta))]), np.array([n1 / n2]))
    expected = textbook_reflectance(math.radians(theta), n1, n2)
    assert refl[0] == pytest.approx(expected, rel=1e-7, abs=1e-9)
    assert total[0] == (expected == 1.0)


def test_total_internal_reflection_beyond_critical_angle():
    n = 1.5
    critical = math.degrees(math.asin(1 / n))
    model = Dielectric(record("dielectric", [1, 1, 1, n, 0]), Recorder())
    for theta, trapped in [(critical - 0.5, False), (critical + 0.5, True), (80.0, True)]:
        ctx = Recorder()
        model.shade(ctx, plane_shading([incidence(theta, from_inside=True)]))
        assert (len(ctx.of_type(REFRACTED)) == 0) == trapped
        (_, direction, coef, _, _), = ctx.of_type(REFLECTED)
        if trapped:
            assert np.allclose(coef, 1.0)
        # the reflection stays inside: mirror image about the plane
        assert direction[0, 2] == pytest.approx(-math.cos(math.radians(theta)))


@settings(max_examples=100, deadline=None)
@given(theta=st.floats(0.0, 88.0), n=st.floats(1.05, 2.5), inside=st.booleans(),
       hartmann=st.floats(-50, 50))
def test_snell_and_energy(theta, n, inside, hartmann):
    """Refracted direction obeys Snell (index n + H/500); R + T = 1 once the solid-angle
    factor (index ratio squared) is taken out of the transmitted coefficient."""
    index = n + hartmann / 500.0
    if index <= 1.01:
        return
    ctx = Recorder()
    model = Dielectric(record("dielectric", [1, 1, 1, n, hartmann]), ctx)
    model.shade(ctx, plane_shading([incidence(theta, from_inside=inside)]))
    (_, _, refl, _, _), = ctx.of_type(REFLECTED)
    refracted = ctx.of_type(REFRACTED)
    ratio = index if inside else 1.0 / index
    sin_t = ratio * math.sin(math.radians(theta))
    if sin_t >= 1.0 - 1e-6:
        assert not refracted and np.allclose(refl, 1.0)
        return
    (_, direction, trans, _, _), = refracted
    assert np.linalg.norm(direction[0]) == pytest.approx(1.0)
    assert direction[0, 0] == pytest.approx(sin_t, abs=1e-9)          # Snell, same plane
    assert direction[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert np.sign(direction[0, 2]) == (1 if inside else -1)          # goes through
    assert np.allclose(trans / ratio ** 2 + refl, 1.0)
    assert np.allclose(refl[0, 0], textbook_reflectance(math.radians(theta),
                                                         index if inside else 1.0,
                                                         1.0 if inside else index))


def test_shadow_rays_refract_but_never_reflect():
    ctx = Recorder()
    model = Dielectric(record("dielectric", [1, 1, 1, 1.5, 0]), ctx)
    model.shade(ctx, plane_shading([incidence(30)], crtype=SHADOW))
    assert len(ctx.of_type(REFRACTED)) == 1 and not ctx.of_type(REFLECTED)


def test_extinction_from_transmission_per_unit_distance():
    ctx = Recorder()
    model = Dielectric(record("dielectric", [0.5, 0.25, 1.0, 1.5, 0]), ctx)
    model.shade(ctx, plane_shading([incidence(0)]))
    (_, _, _, _, cext), = ctx.of_type(REFRACTED)
    assert np.allclose(cext, [[math.log(2), math.log(4), 0.0]])


def test_model_attributes_and_registry():
    for kind in ("dielectric", "interface", "glass"):
        assert TYPES[kind].light is False and TYPES[kind].transparent is True
        assert implementation(kind) is not None
    assert implementation("glass") is Glass


@pytest.mark.parametrize("text", [
    "void dielectric d 0 0 4 1 1 1 1.5\nd sphere s 0 0 4 0 0 0 1\n",
    "void interface d 0 0 5 1 1 1 1.5 1\nd sphere s 0 0 4 0 0 0 1\n",
    "void glass d 0 0 5 1 1 1 1.5 1\nd sphere s 0 0 4 0 0 0 1\n",
])
def test_bad_arguments_are_scene_errors(text):
    with pytest.raises(SceneError) as info:
        context(text)
    assert info.value.line == 1


@pytest.mark.parametrize("kind, reals", [("dielectric", [1, 1, 1, 1.5]),
                                         ("interface", [1, 1, 1, 1.5, 1, 1, 1]),
                                         ("glass", [1, 1]), ("dielectric", [1, 1, 1, -1, 0]),
                                         ("interface", [1, 1, 1, 1.5, 1, 1, 1, 0])])
def test_models_reject_bad_records(kind, reals):
    with pytest.raises(SceneError) as info:
        implementation(kind)(record(kind, reals), Recorder())
    assert info.value.line == 3


# ----- invariants -----------------------------------------------------------------------------

def test_clear_ball_in_uniform_light_conserves_radiance():
    """Radiance conservation: with no absorption, every path through the ball carries the
    environment's radiance 1 (n^2 in and 1/n^2 out), so the ball is invisible."""
    text = """
void glow sky 0 0 4 1 1 1 0
sky source everywhere 0 0 4 0 0 1 360
void dielectric clear 0 0 5 1 1 1 1.7 0
clear sphere ball 0 0 4 0 0 0 1
"""
    rng = np.random.default_rng(3)
    offsets = rng.uniform(-1, 1, (300, 2))
    rays = np.c_[offsets, np.full(300, 4.0), np.zeros((300, 2)), -np.ones(300)]
    # near-grazing rays bounce inside many times before their weight runs out
    values = pyrad_values(text, rays, max_depth=100, min_weight=1e-15)
    assert np.allclose(values, 1.0, atol=1e-8)


# ----- Radiance oracle ------------------------------------------------------------------------

def _angles(origin, degrees, plane_normal_z=-1.0):
    return [list(origin) + [math.sin(math.radians(a)), 0.1 * math.sin(math.radians(a)),
                            plane_normal_z * math.cos(math.radians(a))] for a in degrees]


SPHERE_RAYS = ([[x, 0.3 * x, 5, 0, 0, -1] for x in np.linspace(-0.99, 0.99, 12)]
               + [[0, 0, 0, 1, 0.2, -0.3], [0.1, 0.1, 0.1, -1, 0, 0.5],
                  [3, 0, 0.5, -1, 0.05, -0.1]])


@pytest.mark.oracle
def test_sphere_against_rtrace(radiance, tmp_path):
    text = BACKGROUND + """
void dielectric crystal 0 0 5 .9 .85 .8 1.5 0
crystal sphere ball 0 0 4 0 0 0 1
"""
    assert_close(pyrad_values(text, SPHERE_RAYS),
                 rtrace_values(radiance, tmp_path, text, SPHERE_RAYS))


SLAB_RAYS = (_angles([-1, 0, 3], [0, 10, 30, 50, 65, 80])
             + [[-1, 0, 0, 0.3, 0.1, 0.9], [0.2, 0, 0, 0.2, 0.1, -0.9]])


@pytest.mark.oracle
def test_slab_with_hartmann_index_against_rtrace(radiance, tmp_path):
    # two polygons facing out; index 1.6 + 30/500
    text = BACKGROUND + """
void dielectric crystal 0 0 5 .8 .7 .9 1.6 30
crystal polygon top 0 0 12  -30 -30 0.5  30 -30 0.5  30 30 0.5  -30 30 0.5
crystal polygon bot 0 0 12  -30 -30 -0.5  -30 30 -0.5  30 30 -0.5  30 -30 -0.5
"""
    assert_close(pyrad_values(text, SLAB_RAYS),
                 rtrace_values(radiance, tmp_path, text, SLAB_RAYS))


@pytest.mark.oracle
def test_interface_inside_dielectric_against_rtrace(radiance, tmp_path):
    # water (inside) in glass (outside): a ball in a bigger glass ball
    text = BACKGROUND + """
void interface wet 0 0 8 .9 .8 .7 1.33 .95 .95 1 1.5
wet sphere water 0 0 4 0 0 0 1
void dielectric gl 0 0 5 .95 .95 1 1.5 0
gl sphere shell 0 0 4 0 0 0 1.3
"""
    assert_close(pyrad_values(text, SPHERE_RAYS),
                 rtrace_values(radiance, tmp_path, text, SPHERE_RAYS))


GLASS = BACKGROUND + """
void glass pane 0 0 3 .6 .8 .9
pane polygon top 0 0 12  -30 -30 0.5  30 -30 0.5  30 30 0.5  -30 30 0.5
void glass dense 0 0 4 .5 .5 .5 2.2
dense polygon low 0 0 12  -30 -30 -0.5  -30 30 -0.5  30 30 -0.5  30 -30 -0.5
"""


@pytest.mark.oracle
@pytest.mark.parametrize("back_visible", [True, False])
def test_glass_against_rtrace(radiance, tmp_path, back_visible):
    rays = SLAB_RAYS + [[0, 0, -3, 0.3, 0, 1]]
    flag = "-bv+" if back_visible else "-bv-"
    assert_close(pyrad_values(GLASS, rays, back_visible=back_visible),
                 rtrace_values(radiance, tmp_path, GLASS, rays, flag))


class ConstantPerturbation:
    """A texture giving every hit the same normal perturbation (as texfunc with constant
    expressions does in Radiance)."""
    PERT = np.array([0.3, -0.1, 0.05])

    def __init__(self, record, ctx):
        pass

    def apply(self, ctx, shading):
        shading.pert = shading.pert + self.PERT


@pytest.mark.oracle
def test_textured_dielectric_and_glass_against_rtrace(radiance, tmp_path, monkeypatch):
    (tmp_path / "tex.cal").write_text("px = 0.3; py = -0.1; pz = 0.05;\n")
    text = BACKGROUND + """
void texfunc tex 4 px py pz tex.cal 0 0
tex dielectric crystal 0 0 5 .9 .85 .8 1.5 0
crystal sphere ball 0 0 4 0 0 0 1
tex glass gp 0 0 3 .6 .8 .9
gp polygon top 0 0 12  -5 2 1.5  5 2 1.5  5 7 1.5  -5 7 1.5
"""
    rays = SPHERE_RAYS + [[0, 4, 5, 0, 0, -1], [0, 4, 5, 0.5, 0, -1], [0, 4, -5, 0.5, 0, 1]]
    expected = rtrace_values(radiance, tmp_path, text, rays)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(TYPES["texfunc"], "impl", ConstantPerturbation)
    assert_close(pyrad_values(text, rays), expected)


@pytest.mark.oracle
def test_crystal_ball_shadow_against_rtrace_irradiance(radiance, tmp_path):
    """Shadow rays toward a distant source are refracted through the ball (and pass a glass
    pane with its transmission): the ball's shadow is dark except where refraction still
    aims at the source. Radiance's rtrace -I irradiance = L * omega * cos(theta)."""
    text = """
void light sun 0 0 3 1e4 1e4 1e4
sun source s 0 0 4 0 0.1 1 2
void dielectric crystal 0 0 5 .9 .85 .8 1.5 0
crystal sphere ball 0 0 4 0 0 0 1
void glass pane 0 0 3 .6 .8 .9
pane polygon top 0 0 12  -5 2 0.5  5 2 0.5  5 7 0.5  -5 7 0.5
"""
    points = np.array([[0, -0.3, -3], [0.02, -0.3, -3], [0, -0.25, -3], [0.3, 0, -3],
                       [0.9, 0.5, -3], [3, 0, -3], [0, 3, -3], [0, 4.6, -3]], float)
    rays = np.c_[points, np.tile([0, 0, 1], (len(points), 1))]
    expected = rtrace_values(radiance, tmp_path, text, rays, "-I", "-dj", "0", "-ds", "0")
    sun = np.array([0, 0.1, 1.0]) / math.sqrt(1.01)
    omega = 2 * math.pi * (1 - math.cos(math.radians(1)))
    shadow = RayBatch.primary(points, np.tile(sun, (len(points), 1)))
    shadow.rtype[:] = SHADOW
    shadow.crtype[:] = SHADOW
    shadow.source[:] = 0
    values = context(text).trace(shadow) * omega * sun[2]
    assert expected[2:4].max() == 0.0 and expected[0].min() > 0   # shadow, and its bright core
    assert_close(values, expected)
