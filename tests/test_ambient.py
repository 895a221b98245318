"""The ambient calculation (-ab, -aa, -ad, -as, -ar, -av, -aw, -ae/-ai): analytic results,
Radiance's rtrace as the oracle, cache against no cache, determinism."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from pyrad.image import read_picture
from pyrad.render.ambient import cache_reference
from pyrad.render.ambient.cache import AmbientCache, radius_limits
from pyrad.render.ambient.records import AmbientRecords
from pyrad.render.ambient.sampling import division_differences, square_to_disk
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

from conftest import run_pyrad

SKY_PLANE = """
void glow sky 0 0 4 1 1 1 0
sky source s 0 0 4 0 0 1 180
void plastic white 0 0 5 .5 .5 .5 0 0
void plastic grey 0 0 5 .3 .3 .3 0 0
white polygon floor 0 0 12 -100 -100 0 100 -100 0 100 100 0 -100 100 0
"""

ROOM = """
void plastic wall 0 0 5 .6 .6 .6 0 0
void plastic redwall 0 0 5 .7 .2 .2 0 0
void light bulb 0 0 3 50 50 50
wall polygon floor 0 0 12 0 0 0  0 3 0  4 3 0  4 0 0
wall polygon ceiling 0 0 12 0 0 2.5  4 0 2.5  4 3 2.5  0 3 2.5
wall polygon south 0 0 12 0 0 0  4 0 0  4 0 2.5  0 0 2.5
wall polygon north 0 0 12 0 3 0  0 3 2.5  4 3 2.5  4 3 0
wall polygon east 0 0 12 4 0 0  4 3 0  4 3 2.5  4 0 2.5
redwall polygon west 0 0 12 0 0 0  0 0 2.5  0 3 2.5  0 3 0
wall sphere blocker 0 0 4 2.5 1.5 0.6 0.4
bulb sphere lamp 0 0 4 2 1.5 2.1 0.1
"""
BLOCKER_CENTRE, BLOCKER_RADIUS = np.array([2.5, 1.5, 0.6]), 0.4


def context(text, **options):
    params = RenderParams.for_rtrace()
    params.direct_jitter = 0.0
    params.direct_sampling = 0.0
    for name, value in options.items():
        setattr(params, name, value)
    return RenderContext(compile_scene(read_scene_text(text, "t.rad")), params)


def down_rays(n, seed=1, height=1.0):
    rng = np.random.default_rng(seed)
    origin = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), np.full(n, height)])
    return RayBatch.primary(origin, np.tile([0.0, 0.0, -1.0], (n, 1)))


def room_rays(n, seed):
    rng = np.random.default_rng(seed)
    origin = np.array([2.0, 1.5, 1.2]) + rng.uniform(-0.5, 0.5, (n, 3))
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    return origin, direction


def grey(v):
    return v @ np.array([0.265074126, 0.670114631, 0.064811243])


# ----- analytic ---------------------------------------------------------------------------------

@pytest.mark.parametrize("accuracy", [0.0, 0.1])
def test_plane_under_uniform_sky_sees_pi_times_radiance(accuracy):
    """E = pi L under a uniform sky, so a Lambertian plane of reflectance rho shows rho L."""
    ctx = context(SKY_PLANE, ambient_bounces=1, ambient_accuracy=accuracy,
                  ambient_divisions=256, ambient_supersamples=0)
    values = ctx.trace(down_rays(200))
    assert np.all(np.isfinite(values))
    assert np.allclose(values, 0.5, rtol=2e-3)


def test_sky_plane_with_grey_occluder_analytic():
    """A grey patch of the sky's view: a tall wall halves the sky for points at its foot."""
    text = SKY_PLANE + "grey polygon wall 0 0 12 0 -100 0  0 100 0  0 100 100  0 -100 100\n"
    ctx = context(text, ambient_bounces=1, ambient_accuracy=0.0, ambient_divisions=4096,
                  ambient_supersamples=0)
    # at the foot of an infinite vertical wall the floor sees half the sky (E = pi L / 2)
    # and the wall's foot (radiance 0.3 x 1 x the wall's own irradiance: half sky + floor)
    origin = np.array([[0.01, 0.0, 1.0]])
    value = ctx.trace(RayBatch.primary(origin, [[0.0, 0.0, -1.0]]))[0, 0]
    # one bounce: the wall is seen only by its direct (-av 0) light: none, so 0.5 x 0.5
    assert value == pytest.approx(0.25, rel=0.03)


# A 45-degree mirror (metal of specularity 1: no Fresnel term) high above the sky plane: the parallel view looking at it sees the floor
# below; the mirror is too small (0.002 sr from the floor) to shade it measurably.
MIRROR_ABOVE = """
void metal silver 0 0 5 .8 .8 .8 1 0
silver polygon tilted 0 0 12  -2 11 49  2 11 49  2 9 51  -2 9 51
"""


@pytest.mark.parametrize("view, expected", [
    ("-vp 0 0 5 -vd 0 0 -1 -vu 0 1 0", 0.5),      # the floor: rho L
    ("-vp 0 0 50 -vd 0 1 0 -vu 0 0 1", 0.4),      # the floor in the mirror: 0.8 rho L
])
def test_rpict_adds_the_deferred_ambient_light_to_its_pixels(tmp_path, view, expected):
    """rpict with a cache at -ab 1 traces its pixels without their ambient light and adds
    it afterwards (pyrad.render.parallel.deferred): the light reaches the right pixels, times
    the coefficient of the path that found the diffuse hit."""
    (tmp_path / "scene.rad").write_text(SKY_PLANE + MIRROR_ABOVE)
    octree = run_pyrad("oconv", "scene.rad", cwd=tmp_path, check=True).stdout
    (tmp_path / "scene.oct").write_bytes(octree)
    # 64 x 64 at -ps 1: one request of 4096 samples, traced as two chunks
    done = run_pyrad("rpict", "-vtl", *view.split(), "-vh", "1", "-vv", "1", "-x", "64",
                     "-y", "64", "-ps", "1", "-ab", "1", "-aa", "0.1", "-ad", "512", "-as", "0",
                     "-ar", "64", "scene.oct", cwd=tmp_path, check=True)
    rgb, _ = read_picture(io.BytesIO(done.stdout))
    assert rgb.shape == (64, 64, 3)
    assert np.allclose(rgb, expected, rtol=0.01)


@pytest.mark.parametrize("bounces", [1, 2, pytest.param(3, marks=pytest.mark.slow)])
def test_furnace_sphere_geometric_series(bounces):
    """Inside a sphere of reflectance rho lit by a small central lamp the wall radiance after
    N bounces is rho E0 / pi (1 + rho + ... + rho^N), E0 = Le pi r^2 / R^2 (uniform)."""
    rho, radius, lamp, le = 0.5, 2.0, 0.05, 100.0
    text = f"""
void plastic inside 0 0 5 {rho} {rho} {rho} 0 0
void light bulb 0 0 3 {le} {le} {le}
inside bubble ball 0 0 4 0 0 0 {radius}
bulb sphere lamp 0 0 4 0 0 0 {lamp}
"""
    ctx = context(text, ambient_bounces=bounces, ambient_accuracy=0.15, ambient_divisions=256,
                  ambient_supersamples=64, ambient_resolution=32)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(100, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    origin = np.tile([0.0, 0.0, 0.3], (100, 1))
    values = ctx.trace(RayBatch.primary(origin, d))
    e0 = le * math.pi * lamp ** 2 / radius ** 2
    expected = rho * e0 / math.pi * sum(rho ** k for k in range(bounces + 1))
    assert np.all(np.isfinite(values))
    assert values.mean() == pytest.approx(expected, rel=0.03)
    assert np.abs(values / expected - 1).max() < 0.1


# ----- options ------------------------------------------------------------------------------------

def test_no_bounces_gives_ambient_value_and_negative_is_off():
    for bounces in (0, -2):
        ctx = context(SKY_PLANE, ambient_bounces=bounces, ambient_value=(0.2, 0.1, 0.4))
        values = ctx.trace(down_rays(5))
        assert np.allclose(values, [0.1, 0.05, 0.2])


def test_zero_divisions_is_off():
    ctx = context(SKY_PLANE, ambient_bounces=1, ambient_divisions=0, ambient_value=(1, 1, 1))
    assert np.allclose(ctx.trace(down_rays(5)), 0.5)


@pytest.mark.parametrize("include,listed,computed", [
    (False, ["white"], False), (False, ["grey"], True), (True, ["white"], True),
    (True, ["grey"], False)])
def test_exclude_and_include_lists(include, listed, computed):
    ctx = context(SKY_PLANE, ambient_bounces=1, ambient_accuracy=0.0, ambient_divisions=64,
                  ambient_value=(0.2, 0.2, 0.2), ambient_include=include, ambient_list=listed)
    values = ctx.trace(down_rays(5))
    assert np.allclose(values, 0.5 if computed else 0.1, rtol=0.01)


def test_ambient_value_weight_averages_record_values():
    """-aw N: the default value becomes the log-average of -av (weight N) and the records'
    values darkened by AVGREFL (Radiance's dumbamb), where the cache cannot compute."""
    ctx = context(SKY_PLANE, ambient_bounces=1, ambient_accuracy=0.1, ambient_divisions=64,
                  ambient_value=(0.2, 0.2, 0.2), ambient_value_weight=2,
                  ambient_include=False, ambient_list=[])
    ctx.trace(down_rays(20))
    engine = ctx._ambient_engine
    count = engine.cache.log_count
    assert count > 0
    expected = math.exp((2 * math.log(0.2) + count * math.log(1.0) + count * math.log(0.5))
                        / (2 + count))
    got = engine._default(np.ones((1, 3)))
    assert got[0, 0] == pytest.approx(expected, rel=1e-3)


def test_radius_limits_follow_setambres():
    assert radius_limits(10.0, 64) == (10.0 / 64, 2.0)
    assert radius_limits(10.0, 5000) == pytest.approx((10.0 / 5000, 64 * 10.0 / 5000))
    assert radius_limits(10.0, 0) == pytest.approx((10e-6, 2.0))


def test_same_seed_same_result_and_finite():
    one = context(ROOM, ambient_bounces=2, ambient_accuracy=0.2, ambient_divisions=64,
                  ambient_supersamples=16, seed=7)
    two = context(ROOM, ambient_bounces=2, ambient_accuracy=0.2, ambient_divisions=64,
                  ambient_supersamples=16, seed=7)
    o, d = room_rays(100, 5)
    a = one.trace(RayBatch.primary(o, d))
    b = two.trace(RayBatch.primary(o, d))
    assert np.all(np.isfinite(a))
    assert np.array_equal(a, b)
    rec = one._ambient_engine.cache.all_records()
    assert len(rec) > 0
    for field in ("position", "normal", "udir", "radius", "gpos", "gdir", "value"):
        assert np.all(np.isfinite(getattr(rec, field)))
    assert np.all(rec.radius[:, 0] <= rec.radius[:, 1] + 1e-6)
    assert np.all(rec.radius[:, 1] <= one._ambient_engine.cache.maxarad + 1e-6)


# ----- pieces against literal transcriptions ------------------------------------------------

def test_square_to_disk_is_area_preserving_onto_the_disk():
    rng = np.random.default_rng(0)
    x, y = rng.random(200000), rng.random(200000)
    sx, sy = square_to_disk(x, y)
    r2 = sx * sx + sy * sy
    assert r2.max() < 1.0
    # uniform on the disk: r^2 uniform, angles uniform
    assert np.histogram(r2, bins=10, range=(0, 1))[0].std() < 0.02 * 20000


def _getambdiffs_literal(v, acoef):
    """Radiance's getambdiffs() as written (loops), for one hemisphere."""
    ns = v.shape[0]
    normf = 1.0 / (grey(acoef) + 1e-6)
    b = grey(v)
    ep = np.zeros((ns, ns))
    for i in range(ns):
        for j in range(ns):
            def add(i1, j1):
                d2 = (b[i, j] - b[i1, j1]) ** 2 * normf / (b[i, j] + b[i1, j1] + 1e-6)
                ep[i, j] += d2
                ep[i1, j1] += d2
            if i:
                add(i - 1, j)
            if not j:
                continue
            add(i, j - 1)
            if i:
                add(i - 1, j - 1)
    for (i, j) in [(0, 0), (0, ns - 1), (ns - 1, 0), (ns - 1, ns - 1)]:
        ep[i, j] *= 2.0
    for k in range(1, ns - 1):
        for (i, j) in [(k, 0), (k, ns - 1), (0, k), (ns - 1, k)]:
            ep[i, j] *= 6.0 / 5.0
    out = np.zeros((ns, ns))
    for i in range(ns - 1):
        for j in range(ns - 1):
            out[i, j] += 0.5 * ep[i, j] + 0.125 * (ep[i, j + 1] + ep[i + 1, j])
            out[i, j + 1] += 0.125 * ep[i, j]
            out[i + 1, j] += 0.125 * ep[i, j]
    return out


def test_division_differences_match_getambdiffs():
    rng = np.random.default_rng(4)
    v = rng.random((3, 9, 9, 3))
    acoef = rng.random((3, 3)) * 0.1
    got = division_differences(v, acoef)
    for g in range(3):
        assert np.allclose(got[g], _getambdiffs_literal(v[g], acoef[g]))


def test_evaluate_traced_shades_hits_and_misses_without_tracing_again():
    """RenderContext.evaluate_traced (the ambient sample rays' entry): rays up see the glow
    sky (radiance 1), rays down the white floor lit by -av only (0.5 x 0.2); the batch is
    not traced again (no rays counted: these shadings spawn none)."""
    ctx = context(SKY_PLANE, ambient_value=(0.2, 0.2, 0.2))
    n = 40
    origin = np.column_stack([np.linspace(-3, 3, n), np.zeros(n), np.ones(n)])
    direction = np.tile([0.0, 0.0, 1.0], (n, 1))
    direction[::2, 2] = -1.0
    batch = RayBatch.primary(origin, direction)
    hits = ctx.tracer.nearest(batch.origin, batch.direction, batch.tmax)
    before = ctx.ray_count
    values = ctx.evaluate_traced(batch, hits)
    assert ctx.ray_count == before
    assert np.allclose(values[::2], 0.1) and np.allclose(values[1::2], 1.0)


def _hemisphere_grid(rng, g, ns):
    """Sample points of g jittered hemispheres as sample_hemispheres lays them out."""
    from pyrad.render.ambient.sampling import _lift, tangent_axes
    onrm = rng.normal(size=(g, 3))
    onrm /= np.linalg.norm(onrm, axis=1)[:, None]
    ux, uy = tangent_axes(rng, onrm)
    jitter = rng.random((g, ns, ns, 2))
    i, j = np.arange(ns)[None, :, None], np.arange(ns)[None, None, :]
    sx, sy = square_to_disk((j + jitter[..., 1]) / ns, (i + jitter[..., 0]) / ns)
    dist = rng.uniform(0.05, 20.0, (g, ns, ns))
    origin = rng.normal(size=(g, 3))
    points = origin[:, None, None, :] + _lift(sx, sy, ux, uy, onrm) * dist[..., None]
    return points, origin, onrm, rng.random((g, ns, ns)), 1.0 / dist


@pytest.mark.parametrize("ns", [7, 11, 16])
def test_hessian_kernel_matches_numpy_reference(ns):
    """The compiled ambHessian (sampling_kernels) against the array version it repeats."""
    from pyrad.render.ambient import sampling_kernels
    from pyrad.render.ambient import sampling_reference
    args = _hemisphere_grid(np.random.default_rng(ns), 20, ns)
    h0, g0 = sampling_reference.hessian_and_gradient(*args)
    h1, g1 = sampling_kernels.hessian_and_gradient(*args)
    assert np.all(np.isfinite(h1)) and np.all(np.isfinite(g1))
    assert np.allclose(h1, h0, rtol=1e-9, atol=1e-12 * np.abs(h0).max())
    assert np.allclose(g1, g0, rtol=1e-9, atol=1e-12 * np.abs(g0).max())


@pytest.mark.parametrize("gathered", [True, False])
def test_gathered_and_immediate_requests_give_the_analytic_sky(gathered):
    """Requests gathered per work list (RenderContext.gather) or computed when made: both
    give E = pi L under a uniform sky and make records."""
    from pyrad.render.ambient import AmbientEngine
    ctx = context(SKY_PLANE, ambient_bounces=1, ambient_accuracy=0.1, ambient_divisions=256,
                  ambient_supersamples=0)
    ctx._ambient_engine = AmbientEngine(ctx)
    ctx._ambient_engine.gathered = gathered
    values = ctx.trace(down_rays(300))
    assert np.all(np.isfinite(values))
    assert np.allclose(values, 0.5, rtol=3e-3)
    assert len(ctx._ambient_engine.cache) > 0


def random_records(cache, rng, r: int, extent: float, **fields) -> AmbientRecords:
    """r records at random in the cube of half-size ``extent``: random orientations, radii
    between the cache's limits; the other fields as given (default: level 0, weight 1, no
    gradients or corral flags, value 1)."""
    normal = rng.normal(size=(r, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    udir = np.cross(normal, [0.3, 0.5, 0.8])
    udir /= np.linalg.norm(udir, axis=1)[:, None]
    r0 = rng.uniform(cache.minarad, cache.maxarad, r)
    radius = np.column_stack([r0, np.minimum(r0 * rng.uniform(1, 2, r), cache.maxarad)])
    values = dict(level=np.zeros(r), weight=np.ones(r), gpos=np.zeros((r, 2)),
                  gdir=np.zeros((r, 2)), corral=np.zeros(r), value=np.ones((r, 3)))
    values.update(fields)
    return AmbientRecords(position=rng.uniform(-extent, extent, (r, 3)), normal=normal,
                          udir=udir, radius=radius, **values)


def test_index_grown_in_batches_equals_index_built_at_once():
    """The node index is extended batch by batch as records come (_build_index places only
    the new ones): after several batches, with lookups between them, it must be the index
    of all the records placed at once, and look up the same values."""
    scene = compile_scene(read_scene_text("void plastic w 0 0 5 .5 .5 .5 0 0\n"
                                          "w sphere s 0 0 4 0 0 0 3\n", "t.rad"))
    params = RenderParams.for_rtrace()
    params.ambient_accuracy, params.ambient_resolution = 0.1, 256
    rng = np.random.default_rng(5)
    grown, at_once = AmbientCache(scene, params), AmbientCache(scene, params)
    batches = [random_records(grown, rng, count, 3.0) for count in (1, 300, 7, 900, 40)]
    every = AmbientRecords.concatenate(batches)
    near = rng.integers(0, len(every), 500)          # queries close to records, like them
    points = every.position[near] + rng.normal(0, 0.01, (500, 3))
    normals = every.normal[near]
    ctx = context("void plastic w 0 0 5 .5 .5 .5 0 0\nw sphere s 0 0 4 0 0 0 3\n")
    for batch in batches:
        grown.add_records(batch)
        grown.lookup(ctx, points, normals, normals, np.ones(500), 0)    # builds the index
    at_once.add_records(every)
    at_once._build_index()
    for name in ("_keys_sorted", "_order", "_node_keys", "_node_start", "_node_end",
                 "_node_minlevel", "_tree_keys"):
        np.testing.assert_array_equal(getattr(grown, name), getattr(at_once, name), name)
    assert grown._max_depth == at_once._max_depth > 3
    a = grown.lookup(ctx, points, normals, normals, np.ones(500), 0)
    b = at_once.lookup(ctx, points, normals, normals, np.ones(500), 0)
    assert (a[1] > 0).sum() > 50
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_combine_kernel_matches_numpy_reference():
    """The compiled bottom-up sums (cache_kernels.combine) give the numpy reference's values
    bit for bit, on queries that visit many nodes of many depths."""
    scene = compile_scene(read_scene_text("void plastic w 0 0 5 .5 .5 .5 0 0\n"
                                          "w sphere s 0 0 4 0 0 0 3\n", "t.rad"))
    params = RenderParams.for_rtrace()
    params.ambient_accuracy, params.ambient_resolution = 0.2, 256   # big nodes: early returns
    cache = AmbientCache(scene, params)
    rng = np.random.default_rng(2)
    records = random_records(cache, rng, 2000, 3.0)
    cache.add_records(records)
    cache._build_index()
    near = rng.integers(0, 2000, 3000)
    points = np.vstack([records.position[near] + rng.normal(0, 0.02, (3000, 3)),
                        rng.uniform(-3.5, 3.5, (500, 3))])
    normals = np.vstack([records.normal[near], np.tile([0.0, 0.0, 1.0], (500, 1))])
    ctx = context("void plastic w 0 0 5 .5 .5 .5 0 0\nw sphere s 0 0 4 0 0 0 3\n")
    pairs = cache._visited_nodes(points)
    own_w, own_c = cache._own_sums(ctx, pairs, points, normals, normals, np.ones(3500), 0)
    assert len(pairs) > 4 and sum(int((w > 0).sum()) for w in own_w) > 1000
    compiled = cache._combine(pairs, own_w, own_c, len(points))
    reference = cache_reference.combine(cache, pairs, own_w, own_c, len(points))
    assert (reference[1] > 0).sum() > 1000
    np.testing.assert_array_equal(compiled[0], reference[0])
    np.testing.assert_array_equal(compiled[1], reference[1])


def test_node_search_kernel_matches_numpy_reference():
    """The compiled node search (cache_kernels) visits the same (query, node) pairs in the
    same order as the array version, for records of many sizes in one sphere's cube."""
    scene = compile_scene(read_scene_text("void plastic w 0 0 5 .5 .5 .5 0 0\n"
                                          "w sphere s 0 0 4 0 0 0 3\n", "t.rad"))
    params = RenderParams.for_rtrace()
    params.ambient_accuracy, params.ambient_resolution = 0.1, 256
    cache = AmbientCache(scene, params)
    rng = np.random.default_rng(1)
    # records in batches with searches between them, as a render adds them: the kernel's
    # hash set of the tree keys takes the new keys in, and is made anew as it grows
    table_sizes = set()
    for batch in (20, 200, 1280):
        cache.add_records(random_records(cache, rng, batch, 3.0))
        cache._build_index()
        points = np.vstack([rng.uniform(-3.5, 3.5, (4000, 3)), cache.records.position[:50]])
        reference = cache_reference.visited_nodes(cache, points)
        compiled = cache._visited_nodes(points)
        table_sizes.add(len(cache._key_table))
        assert len(reference) == len(compiled) == cache._max_depth + 1 > 3
        for (q0, k0), (q1, k1) in zip(reference, compiled):
            assert np.array_equal(q0, q1) and np.array_equal(k0, k1)
    assert len(table_sizes) > 1
    assert sum(len(q) for q, _ in reference) > 10 * len(points)


def test_node_key_hash_set_membership():
    """cache_kernels' hash set answers as a sorted search does, for present and absent keys
    (node keys reach 19 << 57: the hashing must not lose their high bits)."""
    from pyrad.render.ambient import cache_kernels as ck
    rng = np.random.default_rng(3)
    keys = np.unique(np.concatenate([rng.integers(0, 1 << 62, 3000),
                                     (np.arange(1, 20, dtype=np.int64) << 57), [0]]))
    bits = 14
    table = np.full(1 << bits, ck.EMPTY, np.int64)
    ck.hash_insert(table, bits, keys)
    ck.hash_insert(table, bits, keys[:100])          # inserting again changes nothing
    assert (table != ck.EMPTY).sum() == len(keys)
    probes = np.concatenate([keys, rng.integers(0, 1 << 62, 3000), keys + 1])
    found = np.array([ck._exists(table, bits, k) for k in probes])
    np.testing.assert_array_equal(found, np.isin(probes, keys))


def test_own_sums_kernel_matches_numpy_reference():
    """The compiled own sums (cache_kernels.own_sums: each visited node's records through the
    pair tests) give the numpy reference's weights and colours (to rounding: the reference's
    einsum sums its products in its own order) and trace the same light-leak rays, for
    records at two levels and many weights, with gradients and corral flags (the leak test
    traces rays through a box in the middle, and plugs some), at queries near them with
    normals flipped and perturbed, and light rays (weight < 0.6)."""
    scene = compile_scene(read_scene_text(
        "void plastic w 0 0 5 .5 .5 .5 0 0\n"
        "w sphere s 0 0 4 0 0 0 3\n"
        "!genbox w b .6 .6 .6 -i\n", "t.rad"))
    params = RenderParams.for_rtrace()
    params.ambient_accuracy, params.ambient_resolution = 0.3, 32
    ctx = RenderContext(scene, params)
    cache = AmbientCache(scene, params)
    rng = np.random.default_rng(7)
    r = 800
    cache.add_records(random_records(
        cache, rng, r, 1.0, level=rng.integers(0, 2, r), weight=rng.uniform(0.05, 1.0, r),
        gpos=rng.normal(0, 2, (r, 2)), gdir=rng.normal(0, 2, (r, 2)),
        corral=np.where(rng.random(r) < 0.5, rng.integers(1, 2 ** 32, r), 0),
        value=rng.uniform(0, 1, (r, 3))))
    cache._build_index()
    normal = cache.records.normal
    near = rng.integers(0, r, 3000)
    point = cache.records.position[near] + rng.normal(0, 0.02, (3000, 3))
    ron = normal[near] + rng.normal(0, 0.1, (3000, 3))
    ron /= np.linalg.norm(ron, axis=1)[:, None]
    ron[::7] *= -1
    rn = ron + rng.normal(0, 0.05, (3000, 3))
    rn /= np.linalg.norm(rn, axis=1)[:, None]
    ray_weight = rng.uniform(0.05, 1.0, 3000)
    pairs = cache._visited_nodes(point)
    args = (ctx, pairs, point, ron, rn, ray_weight, 0)
    before = ctx.ray_count
    w0, c0 = cache_reference.own_sums(cache, *args)
    numpy_rays = ctx.ray_count - before
    w1, c1 = cache._own_sums(*args)
    assert ctx.ray_count - before == 2 * numpy_rays > 0      # the same leak tests
    assert sum(int((w > 0).sum()) for w in w0) > 300
    for depth in range(len(pairs)):
        assert ((w1[depth] > 0) == (w0[depth] > 0)).all()
        np.testing.assert_allclose(w1[depth], w0[depth], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(c1[depth], c0[depth], rtol=1e-12, atol=1e-15)
    # and some records were plugged (a pair's sum without a leak test would differ)
    ctx_no_leaks = RenderContext(scene, params)
    cache.records.corral[:] = 0
    w2, _ = cache._own_sums(ctx_no_leaks, *args[1:])
    assert ctx_no_leaks.ray_count == 0
    assert any((a != b).any() for a, b in zip(w2, w1))


# ----- against Radiance's rtrace ----------------------------------------------------------------

def _rtrace_both(radiance, tmp_path, options, n, seed, repeats=(1, 1)):
    """Values at n room points from Radiance's rtrace and pyrad's, the lamp's own points left
    out: two arrays (repeats, points). Each ray is sent ``repeats`` (Radiance's, pyrad's)
    times in a row in one run; with -u+ and the cache off every copy is an independent sample
    (with the cache on they would share records, so use (1, 1) there).

    Rays starting inside the blocker are left out before tracing: they see its dark inside,
    where Radiance gives 0 or ~1e-10 by chance, so a filter on values would keep a different
    set of points from run to run."""
    from conftest import run_pyrad
    (tmp_path / "room.rad").write_text(ROOM)
    theirs = tmp_path / "room.oct"
    theirs.write_bytes(radiance.run("oconv", "room.rad", cwd=tmp_path).stdout)
    ours = tmp_path / "room.pyoct"
    ours.write_bytes(run_pyrad("oconv", "room.rad", cwd=tmp_path, check=True).stdout)
    origin, direction = room_rays(n, seed)
    outside = np.linalg.norm(origin - BLOCKER_CENTRE, axis=1) > BLOCKER_RADIUS
    rays = np.hstack([origin, direction])[outside]
    n = len(rays)
    args = ["-h", "-ov", "-u+", "-ds", "0", "-dj", "0", "-lr", "8", "-lw", "1e-4", *options]

    def ray_text(copies):
        rows = np.repeat(rays, copies, axis=0)
        return "".join(" ".join(f"{x:.6f}" for x in row) + "\n" for row in rows).encode()

    def values(output, copies):
        rgb = np.loadtxt(output.decode().splitlines()).reshape(n, copies, 3)
        return grey(rgb).T

    r_copies, p_copies = repeats
    r = values(radiance.run("rtrace", *args, theirs, input=ray_text(r_copies),
                            cwd=tmp_path).stdout, r_copies)
    p = values(run_pyrad("rtrace", *args, ours, input=ray_text(p_copies), cwd=tmp_path,
                         check=True).stdout, p_copies)
    keep = r[0] < 40                             # not the lamp itself (it shows 50)
    return r[:, keep], p[:, keep]


def _rel_rms(x, y):
    return float(np.sqrt(np.mean(((x - y) / ((x + y) / 2)) ** 2)))


@pytest.mark.oracle
@pytest.mark.parametrize("bounces", [1, 2])
def test_room_against_rtrace_without_cache(radiance, tmp_path, bounces):
    """-aa 0 -ad 1024 -as 0: no bias and no more noise than Radiance's, point by point.

    Each of 200 points is traced 6 times by Radiance (mean m, variance s^2, relative to m) and
    3 times by pyrad (mean c, variance v). Unbiased, (c - m)^2 averages s^2 (1/6 + 1/3); as
    noisy, v averages s^2. Both ratios are 1 for Radiance against itself; resampling 12
    Radiance copies put their 99.9th percentiles at 1.27 (bias) and 1.21 (spread), so the
    limits below fail by luck far less than once in a thousand runs. (The test of 40 points
    and one pyrad value it replaces failed Radiance against itself 1.7% of the time.)"""
    r_copies, p_copies = 6, 3
    theirs, ours = _rtrace_both(radiance, tmp_path, ["-ab", str(bounces), "-aa", "0", "-ad",
                                                     "1024", "-as", "0"], 200, 11,
                                (r_copies, p_copies))
    assert np.all(np.isfinite(ours))
    m = theirs.mean(axis=0)
    their_var = np.mean(theirs.var(axis=0, ddof=1) / m ** 2)
    bias = np.sqrt(np.mean(((ours.mean(axis=0) - m) / m) ** 2)
                   / (their_var * (1 / r_copies + 1 / p_copies)))
    spread = np.sqrt(np.mean(ours.var(axis=0, ddof=1) / m ** 2) / their_var)
    print(f"\n-ab {bounces}: pyrad's mean from Radiance's {bias:.3f}, pyrad's spread "
          f"{spread:.3f}, in units of what Radiance's own noise gives")
    assert bias < 1.5
    assert spread < 1.4
    assert ours.mean() == pytest.approx(theirs.mean(), rel=0.01)


@pytest.mark.oracle
@pytest.mark.slow
def test_room_cache_error_like_radiance(radiance, tmp_path):
    """Cache on (-aa 0.1 -ar 64 -ad 1024 -as 512) against cache off: pyrad's difference is
    held to Radiance's own cache-against-no-cache difference on the same points."""
    cached = ["-ab", "1", "-aa", "0.1", "-ar", "64", "-ad", "1024", "-as", "512"]
    exact = ["-ab", "1", "-aa", "0", "-ad", "1024", "-as", "0"]
    (ra,), (pa,) = _rtrace_both(radiance, tmp_path, cached, 600, 12)
    (rb,), (pb,) = _rtrace_both(radiance, tmp_path, exact, 600, 12)
    theirs = _rel_rms(ra, rb)
    ours = _rel_rms(pa, pb)
    print(f"\ncache against no cache: pyrad {ours:.4f}, Radiance {theirs:.4f}")
    assert ours < 1.5 * theirs + 0.003
    assert pa.mean() == pytest.approx(ra.mean(), rel=0.01)
