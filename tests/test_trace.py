"""The combined nearest-hit query: against Radiance's rtrace, analytic cases, and the
self-intersection policy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyrad.errors import PyradError
from pyrad.geometry.cone import CONE_TYPES, Cones
from pyrad.geometry.ring import Rings
from pyrad.geometry.sphere import Spheres
from pyrad.render.trace import CONE, MISS, RING, SPHERE, TRIANGLE, Tracer
from pyrad.scene.reader import read_scene_text

ORACLE_SCENE = """\
void plastic m 0 0 5 .5 .5 .5 0 0
m sphere s1 0 0 4 0 0 0 1
m sphere s2 0 0 4 -1.2 -1.1 0.6 0.45
m bubble b1 0 0 4 3 0 0 0.8
m cone c1 0 0 8 -3 0 -1 -3 0 1 1 0.3
m cone c2 0 0 8 -3.5 -3 -1 -2 -3.5 1.5 0 0.7
m cup cu1 0 0 8 0 3 -1 0 3 1 0.2 0.9
m cylinder cy1 0 0 7 3 3 -1 3.5 3 1 0.5
m tube t1 0 0 7 -3 3 -1 -3 3.2 1 0.6
m ring r1 0 0 8 0 -3 0 0 0.3 1 0.3 1
m ring r2 0 0 8 3 -3 0 1 1 1 0 0.8
m polygon floor 0 0 12 -6 -6 -2  6 -6 -2  6 6 -2  -6 6 -2
m polygon wall 0 0 12 -6 6 -2  -6 6 3  6 6 3  6 6 -2
m polygon tri 0 0 9 1 -1 2.5  2 -1 2.5  1.5 0 3.5
m polygon pent 0 0 15 -1 -5 -1  1 -5 -1  1.5 -4 0  0 -3.5 0.5  -1.5 -4 0
"""


def fan_triangles(polygons):
    """Vertices, triangles, surfaces of convex polygons (fan from the first vertex)."""
    verts, tris, surf = [], [], []
    for surface, prim in polygons:
        pts = np.reshape(prim.reals, (-1, 3))
        base = len(verts)
        verts.extend(pts)
        for k in range(1, len(pts) - 1):
            tris.append((base, base + k, base + k + 1))
            surf.append(surface)
    return np.array(verts, np.float32), np.array(tris, np.int32), np.array(surf, np.int32)


def tracer_from_text(text, threads=2):
    prims = [p for p in read_scene_text(text, "oracle.rad") if p.type != "plastic"]
    by_type = lambda kinds: [(i, p) for i, p in enumerate(prims) if p.type in kinds]
    spheres = by_type(("sphere", "bubble"))
    cones = by_type(CONE_TYPES)
    rings = by_type(("ring",))
    v, t, s = fan_triangles(by_type(("polygon",)))
    return Tracer(v, t, s, threads=threads,
                  spheres=Spheres.from_primitives([p for _, p in spheres], [i for i, _ in spheres]),
                  cones=Cones.from_primitives([p for _, p in cones], [i for i, _ in cones]),
                  rings=Rings.from_primitives([p for _, p in rings], [i for i, _ in rings])), prims


def oracle_rays(n=3000, seed=5):
    rng = np.random.default_rng(seed)
    start = rng.normal(size=(n, 3))
    start = 12 * start / np.linalg.norm(start, axis=1)[:, None]
    # a third start inside the scene: inside spheres, the bubble, the tube, between objects
    start[: n // 3] = rng.uniform(-4, 4, (n // 3, 3))
    start[:40] = [3, 0, 0] + rng.uniform(-0.4, 0.4, (40, 3))        # inside the bubble
    start[40:80] = [-3, 3.1, 0] + rng.uniform(-0.3, 0.3, (40, 3))   # inside the tube
    aim = rng.uniform(-5, 5, (n, 3))
    dirs = aim - start
    return start, dirs / np.linalg.norm(dirs, axis=1)[:, None]


def rtrace_LN(radiance, tmp_path, text, origins, dirs):
    (tmp_path / "scene.rad").write_text(text)
    octree = radiance.run("oconv", tmp_path / "scene.rad").stdout
    (tmp_path / "scene.oct").write_bytes(octree)
    rays = "".join(" ".join(repr(float(x)) for x in (*o, *d)) + "\n"
                   for o, d in zip(origins, dirs))
    out = radiance.run("rtrace", "-h", "-ab", "0", "-fad", "-oLN", tmp_path / "scene.oct",
                       input=rays.encode()).stdout
    values = np.frombuffer(out, np.float64).reshape(-1, 4)
    return values[:, 0], values[:, 1:]


def assert_agrees_with_rtrace(hits, dist, normal):
    radiance_hit = dist < 1e9
    assert radiance_hit.mean() > 0.5 and (~radiance_hit).sum() > 50   # both cases exercised
    same = radiance_hit == hits.hit
    # a ray grazing an edge may fall either side of it; that must stay a rare exception
    assert same.mean() >= 0.999, f"{(~same).sum()} rays disagree on hit/miss"
    both = radiance_hit & hits.hit
    rel = np.abs(hits.t[both] - dist[both]) / dist[both]
    agree = rel <= 1e-5
    assert agree.mean() >= 0.999, f"distance disagreements: {np.sort(rel)[-5:]}"
    good = np.flatnonzero(both)[agree]
    assert np.abs(hits.normal[good] - normal[good]).max() <= 1e-5
    return {"rays": len(dist), "hit_miss_disagree": int((~same).sum()),
            "max_rel_t": float(rel.max()) if rel.size else 0.0,
            "max_normal": float(np.abs(hits.normal[both] - normal[both]).max())}


@pytest.mark.oracle
def test_nearest_matches_rtrace(radiance, tmp_path):
    tracer, prims = tracer_from_text(ORACLE_SCENE)
    origins, dirs = oracle_rays()
    dist, normal = rtrace_LN(radiance, tmp_path, ORACLE_SCENE, origins, dirs)
    hits = tracer.nearest(origins, dirs)
    print(assert_agrees_with_rtrace(hits, dist, normal))
    # every kind of surface took part, bubble and tube from inside included
    kinds = {prims[s].type for s in hits.surface[hits.hit]}
    assert kinds == {"sphere", "bubble", "cone", "cup", "cylinder", "tube", "ring", "polygon"}
    assert (hits.kind[:40] == SPHERE).all()            # inside the bubble: always its wall
    assert (hits.kind[40:80] == CONE).mean() > 0.5     # inside the (open) tube: mostly its wall


@pytest.mark.oracle
def test_compiled_scene_tables_trace_like_rtrace(radiance, tmp_path):
    """The oconv engineer's compiled Scene feeds the tracer directly (Tracer.from_scene)."""
    from pyrad.scene.compile import compile_scene
    scene = compile_scene(read_scene_text(ORACLE_SCENE, "oracle.rad"))
    origins, dirs = oracle_rays(seed=9)
    dist, normal = rtrace_LN(radiance, tmp_path, ORACLE_SCENE, origins, dirs)
    print(assert_agrees_with_rtrace(Tracer.from_scene(scene).nearest(origins, dirs), dist,
                                    normal))


@pytest.mark.oracle
def test_genworm_chain_matches_rtrace(radiance, tmp_path):
    """Many touching spheres and cones (genworm): the BVH's nearest is Radiance's nearest."""
    worm = radiance.shell("genworm m worm '3*cos(2*PI*t)' '3*sin(2*PI*t)' '2*t-1' "
                          "'0.3+0.1*sin(6*PI*t)' 100").decode()
    text = "void plastic m 0 0 5 .5 .5 .5 0 0\n" + worm
    tracer, prims = tracer_from_text(text)
    assert len(tracer.spheres) == 101 and len(tracer.cones) == 100
    rng = np.random.default_rng(2)
    origins = rng.uniform(-8, 8, (2000, 3))
    along = rng.uniform(0, 1, 2000)     # aim near the worm's spine
    aim = np.column_stack([3 * np.cos(2 * np.pi * along), 3 * np.sin(2 * np.pi * along),
                           2 * along - 1]) + rng.uniform(-0.5, 0.5, (2000, 3))
    dirs = (aim - origins) / np.linalg.norm(aim - origins, axis=1)[:, None]
    dist, normal = rtrace_LN(radiance, tmp_path, text, origins, dirs)
    print(assert_agrees_with_rtrace(tracer.nearest(origins, dirs), dist, normal))


# ---- analytic and policy tests ----------------------------------------------------------
def square(z=0.0, flip=False):
    v = np.array([[-1, -1, z], [1, -1, z], [1, 1, z], [-1, 1, z]], np.float32)
    t = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    return v, (t[:, ::-1].copy() if flip else t)


@pytest.mark.parametrize("flip", [False, True])
def test_triangle_distance_and_right_hand_normal(flip):
    v, t = square(z=0.3, flip=flip)
    tracer = Tracer(v, t, [4, 4])
    rng = np.random.default_rng(0)
    o = np.column_stack([rng.uniform(-0.9, 0.9, 500), rng.uniform(-0.9, 0.9, 500),
                         np.full(500, 7.0)])
    d = rng.normal(size=(500, 3)) * [0.02, 0.02, 0] + [0, 0, -1]
    d /= np.linalg.norm(d, axis=1)[:, None]
    hits = tracer.nearest(o, d)
    expected_t = (0.3 - 7.0) / d[:, 2]
    inside = np.all(np.abs(o[:, :2] + expected_t[:, None] * d[:, :2]) < 0.999, axis=1)
    assert (hits.kind[inside] == TRIANGLE).all() and (hits.surface[inside] == 4).all()
    # float32 0.3 is the plane: distances exact to float64 rounding, not float32's
    plane = float(np.float32(0.3))
    assert np.allclose(hits.t[inside], (plane - 7.0) / d[inside, 2], rtol=1e-13)
    assert np.allclose(hits.point[inside, 2], plane, atol=1e-13)
    assert np.allclose(hits.normal[inside], [0, 0, -1 if flip else 1])


def test_ray_leaving_a_triangle_does_not_hit_it_again():
    v1, t1 = square(0.0)
    v2, t2 = square(1.0)
    tracer = Tracer(np.vstack([v1, v2 * np.float32(1.0)]) + np.float32(1000),
                    np.vstack([t1, t2 + 4]), [0, 0, 1, 1])
    rng = np.random.default_rng(1)
    # origins on the first square (far from the world origin, so float32 rounds them)
    p = np.column_stack([rng.uniform(-0.9, 0.9, 2000), rng.uniform(-0.9, 0.9, 2000),
                         np.zeros(2000)]) + 1000
    d = rng.normal(size=(2000, 3)) * [0.1, 0.1, 0] + [0, 0, 1]
    d[::2] *= [1, 1, 0.05]                       # half of them at grazing angles
    d /= np.linalg.norm(d, axis=1)[:, None]
    hits = tracer.nearest(p, d)
    expected = (1001.0 - p[:, 2]) / d[:, 2]
    lands = np.all(np.abs(p[:, :2] + expected[:, None] * d[:, :2] - 1000) < 0.99, axis=1)
    assert lands.sum() > 500
    assert (hits.surface[lands] == 1).all()
    assert np.allclose(hits.t[lands], expected[lands], rtol=1e-9)
    assert not (hits.surface == 0).any()


def test_refracted_ray_inside_a_sphere_finds_the_far_side():
    tracer = Tracer(spheres=Spheres.from_arrays([[0, 0, 0]], [1.0], [False], [0]))
    o = np.array([[0, 0, 5.0]])
    d = np.array([[0, 0.1, -1.0]]) / np.linalg.norm([0, 0.1, -1])
    first = tracer.nearest(o, d)
    assert first.kind[0] == SPHERE
    second = tracer.nearest(first.point, d)             # starts exactly on the surface
    assert second.kind[0] == SPHERE
    chord = 2 * np.sqrt(1 - (np.cross(o[0], d[0]) ** 2).sum())
    assert second.t[0] == pytest.approx(chord, rel=1e-12)
    assert tracer.nearest(first.point, -d).kind[0] == MISS   # leaving outward: nothing


def test_tmax_and_occlusion():
    v, t = square(0.0)
    tracer = Tracer(v, t, [0, 0], rings=Rings.from_arrays([[0, 0, 2]], [[0, 0, 1]], [0], [1], [1]),
                    cones=Cones.from_arrays([[5, 0, -1]], [[5, 0, 1]], [0.5], [0.5], [False], [2]))
    o = np.array([[0, 0, 5.0], [0, 0, 5.0], [0, 0, 1.0], [7, 0, 0], [7, 0, 0]])
    d = np.array([[0, 0, -1.0], [0, 0, -1.0], [0, 0, -1.0], [-1, 0, 0], [-1, 0, 0]])
    tmax = np.array([2.5, 3.5, 0.9999, 1.4, 1.6])
    hits = tracer.nearest(o, d, tmax)
    assert list(hits.kind) == [MISS, RING, MISS, MISS, CONE]
    assert hits.t[1] == 3.0 and hits.t[4] == pytest.approx(1.5, rel=1e-14)
    assert list(tracer.occluded(o, d, tmax)) == [False, True, False, False, True]
    assert list(tracer.nearest(o, d).kind) == [RING, RING, TRIANGLE, CONE, CONE]


def test_one_and_two_threads_agree():
    tracer, _ = tracer_from_text(ORACLE_SCENE, threads=2)
    single, _ = tracer_from_text(ORACLE_SCENE, threads=1)
    o, d = oracle_rays(n=200_000, seed=3)
    a, b = tracer.nearest(o, d), single.nearest(o, d)
    assert np.array_equal(a.surface, b.surface) and np.array_equal(a.t, b.t)


def test_bad_rays_are_one_clear_error():
    tracer = Tracer(spheres=Spheres.from_arrays([[0, 0, 0]], [1.0], [False], [0]))
    with pytest.raises(PyradError, match="finite"):
        tracer.nearest([[0, 0, np.nan]], [[0, 0, 1]])
    with pytest.raises(PyradError, match="origins"):
        tracer.nearest(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(PyradError, match="out of range"):
        Tracer(np.zeros((3, 3), np.float32), [[0, 1, 5]], [0])


# ---- the numba backend against the numpy reference ----------------------------------------
def random_scene(rng, backend, n_boxes=6, ns=25, nc=20, nr=8):
    """Random axis-aligned boxes (triangles, some far from the origin so float32 rounds them)
    and a crowd of spheres, cones and rings."""
    verts, tris = [], []
    corners = np.array([[(k >> a) & 1 for a in range(3)] for k in range(8)], float)
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    for b in range(n_boxes):
        lo = rng.uniform(-8, 8, 3)
        verts.append(lo + corners * rng.uniform(0.2, 6, 3))
        tris += [(8 * b + f[0], 8 * b + f[i], 8 * b + f[i + 1]) for f in faces for i in (1, 2)]
    surf = np.repeat(np.arange(n_boxes), 12)
    p0 = rng.uniform(-8, 8, (nc, 3))
    r0 = rng.uniform(0, 1, nc)
    if not n_boxes:
        verts, tris, surf = None, None, None
    else:
        verts, tris = np.vstack(verts), np.array(tris)
    return Tracer(verts, tris, surf, backend=backend,
                  spheres=Spheres.from_arrays(rng.uniform(-8, 8, (ns, 3)),
                                              rng.uniform(0.2, 1.5, ns), rng.random(ns) < 0.3,
                                              100 + np.arange(ns)),
                  cones=Cones.from_arrays(p0, p0 + rng.uniform(-3, 3, (nc, 3)), r0,
                                          np.where(rng.random(nc) < 0.5, r0,
                                                   rng.uniform(0.1, 1.5, nc)),
                                          rng.random(nc) < 0.3, 200 + np.arange(nc)),
                  rings=Rings.from_arrays(rng.uniform(-8, 8, (nr, 3)), rng.normal(size=(nr, 3)),
                                          rng.uniform(0, 0.5, nr), rng.uniform(0.6, 2, nr),
                                          300 + np.arange(nr)))


def assert_same_hits(a, b):
    for field in ("kind", "primitive", "surface", "t", "point", "normal", "uv"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field


@settings(max_examples=12, deadline=None)
@given(s=st.integers(0, 2**32 - 1), boxes=st.integers(0, 6), ns=st.integers(0, 25),
       nc=st.integers(0, 20), nr=st.integers(0, 8))
def test_numba_backend_gives_identical_hits(s, boxes, ns, nc, nr):
    rng = np.random.default_rng(s)
    fast = random_scene(np.random.default_rng(s), "numba", boxes, ns, nc, nr)
    ref = random_scene(np.random.default_rng(s), "numpy", boxes, ns, nc, nr)
    o = rng.uniform(-12, 12, (6000, 3))
    d = rng.normal(size=(6000, 3))
    d[:50] = [1.0, 0, 0]                          # axis-parallel rays
    d[50:100, 1] *= 1e-200                        # ... and nearly so (huge slab inverses)
    d /= np.linalg.norm(d, axis=1)[:, None]
    tmax = np.where(rng.random(6000) < 0.3, rng.uniform(0, 20, 6000), np.inf)
    first = fast.nearest(o, d, tmax)
    assert_same_hits(first, ref.nearest(o, d, tmax))
    # secondary rays from the hit points (the self-intersection and retry rules at work)
    bounce = rng.normal(size=(6000, 3))
    bounce /= np.linalg.norm(bounce, axis=1)[:, None]
    second = fast.nearest(first.point, bounce)
    assert_same_hits(second, ref.nearest(first.point, bounce))
    assert np.array_equal(fast.occluded(first.point, bounce, tmax),
                          ref.occluded(first.point, bounce, tmax))
    assert np.array_equal(fast.occluded(o, d, tmax), ref.occluded(o, d, tmax))
    if boxes + ns + nc + nr:
        assert first.hit.any()


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(PyradError, match="backend"):
        Tracer(backend="cuda")


def test_importing_the_tracer_does_not_load_numba():
    """numba (and its compilation) waits for the first query."""
    import subprocess
    import sys
    code = ("import sys, pyrad, pyrad.render.trace, pyrad.geometry.quadric_bvh;"
            "assert 'numba' not in sys.modules, 'numba imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_auto_backend_loads_numba_only_once_the_work_repays_it():
    import subprocess
    import sys
    code = """if True:
        import sys, numpy as np
        from pyrad.geometry.sphere import Spheres
        from pyrad.render.trace import Tracer
        tracer = Tracer(spheres=Spheres.from_arrays([[0, 0, 0]], [1.0], [False], [0]))
        o, d = np.zeros((2000, 3)) + [0, 0, 5], np.zeros((2000, 3)) + [0, 0, -1]
        small = tracer.nearest(o, d)
        assert 'numba' not in sys.modules, 'a small query loaded numba'
        big = tracer.nearest(np.repeat(o, 100, axis=0), np.repeat(d, 100, axis=0))
        assert 'pyrad.render.trace_kernels' in sys.modules, 'a big query stayed in numpy'
        assert np.array_equal(big.t[:2000], small.t) and (small.t == 4).all()
    """
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_grazing_ray_leaving_a_wall_reaches_the_floor(backend):
    """A ray leaving a wall of a closed room at a grazing angle (a shadow ray toward a
    jittered sun straight below the room) hits the floor a hair from the wall. Embree, given
    the float32-rounded start, found the wall again; pushing the start along the ray moved it
    almost not at all off the wall, every retry found the wall, and the ray was lost: it saw
    the sun through the floor (issue 14). Both backends, the same hits."""
    wall = np.array([[0, 3, 0], [4, 3, 0], [4, 3, 2.5], [0, 3, 2.5]], np.float32)
    floor = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], np.float32)
    quad = np.array([[0, 1, 2], [0, 2, 3]])
    tracer = Tracer(np.vstack([wall, floor]), np.vstack([quad, quad + 4]), [0, 0, 1, 1],
                    backend=backend)
    rng = np.random.default_rng(5)
    n = 4000
    origins = np.column_stack([rng.uniform(0.1, 3.9, n), np.full(n, 3.0),
                               rng.uniform(0.1, 2.4, n)])
    dirs = np.column_stack([rng.uniform(-0.01, 0.01, n), -10.0 ** rng.uniform(-6, -2, n),
                            -np.ones(n)])
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    hits = tracer.nearest(origins, dirs)
    assert (hits.surface == 1).all(), f"{(hits.surface != 1).sum()} rays lost"
    expected = origins[:, 2] / -dirs[:, 2]
    assert np.allclose(hits.t, expected, rtol=1e-9)
    assert tracer.occluded(origins, dirs, np.full(n, np.inf)).all()
    other = Tracer(np.vstack([wall, floor]), np.vstack([quad, quad + 4]), [0, 0, 1, 1],
                   backend="numpy" if backend == "numba" else "numba")
    assert_same_hits(hits, other.nearest(origins, dirs))
