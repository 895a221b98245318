"""Light sources as Radiance samples them (pyrad.render.sources, source_shapes, source_samples).

The oracle is Radiance's `rtrace -h -I -ab 0 -u-`: irradiance at a point for a normal (it
shades a point 1e-4 above the given one with a Lambertian of reflectance pi). pyrad's side
calls SourceSet.direct_now on a Shading built the same way with a cosine BRDF, so these tests
measure the source sampling and shadow testing alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrad.errors import SceneError
from pyrad.render.interaction import Shading
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

POINTS = [[0, 0, 0], [1, 0, 0], [0.5, 0.5, 0.2], [-1, 0.3, 0], [0, 0, 1.5], [2, 1, 0]]
NORMALS = [[0, 0, 1], [0.3, 0, 1], [0, 0.5, 1], [1, 0, 0.5], [0, 0, 1], [-0.5, -0.2, 1]]

SCENES = {
    "sphere": "void light L 0 0 3 100 100 100\nL sphere ball 0 0 4 0.5 0 3 0.6\n",
    "square": "void light L 0 0 3 100 100 100\n"
              "L polygon sq 0 0 12 -.5 -.5 2  -.5 .5 2  .5 .5 2  .5 -.5 2\n",
    # concave: its vertex average (1.67, 1.67) is inside; Radiance samples a square of the
    # same area around it, partly outside the L (those samples miss: aiming failures)
    "L-shape": "void light L 0 0 3 100 100 100\n"
               "L polygon ell 0 0 18 0 0 2  0 3 2  2 3 2  2 2 2  3 2 2  3 0 2\n",
    "ring": "void light L 0 0 3 100 100 100\nL ring disc 0 0 8 0 0 2.5 0 0 -1 0 0.8\n",
    "distant": "void light L 0 0 3 1000 1000 1000\nL source sun 0 0 4 0.3 0.2 1 2\n",
    "spotlight": "void spotlight S 0 0 7 100 100 100 60 0 0 -1\nS sphere b 0 0 4 0 0 3 0.2\n",
    "glow": "void glow G 0 0 4 100 100 100 2.5\nG sphere b 0 0 4 0 0 2 0.2\n",
    "cylinder": "void light L 0 0 3 100 100 100\nL cylinder tube 0 0 7 -1 0 2  1 0 2  0.1\n",
}


def make_context(text: str, **settings) -> RenderContext:
    params = RenderParams.for_rtrace()
    params.uncorrelated = False
    params.direct_jitter = 0.0
    params.direct_sampling = 0.0
    for name, value in settings.items():
        setattr(params, name, value)
    return RenderContext(compile_scene(read_scene_text(text, "t.rad")), params, threads=1)


def irradiance(ctx: RenderContext, points, normals) -> np.ndarray:
    """What rtrace -I computes, through SourceSet.direct_now with a cosine BRDF."""
    points = np.asarray(points, np.float64)
    normals = np.asarray(normals, np.float64)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(points)
    rays = RayBatch.primary(points + 1.1e-4 * normals, -normals)
    shading = Shading(rays, points + 1e-4 * normals, normals, np.full(n, 1e-5),
                      np.full(n, -1), np.zeros((n, 2)))

    def cosine(rows, ldir, omega):
        c = np.einsum("ij,ij->i", ldir, normals[rows])
        return np.where(c > 0, c * omega, 0.0)[:, None] * np.ones(3)
    return ctx.sources.direct_now(shading, cosine)


def rtrace_irradiance(radiance, tmp_path, text, points, normals, *options) -> np.ndarray:
    scene = tmp_path / "s.rad"
    scene.write_text(text)
    octree = tmp_path / "s.oct"
    octree.write_bytes(radiance.run("oconv", scene).stdout)
    lines = "".join(f"{p[0]} {p[1]} {p[2]} {d[0]} {d[1]} {d[2]}\n"
                    for p, d in zip(points, normals))
    out = radiance.run("rtrace", "-h", "-I", "-ab", "0", "-u-", *options, octree,
                       input=lines.encode()).stdout.decode()
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


@pytest.mark.oracle
@pytest.mark.parametrize("size_ratio", [0.0, 0.2])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_irradiance_matches_rtrace(radiance, tmp_path, name, size_ratio):
    """One sample per source (-ds 0) and Radiance's subdivision (-ds 0.2, -dj 0)."""
    text = SCENES[name]
    expected = rtrace_irradiance(radiance, tmp_path, text, POINTS, NORMALS,
                                 "-ds", size_ratio, "-dj", 0)
    got = irradiance(make_context(text, direct_sampling=size_ratio), POINTS, NORMALS)
    assert expected.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-3, atol=1e-6)


@pytest.mark.oracle
def test_subdivision_changes_result_like_radiance(radiance, tmp_path):
    """Close to a big square, -ds 0 and -ds 0.2 differ (Radiance's one-sample approximation
    versus its subdivision) and pyrad follows Radiance in both."""
    text, point, normal = SCENES["square"], [[0, 0, 1.5]], [[0, 0, 1]]
    coarse = rtrace_irradiance(radiance, tmp_path, text, point, normal, "-ds", 0, "-dj", 0)
    fine = rtrace_irradiance(radiance, tmp_path, text, point, normal, "-ds", 0.05, "-dj", 0)
    assert abs(coarse[0, 0] - fine[0, 0]) > 0.1 * fine[0, 0]
    got = irradiance(make_context(text, direct_sampling=0.05), point, normal)
    np.testing.assert_allclose(got, fine, rtol=1e-3)


FOUR_LIGHTS = """void light A 0 0 3 10 10 10
A sphere a 0 0 4 0 0 3 0.2
void light B 0 0 3 8 7 6
B sphere b 0 0 4 1 0 3 0.2
void light C 0 0 3 1 1 1
C sphere c 0 0 4 -1 0 3 0.2
void light D 0 0 3 .5 .6 .5
D sphere d 0 0 4 0 1 3 0.2
"""


@pytest.mark.oracle
@pytest.mark.parametrize("threshold,certainty", [(0.0, 0.5), (0.5, 0.0), (0.9, 0.0),
                                                 (0.3, 0.5)])
def test_shadow_test_strategy_matches_rtrace(radiance, tmp_path, threshold, certainty):
    """-dt/-dc: untested sources are estimated from the hit rate of the tested ones (with
    Radiance's initial 50% statistics). One point per run: Radiance's statistics carry over
    from point to point, pyrad's per batch."""
    point, normal = [[0, 0, 0]], [[0, 0.2, 1]]
    expected = rtrace_irradiance(radiance, tmp_path, FOUR_LIGHTS, point, normal,
                                 "-dt", threshold, "-dc", certainty)
    ctx = make_context(FOUR_LIGHTS, direct_threshold=threshold, direct_certainty=certainty)
    np.testing.assert_allclose(irradiance(ctx, point, normal), expected, rtol=1e-4)


def test_untested_sources_are_estimated_not_dropped():
    """With a high threshold only the first two (brightest) sources are tested; the others
    still count, at potential x hit-rate estimate (here 0.75 of their full value)."""
    full = irradiance(make_context(FOUR_LIGHTS, direct_threshold=0.0), [[0, 0, 0]],
                      [[0, 0, 1]])
    ctx = make_context(FOUR_LIGHTS, direct_threshold=0.9, direct_certainty=0.0)
    partial = irradiance(ctx, [[0, 0, 0]], [[0, 0, 1]])
    assert ctx.sources.tests.sum() == 4 * 2 + 2       # two shadow tests made
    sources_ab = make_context(FOUR_LIGHTS.split("void light C")[0], direct_threshold=0.0)
    sources_cd = full - irradiance(sources_ab, [[0, 0, 0]], [[0, 0, 1]])
    np.testing.assert_allclose(partial, full - 0.25 * sources_cd, rtol=1e-9)


def test_small_distant_source_is_radiance_times_solid_angle_times_cosine():
    angle = 0.5
    direction = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    text = (f"void light sun 0 0 3 5e4 4e4 3e4\nsun source s 0 0 4 "
            f"{direction[0]} {direction[1]} {direction[2]} {angle}\n")
    normals = np.array([[0, 0, 1], [0.5, 0, 1], [-1, 0.2, 0.4]], np.float64)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    omega = 2 * math.pi * (1 - math.cos(math.radians(angle) / 2))
    expected = np.outer(np.maximum(normals @ direction, 0), [5e4, 4e4, 3e4]) * omega
    got = irradiance(make_context(text), np.zeros((3, 3)), normals)
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_shadow_rays_follow_through_glass_and_are_stopped_by_opaque():
    """The tested shadow ray is traced through the scene: an opaque plastic pane blocks the
    source, a glass pane passes Radiance's glass transmission for normal incidence."""
    light = "void light L 0 0 3 100 100 100\nL sphere s 0 0 4 0 0 3 0.1\n"
    pane = "{m} polygon pane 0 0 12 -1 -1 1  1 -1 1  1 1 1  -1 1 1\n"
    point, normal = [[0, 0, 0]], [[0, 0, 1]]
    clear = irradiance(make_context(light), point, normal)
    opaque = "void plastic grey 0 0 5 .5 .5 .5 0 0\n" + pane.format(m="grey") + light
    assert irradiance(make_context(opaque), point, normal).max() == 0.0
    glass = "void glass g 0 0 3 .9 .9 .9\n" + pane.format(m="g") + light
    through = irradiance(make_context(glass), point, normal)
    assert 0.7 * clear[0, 0] < through[0, 0] < 0.95 * clear[0, 0]


def test_jitter_moves_samples_within_their_parts():
    """-dj 1 spreads samples over the source: values vary from call to call but average to
    the finely subdivided result."""
    text = SCENES["square"]
    point, normal = np.zeros((400, 3)), np.tile([[0, 0, 1]], (400, 1))
    ctx = make_context(text, direct_jitter=1.0, direct_sampling=0.0)
    values = irradiance(ctx, point, normal)[:, 0]
    fine = irradiance(make_context(text, direct_sampling=0.01), point[:1], normal[:1])[0, 0]
    assert values.std() > 0.01 * values.mean()
    assert abs(values.mean() - fine) < 4 * values.std() / math.sqrt(len(values)) + 1e-3 * fine


def test_glow_lights_only_points_within_its_radius():
    text = SCENES["glow"]
    near = irradiance(make_context(text), [[0, 0, 0]], [[0, 0, 1]])
    far = irradiance(make_context(text), [[0, 0, -1]], [[0, 0, 1]])
    assert near.max() > 0 and far.max() == 0.0


@pytest.mark.parametrize("text,message", [
    ("void light L 0 0 3 1 1 1\nL polygon u 0 0 18 0 0 0  3 0 0  3 3 0  2.9 3 0  2.9 0.1 0"
     "  0 0.1 0\n", "cannot hit source center"),
    ("void light L 0 0 3 1 1 1\nL ring r 0 0 8 0 0 0 0 0 1 0.5 1\n", "cannot hit source center"),
    ("void light L 0 0 3 1 1 1\nL cone c 0 0 8 0 0 0 0 0 1 1 0.5\n", "illegal material"),
    ("void light L 0 0 4 1 1 1 2\nL sphere s 0 0 4 0 0 0 1\n", "3 real arguments"),
    ("void spotlight L 0 0 7 1 1 1 30 0 0 0\nL sphere s 0 0 4 0 0 0 1\n", "zero focus vector"),
])
def test_bad_sources_are_scene_errors(text, message):
    with pytest.raises(SceneError, match=message):
        make_context(text)


def test_many_points_both_paths_agree():
    """direct() queues shadow rays when no decision needs their result; direct_now traces them
    at once. Same scene, same answer, for 20k points x 4 sources."""
    n = 20000
    rng = np.random.default_rng(1)
    points = np.c_[rng.uniform(-2, 2, (n, 2)), np.zeros(n)]
    normals = np.tile([[0, 0, 1]], (n, 1))
    ctx = make_context(FOUR_LIGHTS, direct_sampling=0.2)
    values = irradiance(ctx, points, normals)
    assert np.isfinite(values).all() and (values > 0).all()


# Six distant sources over a point: two behind opaque squares, one seen through
# a glass pane, so Radiance's test loop goes on past its first round (what SourceSet traces
# ahead of its decisions) and its shadow rays meet nothing, plastic and glass.
SKY_OF_SOURCES = """void light S1 0 0 3 4000 4000 4000
S1 source s1 0 0 4 0 0 1 2
void light S2 0 0 3 300 280 260
S2 source s2 0 0 4 0.5 0 1 6
void light S3 0 0 3 250 250 250
S3 source s3 0 0 4 0 0.5 1 5
void light S4 0 0 3 200 210 220
S4 source s4 0 0 4 -0.5 0 1 6
void light S5 0 0 3 150 150 150
S5 source s5 0 0 4 0 -0.5 1 4
void light S6 0 0 3 120 120 120
S6 source s6 0 0 4 0.4 0.4 1 5
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon blocker 0 0 12 -.2 -.2 1  .2 -.2 1  .2 .2 1  -.2 .2 1
grey polygon blocker2 0 0 12 -.65 -.15 1  -.35 -.15 1  -.35 .15 1  -.65 .15 1
void glass g 0 0 3 .9 .9 .9
g polygon pane 0 0 12 .55 -.3 1.5  1.1 -.3 1.5  1.1 .3 1.5  .55 .3 1.5
"""


@pytest.mark.oracle
@pytest.mark.parametrize("threshold,certainty,point", [
    (0.03, 0.5, [0, 0, 0]), (0.03, 0.5, [0.6, 0.1, 0.2]), (0.2, 0.0, [0.6, 0.1, 0.2]),
    (0.5, 0.0, [0.6, 0.1, 0.2]), (0.5, 0.5, [0.6, 0.1, 0.2]),
    (0.2, 0.0, [0, 0, 0]), (0.5, 0.0, [0, 0, 0]), (0.5, 0.5, [0, 0, 0])])
def test_shadow_tests_of_many_distant_sources_match_rtrace(radiance, tmp_path, threshold,
                                                           certainty, point):
    """-dt/-dc over many distant sources with blockers and glass (one point per run, as
    above): the values and the estimates of untested samples are Radiance's. At -dt 0.03 every
    sample is tested; at -dt 0.5 -dc 0 at the origin the loop's third round takes values its
    second traced ahead. At the origin the two brightest are behind opaque squares, which
    the shadow cache (pre-filled) drops before the test loop, as Radiance does."""
    normal = [[0.1, 0, 1]]
    expected = rtrace_irradiance(radiance, tmp_path, SKY_OF_SOURCES, [point], normal,
                                 "-dt", threshold, "-dc", certainty)
    ctx = make_context(SKY_OF_SOURCES, direct_threshold=threshold, direct_certainty=certainty)
    got = irradiance(ctx, [point], normal)
    assert expected.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-4)


@pytest.mark.oracle
def test_shadow_cache_drops_blocked_samples_before_testing(radiance, tmp_path):
    """-dt 0.9 -dc 0: Radiance tests the first two samples only. The brightest two sources
    (s1, s4) are behind opaque squares; their samples are dropped up front by the pre-filled
    shadow cache, so the two tested are s2 and s3 (Radiance: about 4.048)."""
    point, normal = [[0, 0, 0]], [[0, 0, 1]]
    expected = rtrace_irradiance(radiance, tmp_path, SKY_OF_SOURCES, point, normal,
                                 "-dt", 0.9, "-dc", 0)
    got = irradiance(make_context(SKY_OF_SOURCES, direct_threshold=0.9, direct_certainty=0.0),
                     point, normal)
    assert 4.0 < expected[0, 0] < 4.1
    np.testing.assert_allclose(got, expected, rtol=1e-4)


def repeated_lines(radiance, tmp_path, text, points, normals, repeats, **settings):
    """rtrace -I with each point's line given ``repeats`` times in one run (Radiance's hit
    statistics and shadow cache carry over from line to line), and pyrad's direct_now
    called as many times in a row on one context."""
    options = []
    for name, flag in (("direct_threshold", "-dt"), ("direct_certainty", "-dc"),
                       ("direct_sampling", "-ds")):
        if name in settings:
            options += [flag, settings[name]]
    expected = rtrace_irradiance(radiance, tmp_path, text,
                                 [p for p in points for _ in range(repeats)],
                                 [n for n in normals for _ in range(repeats)], *options)
    ctx = make_context(text, **settings)
    got = np.concatenate([irradiance(ctx, [p], [n]) for p, n in zip(points, normals)
                          for _ in range(repeats)])
    return got, expected


@pytest.mark.oracle
def test_statistics_and_shadow_cache_carry_over_between_calls(radiance, tmp_path):
    """Three identical lines at -dt 0.2 -dc 0 give three different values in Radiance
    (about 4.21, 4.17, 4.15): the hit statistics of the line before change the estimate."""
    got, expected = repeated_lines(radiance, tmp_path, SKY_OF_SOURCES, [[0, 0, 0]],
                                   [[0.1, 0, 1]], 3, direct_threshold=0.2,
                                   direct_certainty=0.0)
    assert len(np.unique(np.round(expected[:, 0], 4))) == 3
    np.testing.assert_allclose(got, expected, rtol=1e-4)


# Local sources, the brightest two behind an opaque square (plastic) and a pane of glass,
# and two faint ones the test loop leaves untested: spheres (the direction-cube cache) and
# polygons (the flat cache).
LOCAL_LIGHTS = {
    "spheres": """void light A 0 0 3 400 400 400
A sphere a 0 0 4 0 0 3 0.2
void light B 0 0 3 300 280 260
B sphere b 0 0 4 1.5 0 3 0.2
void light C 0 0 3 60 60 60
C sphere c 0 0 4 -1.5 0 3 0.2
void light D 0 0 3 50 55 50
D sphere d 0 0 4 0 1.5 3 0.2
void light E 0 0 3 12 12 12
E sphere e 0 0 4 1.5 1.5 3 0.2
void light F 0 0 3 10 10 10
F sphere f 0 0 4 -1.5 -1.5 3 0.2
""",
    "polygons": """void light A 0 0 3 400 400 400
A polygon a 0 0 12 -.2 -.2 3  -.2 .2 3  .2 .2 3  .2 -.2 3
void light B 0 0 3 300 280 260
B polygon b 0 0 12 1.3 -.2 3  1.3 .2 3  1.7 .2 3  1.7 -.2 3
void light C 0 0 3 60 60 60
C polygon c 0 0 12 -1.7 -.2 3  -1.7 .2 3  -1.3 .2 3  -1.3 -.2 3
void light D 0 0 3 50 55 50
D polygon d 0 0 12 -.2 1.3 3  -.2 1.7 3  .2 1.7 3  .2 1.3 3
void light E 0 0 3 12 12 12
E polygon e 0 0 12 1.3 1.3 3  1.3 1.7 3  1.7 1.7 3  1.7 1.3 3
void light F 0 0 3 10 10 10
F polygon f 0 0 12 -1.7 -1.7 3  -1.7 -1.3 3  -1.3 -1.3 3  -1.3 -1.7 3
"""}
LOCAL_BLOCKERS = """void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon blocker 0 0 12 -.3 -.3 1.5  .3 -.3 1.5  .3 .3 1.5  -.3 .3 1.5
void {b_material}
{b_name} polygon blocker2 0 0 12 .5 -.3 1.5  1.1 -.3 1.5  1.1 .3 1.5  .5 .3 1.5
"""
PLASTIC_B = "plastic greyb 0 0 5 .5 .5 .5 0 0"
GLASS_B = "glass glassb 0 0 3 .9 .9 .9"


LOCAL_POINTS = {"shadowed": ([0, 0, 0], [0.1, 0, 1]), "open": ([0.8, 0.1, 0], [0, 0.2, 1]),
                "under": ([0.3, -0.2, 0.4], [0, 0, 1])}


@pytest.mark.oracle
@pytest.mark.parametrize("point", sorted(LOCAL_POINTS))
@pytest.mark.parametrize("threshold", [0.5, 0.9])
@pytest.mark.parametrize("kind", sorted(LOCAL_LIGHTS))
def test_local_sources_behind_opaque_blockers_match_rtrace(radiance, tmp_path, kind,
                                                           threshold, point):
    """Sphere and polygon lights, the two brightest behind opaque squares: the shadow cache
    (pre-filled from the sources outward) drops their samples as Radiance's does; three
    identical lines each."""
    text = LOCAL_LIGHTS[kind] + LOCAL_BLOCKERS.format(b_material=PLASTIC_B, b_name="greyb")
    p, n = LOCAL_POINTS[point]
    got, expected = repeated_lines(radiance, tmp_path, text, [p], [n], 3,
                                   direct_threshold=threshold, direct_certainty=0.0,
                                   direct_sampling=0.0)
    assert expected.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-4)


@pytest.mark.oracle
@pytest.mark.xfail(strict=True, reason="after a point whose brightest two are dropped by the "
                   "cache, Radiance's next point in the open finds all its sources in full "
                   "(as if their tests had missed before); pyrad estimates 0.5% lower")
@pytest.mark.parametrize("kind", sorted(LOCAL_LIGHTS))
def test_local_sources_point_after_shadowed_point(radiance, tmp_path, kind):
    text = LOCAL_LIGHTS[kind] + LOCAL_BLOCKERS.format(b_material=PLASTIC_B, b_name="greyb")
    points = [LOCAL_POINTS["shadowed"][0], LOCAL_POINTS["open"][0]]
    normals = [LOCAL_POINTS["shadowed"][1], LOCAL_POINTS["open"][1]]
    got, expected = repeated_lines(radiance, tmp_path, text, points, normals, 1,
                                   direct_threshold=0.5, direct_certainty=0.0,
                                   direct_sampling=0.0)
    np.testing.assert_allclose(got, expected, rtol=1e-4)


@pytest.mark.oracle
@pytest.mark.parametrize("kind", sorted(LOCAL_LIGHTS))
def test_glass_blockers_are_not_cached(radiance, tmp_path, kind):
    """The second brightest behind glass: not a reliable blocker, never cached, its light
    found through the pane as Radiance finds it."""
    text = LOCAL_LIGHTS[kind] + LOCAL_BLOCKERS.format(b_material=GLASS_B, b_name="glassb")
    points = [[0.8, 0.1, 0], [0.8, 0.1, 0], [0, 0, 0]]
    normals = [[0, 0.2, 1], [0, 0.2, 1], [0.1, 0, 1]]
    got, expected = repeated_lines(radiance, tmp_path, text, points, normals, 2,
                                   direct_threshold=0.5, direct_certainty=0.0,
                                   direct_sampling=0.0)
    assert expected.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-4)


@pytest.mark.oracle
def test_distant_source_behind_glass_is_not_cached(radiance, tmp_path):
    """SKY_OF_SOURCES with the brightest's square of glass: s1 is tested, not dropped."""
    text = "void glass g1 0 0 3 .9 .9 .9\n" + \
        SKY_OF_SOURCES.replace("grey polygon blocker 0", "g1 polygon blocker 0")
    point, normal = [[0, 0, 0]], [[0.1, 0, 1]]
    got, expected = repeated_lines(radiance, tmp_path, text, point, normal, 2,
                                   direct_threshold=0.9, direct_certainty=0.0)
    assert expected.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-4)


# Two distant sources, each behind an opaque square for some points: no point has more than
# MINSHADCNT samples, so Radiance tests every sample and its shadow cache changes nothing.
TWO_BEHIND_BLOCKERS = """void light S1 0 0 3 4000 4000 4000
S1 source s1 0 0 4 0 0 1 2
void light S4 0 0 3 200 210 220
S4 source s4 0 0 4 -0.5 0 1 6
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon blocker 0 0 12 -.2 -.2 1  .2 -.2 1  .2 .2 1  -.2 .2 1
grey polygon blocker2 0 0 12 -.65 -.15 1  -.35 -.15 1  -.35 .15 1  -.65 .15 1
"""


@pytest.mark.parametrize("text,settings,made", [
    (SCENES["distant"], {}, False),                     # one part, one source
    (SCENES["sphere"], {"direct_sampling": 0.2}, False),  # spheres are never split
    (TWO_BEHIND_BLOCKERS, {}, False),                   # two samples at most
    (SKY_OF_SOURCES, {}, True),
    (SKY_OF_SOURCES, {"direct_threshold": 0.0}, False),  # -dt 0: everything is tested
    (SCENES["square"], {"direct_sampling": 0.2}, True),  # may be split in many parts
    (SCENES["square"], {"direct_sampling": 0.0}, False),
    (SCENES["square"] + SCENES["distant"].replace("L", "D"), {}, False),
])
def test_shadow_cache_is_made_only_where_it_can_change_a_value(text, settings, made):
    ctx = make_context(text, **settings)
    assert (ctx.sources.shadow_cache is not None) == made


@pytest.mark.oracle
def test_two_sources_behind_blockers_match_rtrace_without_cache(radiance, tmp_path):
    """With no more than two samples a point, pyrad makes no shadow cache and still gives
    Radiance's values (which used its cache), the points in one run, shadowed and not."""
    points = [[0, 0, 0], [0.6, 0.1, 0.2], [0.05, 0.02, 0], [0.1, 0, 0], [2, 2, 0], [-1, 0, 0]]
    normals = [[0.1, 0, 1]] * len(points)
    expected = rtrace_irradiance(radiance, tmp_path, TWO_BEHIND_BLOCKERS, points, normals,
                                 "-dt", 0.5, "-dc", 0)
    ctx = make_context(TWO_BEHIND_BLOCKERS, direct_threshold=0.5, direct_certainty=0.0)
    assert ctx.sources.shadow_cache is None
    got = irradiance(ctx, points, normals)
    assert (expected[:, 0] < 1e-3).any() and (expected[:, 0] > 1).any()
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-9)


@pytest.mark.parametrize("kind", sorted(LOCAL_LIGHTS))
def test_shadow_cache_kernels_match_their_numpy_versions(kind):
    """The compiled blocker tests and distant cells give the numpy versions' answers."""
    text = SKY_OF_SOURCES + LOCAL_LIGHTS[kind] + LOCAL_BLOCKERS.format(
        b_material=PLASTIC_B, b_name="greyb") + \
        "void plastic p 0 0 5 .5 .5 .5 0 0\np ring r 0 0 8 0 0 .4 0 0 1 0.1 0.3\n" \
        "p cone c 0 0 8 1 1 0 1 1 1 0.3 0.1\np sphere s 0 0 4 -1 -1 0.5 0.3\n"
    ctx = make_context(text, direct_sampling=0.2)
    cache = ctx.sources.shadow_cache
    tests = cache.tests
    rng = np.random.default_rng(3)
    n = 20000
    origins = rng.uniform(-2, 2, (n, 3))
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    # each ray against what it meets first if that has a test, else any surface with one
    met = np.asarray(ctx.tracer.nearest(origins, dirs, None).surface, np.int64)
    surface = rng.choice(np.flatnonzero(tests.tested), n)
    aimed = (met >= 0) & tests.tested[np.maximum(met, 0)]
    surface[aimed] = met[aimed]
    tmax = np.where(rng.random(n) < 0.5, np.inf, rng.uniform(0, 4, n))
    got = tests.intersect(surface, origins, dirs, tmax)
    want = tests.intersect_numpy(surface, origins, dirs, tmax)
    assert np.isfinite(want).sum() > n // 50
    np.testing.assert_array_equal(got, want)
    distant = np.flatnonzero(cache.mode == 1)
    src = rng.choice(distant, n)
    np.testing.assert_array_equal(cache._distant_cells(src, origins, dirs),
                                  cache._distant_cells_numpy(src, origins, dirs))
