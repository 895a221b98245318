"""Polygon triangulation: area preserved, triangles inside, convex, concave and seamed holes."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pyrad.geometry.triangulate import (ear_clip, polygon_area_vectors, triangulate_group,
                                        triangulate_quads)


def signed_areas(xy, tris):
    a, b, c = xy[tris[:, 0]], xy[tris[:, 1]], xy[tris[:, 2]]
    return 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


def shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def inside(point, xy):
    """Even-odd crossing test, as Radiance's inface() does."""
    x, y = point
    crossings = 0
    for (x0, y0), (x1, y1) in zip(xy, np.roll(xy, -1, axis=0)):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            crossings += 1
    return crossings % 2 == 1


def check_cover(xy, tris):
    assert tris.shape == (len(xy) - 2, 3)
    areas = signed_areas(xy, tris)
    assert (areas >= -1e-9 * abs(shoelace(xy))).all()          # all counter-clockwise
    assert math.isclose(areas.sum(), shoelace(xy), rel_tol=1e-9, abs_tol=1e-12)
    for tri, area in zip(tris, areas):
        if area > 1e-9 * abs(shoelace(xy)):
            assert inside(xy[tri].mean(axis=0), xy)


def test_l_shape():
    xy = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], float)
    check_cover(xy, ear_clip(xy))


def test_square_with_seamed_hole():
    outer = [(0, 0), (4, 0), (4, 4), (0, 4)]
    hole = [(1, 1), (1, 3), (3, 3), (3, 1)]                       # clockwise
    xy = np.array(outer + [(0, 0)] + hole + [(1, 1)], float)
    tris = ear_clip(xy)
    check_cover(xy, tris)
    assert math.isclose(signed_areas(xy, tris).sum(), 12.0)
    centroids = xy[tris].mean(axis=1)
    hole_hits = ((centroids > 1) & (centroids < 3)).all(axis=1)
    assert not hole_hits.any()                                    # nothing covers the hole


def test_concave_quads_split_at_reflex_vertex():
    # dart: vertex 3 is reflex; vertex 1 reflex in the second (rotated) copy
    dart = np.array([(0, 0), (2, 1), (0, 2), (0.5, 1)], float)
    rotated = np.roll(dart, 1, axis=0)
    for xy in (dart, rotated):
        tris = triangulate_quads(xy[None])[0]
        check_cover(xy, tris)


def test_group_of_3d_polygons_any_orientation():
    rng = np.random.default_rng(1)
    square = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], float)
    for _ in range(20):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        verts = (square @ q.T)[None]
        for poly in (verts, verts[:, ::-1]):
            av = polygon_area_vectors(poly)
            tris = triangulate_group(poly, av)[0]
            a, b, c = poly[0][tris[:, 0]], poly[0][tris[:, 1]], poly[0][tris[:, 2]]
            tri_av = 0.5 * np.cross(b - a, c - a)
            # same orientation as the polygon, and areas add up to 1
            assert (tri_av @ av[0] > 0).all()
            assert math.isclose(np.linalg.norm(tri_av, axis=1).sum(), 1.0)


@st.composite
def star_polygons(draw):
    """Random simple polygons: vertices at sorted angles around a centre, random radii."""
    n = draw(st.integers(3, 24))
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi, exclude_max=True), min_size=n,
                                  max_size=n, unique=True)))
    gaps = np.diff(angles + [angles[0] + 2 * math.pi])
    if gaps.min() < 1e-3 or gaps.max() >= math.pi - 1e-3:
        angles = list(np.linspace(0, 2 * math.pi, n, endpoint=False))
    radii = draw(st.lists(st.floats(0.05, 10), min_size=n, max_size=n))
    return np.array([(r * math.cos(a), r * math.sin(a)) for a, r in zip(angles, radii)])


@settings(max_examples=150, deadline=None)
@given(star_polygons())
def test_random_simple_polygons(xy):
    check_cover(xy, ear_clip(xy))


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.integers(0, 2))
def test_random_polygons_through_vectorized_group(xy, axis):
    """In 3-D on any axis plane, through triangulate_group (fan path or ear clipping)."""
    verts = np.insert(xy, axis, 0.0, axis=1)[None]
    av = polygon_area_vectors(verts)
    tris = triangulate_group(verts, av)[0]
    keep = [i for i in range(3) if i != axis]
    flat = verts[0][:, keep]
    if av[0][axis] * (1 if axis != 1 else -1) < 0:
        flat = flat[:, ::-1]                       # view it counter-clockwise
    check_cover(flat, tris)
