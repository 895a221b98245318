"""Exact quadrics against a scalar reference written here, and analytic truths.

The reference solves each ray-surface equation one ray at a time in plain Python floats, in the
surface's own frame (textbook quadratic formula), independent of pyrad's vectorized,
cancellation-avoiding code.  Rays whose answer is numerically marginal (grazing tangents, hits
within 1e-7 of a cone's end) are left out of the hit/miss comparison.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyrad.errors import SceneError
from pyrad.geometry.cone import Cones
from pyrad.geometry.quadric_bvh import QuadricIndex
from pyrad.geometry.ring import Rings
from pyrad.geometry.sphere import Spheres
from pyrad.scene.primitive import Primitive

FTINY = 1e-6
MARGIN = 1e-7


# ---- scalar references ----------------------------------------------------------------------
def _roots(a, b, c):
    """Textbook real roots of a t^2 + b t + c (ascending), with a marginality flag."""
    disc = b * b - 4 * a * c
    scale = b * b + abs(4 * a * c) + 1e-300
    marginal = abs(disc) < 1e-9 * scale
    if abs(a) < 1e-12 * (abs(b) + abs(c)):
        return ([-c / b] if b else []), marginal
    if disc < 0:
        return [], marginal
    s = math.sqrt(disc)
    return sorted([(-b - s) / (2 * a), (-b + s) / (2 * a)]), marginal


def ref_sphere(o, d, c, r):
    oc = [o[i] - c[i] for i in range(3)]
    roots, marginal = _roots(sum(x * x for x in d), 2 * sum(d[i] * oc[i] for i in range(3)),
                             sum(x * x for x in oc) - r * r)
    for t in roots:
        if t > FTINY:
            return t, marginal
    return math.inf, marginal


def _frame(axis):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(a, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(a, u), a


def ref_cone(o, d, p0, p1, r0, r1):
    """Cone side in the local frame: x^2 + y^2 = (r0 + k z)^2, 0 <= z <= L."""
    u, v, a = _frame(np.subtract(p1, p0))
    length = float(np.linalg.norm(np.subtract(p1, p0)))
    k = (r1 - r0) / length
    w = np.subtract(o, p0)
    ox, oy, oz = (float(np.dot(w, e)) for e in (u, v, a))
    dx, dy, dz = (float(np.dot(d, e)) for e in (u, v, a))
    ra = r0 + k * oz
    rb = k * dz
    roots, marginal = _roots(dx * dx + dy * dy - rb * rb, 2 * (ox * dx + oy * dy - ra * rb),
                             ox * ox + oy * oy - ra * ra)
    for t in roots:
        if t <= FTINY:
            continue
        z = oz + t * dz
        if abs(z) < MARGIN * length or abs(z - length) < MARGIN * length:
            marginal = True
        if 0 <= z <= length:
            return t, marginal
    return math.inf, marginal


def ref_ring(o, d, c, n, r0, r1):
    n = np.asarray(n, float) / np.linalg.norm(n)
    dn = float(np.dot(d, n))
    if abs(dn) <= FTINY:
        return math.inf, True
    t = float(np.dot(np.subtract(c, o), n)) / dn
    p = np.asarray(o) + t * np.asarray(d)
    rr = math.sqrt(float(np.sum((p - c) ** 2)))
    marginal = min(abs(rr - r0), abs(rr - r1)) < MARGIN * r1
    if t > FTINY and r0 <= rr <= r1:
        return t, marginal
    return math.inf, marginal


# ---- ray sets -------------------------------------------------------------------------------
def rays_toward(rng, target, spread, n=64, distance=10.0):
    """Unit rays from a shell around ``target`` aimed at points within ``spread`` of it."""
    start_dir = rng.normal(size=(n, 3))
    start_dir /= np.linalg.norm(start_dir, axis=1)[:, None]
    origins = np.asarray(target) + distance * start_dir * rng.uniform(0.5, 2.0, (n, 1))
    aim = np.asarray(target) + rng.uniform(-spread, spread, (n, 3))
    dirs = aim - origins
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    return origins, dirs


coord = st.floats(-50, 50)
radius = st.floats(0.05, 20)
seed = st.integers(0, 2**32 - 1)


def _compare(t_fast, refs):
    for k, (t_ref, marginal) in enumerate(refs):
        if marginal:
            continue
        if math.isinf(t_ref):
            assert math.isinf(t_fast[k]), f"ray {k}: reference misses, got t={t_fast[k]}"
        else:
            assert math.isfinite(t_fast[k]), f"ray {k}: reference hits at {t_ref}, got a miss"
            assert abs(t_fast[k] - t_ref) <= 1e-9 * max(1.0, t_ref)


def _intersect(table, n):
    """Ray i against row 0, through the table's own query."""
    return lambda o, d: table.intersect(np.zeros(n, int), o, d, np.full(n, FTINY),
                                        np.full(n, np.inf))


@settings(max_examples=60, deadline=None)
@given(cx=coord, cy=coord, cz=coord, r=radius, bubble=st.booleans(), s=seed)
def test_sphere_matches_reference_and_surface(cx, cy, cz, r, bubble, s):
    rng = np.random.default_rng(s)
    c = np.array([cx, cy, cz])
    spheres = Spheres.from_arrays([c], [r], [bubble], [7])
    o, d = rays_toward(rng, c, 1.5 * r, distance=3 * r + 1)
    # a few rays start inside the sphere: they must find the far side
    o[:8] = c + rng.uniform(-0.5, 0.5, (8, 3)) * r
    t = _intersect(spheres, len(o))(o, d)
    _compare(t, [ref_sphere(o[k], d[k], c, r) for k in range(len(o))])
    hit = np.isfinite(t)
    assert hit[:8].all()
    p = o[hit] + t[hit, None] * d[hit]
    assert np.allclose(np.linalg.norm(p - c, axis=1), r, rtol=1e-9, atol=0)
    n = spheres.normals(np.zeros(hit.sum(), int), p)
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-12)
    outward = (p - c) / r
    assert np.allclose(n, -outward if bubble else outward, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(p0=st.tuples(coord, coord, coord), p1=st.tuples(coord, coord, coord),
       r0=st.floats(0, 10), r1=radius, cylinder=st.booleans(), inward=st.booleans(), s=seed)
def test_cone_and_cylinder_match_reference_and_surface(p0, p1, r0, r1, cylinder, inward, s):
    p0, p1 = np.array(p0), np.array(p1)
    length = np.linalg.norm(p1 - p0)
    if length < 0.1:
        p1 = p0 + np.array([0.0, 0.0, 1.0])
        length = 1.0
    if cylinder:
        r0 = r1
    rng = np.random.default_rng(s)
    cones = Cones.from_arrays([p0], [p1], [r0], [r1], [inward], [3])
    mid = 0.5 * (p0 + p1)
    o, d = rays_toward(rng, mid, 0.6 * length + max(r0, r1), distance=length + 2 * max(r0, r1))
    t = _intersect(cones, len(o))(o, d)
    _compare(t, [ref_cone(o[k], d[k], p0, p1, r0, r1) for k in range(len(o))])
    hit = np.isfinite(t)
    p = o[hit] + t[hit, None] * d[hit]
    # on the surface: distance from the axis equals the radius at that height
    axis = (p1 - p0) / length
    z = (p - p0) @ axis
    radial = (p - p0) - z[:, None] * axis
    rz = r0 + z / length * (r1 - r0)
    assert np.all(np.abs(np.linalg.norm(radial, axis=1) - rz) <= 1e-9 * (max(r0, r1) + length))
    assert np.all((z >= -1e-9 * length) & (z <= length * (1 + 1e-9)))
    # normal: unit, along the gradient of F = |radial| - r(z)
    away = np.linalg.norm(radial, axis=1) > 1e-6 * max(r0, r1)
    n = cones.normals(np.zeros(hit.sum(), int), p)[away]
    radial, = (radial[away],)
    grad = radial / np.linalg.norm(radial, axis=1)[:, None] - (r1 - r0) / length * axis
    grad /= np.linalg.norm(grad, axis=1)[:, None]
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-12)
    assert np.allclose(n, -grad if inward else grad, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(c=st.tuples(coord, coord, coord), n=st.tuples(*[st.floats(-1, 1)] * 3),
       r0=st.floats(0, 5), width=st.floats(0.01, 10), s=seed)
def test_ring_matches_reference(c, n, r0, width, s):
    c, n = np.array(c), np.array(n)
    if np.linalg.norm(n) < 0.1:
        n = np.array([0.0, 0.0, 1.0])
    r1 = r0 + width
    rings = Rings.from_arrays([c], [n], [r0], [r1], [5])
    rng = np.random.default_rng(s)
    o, d = rays_toward(rng, c, 1.2 * r1, distance=2 * r1 + 1)
    t = _intersect(rings, len(o))(o, d)
    _compare(t, [ref_ring(o[k], d[k], c, n, r0, r1) for k in range(len(o))])
    hit = np.isfinite(t)
    p = o[hit] + t[hit, None] * d[hit]
    unit = n / np.linalg.norm(n)
    assert np.all(np.abs((p - c) @ unit) <= 1e-9 * (np.linalg.norm(c) + r1))
    assert np.allclose(rings.normals(np.zeros(hit.sum(), int), p), unit, atol=1e-15)


def test_distant_origin_keeps_small_sphere_precise():
    """A 1 mm sphere seen from 10 km: naive b^2 - 4ac would lose the hit point's digits."""
    spheres = Spheres.from_arrays([[0, 0, 0]], [1e-3], [False], [0])
    o = np.array([[1e4, 2e-4, 0.0]])
    d = np.array([[-1.0, 0, 0]])
    t = _intersect(spheres, 1)(o, d)
    p = o + t[:, None] * d
    assert abs(np.linalg.norm(p) - 1e-3) <= 1e-9 * 1e-3 * 1e4   # float64 of 1e4 origin
    assert t[0] == pytest.approx(1e4 - math.sqrt(1e-6 - 4e-8), rel=1e-14)


@settings(max_examples=15, deadline=None)
@given(s=seed)
def test_bvh_nearest_equals_scalar_brute_force(s):
    rng = np.random.default_rng(s)
    ns, nc, nr = 40, 30, 10
    spheres = Spheres.from_arrays(rng.uniform(-10, 10, (ns, 3)), rng.uniform(0.2, 1.5, ns),
                                  rng.random(ns) < 0.3, np.arange(ns))
    p0 = rng.uniform(-10, 10, (nc, 3))
    p1 = p0 + rng.uniform(-3, 3, (nc, 3))
    r0 = rng.uniform(0, 1, nc)
    r1 = np.where(rng.random(nc) < 0.5, r0, rng.uniform(0.1, 1.5, nc))
    cones = Cones.from_arrays(p0, p1, r0, r1, rng.random(nc) < 0.3, np.arange(nc))
    rings = Rings.from_arrays(rng.uniform(-10, 10, (nr, 3)), rng.normal(size=(nr, 3)),
                              rng.uniform(0, 0.5, nr), rng.uniform(0.6, 2, nr), np.arange(nr))
    index = QuadricIndex([spheres, cones, rings])
    o, d = rays_toward(rng, np.zeros(3), 10, n=120, distance=25)
    o[:20] = rng.uniform(-10, 10, (20, 3))      # some start in the middle of the crowd
    got = index.nearest(o, d, np.full(len(o), FTINY), np.full(len(o), np.inf))
    for k in range(len(o)):
        cands = [(ref_sphere(o[k], d[k], spheres.center[i], spheres.radius[i]), 0, i)
                 for i in range(ns)]
        cands += [(ref_cone(o[k], d[k], p0[i], p1[i], r0[i], r1[i]), 1, i) for i in range(nc)]
        cands += [(ref_ring(o[k], d[k], rings.center[i], rings.normal[i], rings.r0[i],
                            rings.r1[i]), 2, i) for i in range(nr)]
        if any(m for (_, m), _, _ in cands):
            continue
        (t_ref, _), fam, row = min(cands, key=lambda c: c[0][0])
        if math.isinf(t_ref):
            assert got.family[k] == -1
        else:
            assert (got.family[k], got.row[k]) == (fam, row)
            assert got.t[k] == pytest.approx(t_ref, rel=1e-9)


def test_bvh_visits_few_boxes_per_ray():
    """400 primitives must not cost 400 tests per ray: count the leaf tests."""
    rng = np.random.default_rng(1)
    n = 400
    spheres = Spheres.from_arrays(rng.uniform(-50, 50, (n, 3)), np.full(n, 0.5),
                                  np.zeros(n, bool), np.arange(n))
    calls = []
    original = Spheres.intersect

    def counting(self, rows, *args):
        calls.append(len(rows))
        return original(self, rows, *args)

    Spheres.intersect = counting
    try:
        o, d = rays_toward(rng, np.zeros(3), 50, n=2000, distance=100)
        QuadricIndex([spheres]).nearest(o, d, np.full(len(o), FTINY), np.full(len(o), np.inf))
    finally:
        Spheres.intersect = original
    assert sum(calls) / len(o) < 40     # brute force would be 400


# ---- argument rules (Radiance's getcone / o_sphere) ----------------------------------------
def prim(kind, *reals, name="x"):
    return Primitive("m", kind, name, (), (), tuple(float(r) for r in reals), "t.rad", 3)


def test_negative_radius_swaps_sphere_and_bubble():
    s = Spheres.from_primitives([prim("sphere", 0, 0, 0, -2), prim("bubble", 0, 0, 0, -1)],
                                [0, 1])
    assert list(s.radius) == [2, 1] and list(s.inward) == [True, False]


def test_zero_sphere_radius_is_an_error_with_location():
    with pytest.raises(SceneError, match=r"t\.rad:3: .*zero radius"):
        Spheres.from_primitives([prim("sphere", 0, 0, 0, 0)], [0])


def test_cone_rules():
    c = Cones.from_primitives([prim("cone", 0, 0, 0, 0, 0, 2, 1, 0.5),     # stored small end first
                               prim("cone", 0, 0, 0, 0, 0, 1, -1, -2),    # negative: a cup
                               prim("tube", 0, 0, 0, 1, 0, 0, -1),        # negative: a cylinder
                               prim("cone", 0, 0, 0, 0, 0, 1, 1, -1),     # illegal: dropped
                               prim("cylinder", 0, 0, 0, 0, 0, 0, 1)],    # no axis: dropped
                              [0, 1, 2, 3, 4])
    assert list(c.surface) == [0, 1, 2]
    assert np.allclose(c.p0[0], [0, 0, 2]) and c.r0[0] == 0.5 and c.r1[0] == 1
    assert list(c.inward) == [False, True, False]
    with pytest.raises(SceneError, match="bad # arguments"):
        Cones.from_primitives([prim("cylinder", 0, 0, 0, 0, 0, 1)], [0])


def test_ring_rules():
    r = Rings.from_primitives([prim("ring", 0, 0, 0, 0, 0, 2, 3, 1),
                               prim("ring", 0, 0, 0, 0, 0, 1, 1, 1)], [0, 1])
    assert list(r.surface) == [0] and r.r0[0] == 1 and r.r1[0] == 3
    assert np.allclose(r.normal[0], [0, 0, 1])


# ---- the compiled (numba) traversal against the numpy reference ----------------------------
def random_crowd(rng, ns=40, nc=30, nr=10):
    spheres = Spheres.from_arrays(rng.uniform(-10, 10, (ns, 3)), rng.uniform(0.2, 1.5, ns),
                                  rng.random(ns) < 0.3, np.arange(ns))
    p0 = rng.uniform(-10, 10, (nc, 3))
    r0 = rng.uniform(0, 1, nc)
    r1 = np.where(rng.random(nc) < 0.5, r0, rng.uniform(0.1, 1.5, nc))
    cones = Cones.from_arrays(p0, p0 + rng.uniform(-3, 3, (nc, 3)), r0, r1, rng.random(nc) < 0.3,
                              np.arange(nc))
    rings = Rings.from_arrays(rng.uniform(-10, 10, (nr, 3)), rng.normal(size=(nr, 3)),
                              rng.uniform(0, 0.5, nr), rng.uniform(0.6, 2, nr), np.arange(nr))
    return spheres, cones, rings


@settings(max_examples=25, deadline=None)
@given(s=seed, ns=st.integers(0, 60), nc=st.integers(0, 60), nr=st.integers(0, 20))
def test_compiled_traversal_is_identical_to_numpy(s, ns, nc, nr):
    rng = np.random.default_rng(s)
    index = QuadricIndex(random_crowd(rng, ns, nc, nr))
    o, d = rays_toward(rng, np.zeros(3), 10, n=400, distance=25)
    o[:100] = rng.uniform(-10, 10, (100, 3))
    d[:10] = [0, 0, 1.0]                         # axis-parallel: infinite slab inverses
    d[10:20] = [-0.0, -1.0, -0.0]               # ... of both signs (1/-0 is -inf)
    tmin = np.full(len(o), FTINY)
    tmax = np.where(rng.random(len(o)) < 0.3, rng.uniform(0, 30, len(o)), np.inf)
    ref = index.nearest(o, d, tmin, tmax)
    got = index.nearest_compiled(o, d, tmin, tmax)
    assert np.array_equal(ref.t, got.t)
    assert np.array_equal(ref.family, got.family) and np.array_equal(ref.row, got.row)
    # any-hit: hit exactly where the nearest query hits, on a genuine hit in range
    anyhit = index.nearest_compiled(o, d, tmin, tmax, any_hit=True)
    assert np.array_equal(anyhit.family >= 0, ref.family >= 0)
    hit = np.flatnonzero(anyhit.family >= 0)
    assert np.all((anyhit.t[hit] >= ref.t[hit]) & (anyhit.t[hit] <= tmax[hit]))
    for k in hit:
        table = index.families[anyhit.family[k]]
        again = table.intersect(anyhit.row[k:k + 1], o[k:k + 1], d[k:k + 1], tmin[k:k + 1],
                                anyhit.t[k:k + 1])
        assert again[0] == anyhit.t[k]


def test_compiled_traversal_of_an_empty_index():
    index = QuadricIndex([Spheres.empty(), Cones.empty(), Rings.empty()])
    got = index.nearest_compiled(np.zeros((3, 3)), np.eye(3), FTINY, np.inf)
    assert np.all(np.isinf(got.t)) and np.all(got.family == -1) and np.all(got.row == -1)


def test_coincident_surfaces_go_to_the_first_listed_in_both_traversals():
    """Every primitive twice (same arguments): a tie at exactly the same t, in any visiting
    order, goes to the first copy."""
    rng = np.random.default_rng(11)
    doubled = []
    for table in random_crowd(rng, 30, 30, 10):
        rows = np.tile(np.arange(len(table)), 2)
        fields = {name: getattr(table, name)[rows] for name in table.__dataclass_fields__}
        doubled.append(type(table)(**fields))
    index = QuadricIndex(doubled)
    o, d = rays_toward(rng, np.zeros(3), 10, n=3000, distance=25)
    tmin, tmax = np.full(len(o), FTINY), np.full(len(o), np.inf)
    ref = index.nearest(o, d, tmin, tmax)
    got = index.nearest_compiled(o, d, tmin, tmax)
    hit = ref.family >= 0
    assert hit.sum() > 500
    assert np.all(ref.row[hit] < 30 - 20 * (ref.family[hit] == 2))   # the first copies
    assert np.array_equal(ref.family, got.family) and np.array_equal(ref.row, got.row)
    assert np.array_equal(ref.t, got.t)
