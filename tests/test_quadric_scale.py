"""Issue 12 item 14: the quadric tree of a scene with very many spheres.

The SAH build swept every split of every node in Python: 200k spheres took 24 s to build,
the issue's 1.86M spheres more than 300 s before rpict traced a ray (Radiance: 8.9 s).
Beyond SAH_BUILD_LIMIT quadrics the tree halves ranges of the centroids' Morton order a
level at a time. Measured (2 busy cores): 200k spheres, rpict -x 32 -y 32 22 s -> 2.4 s,
the same picture; 1.86M spheres 7.7 s (oconv 27 s); Radiance 6 on the same scene: oconv
12.7 s, rpict 3.0 s.
"""

from __future__ import annotations

import time

import numpy as np

from pyrad.geometry import quadric_bvh
from pyrad.geometry.quadric_bvh import QuadricIndex, _morton_build
from pyrad.geometry.sphere import Spheres

FTINY = 1e-6


def crowd(rng, n):
    return Spheres.from_arrays(rng.uniform(-100, 100, (n, 3)), rng.uniform(0.05, 0.5, n),
                               rng.random(n) < 0.1, np.arange(n))


def rays(rng, n):
    origins = rng.uniform(-120, 120, (n, 3))
    directions = rng.normal(size=(n, 3))
    return origins, directions / np.linalg.norm(directions, axis=1, keepdims=True)


def test_morton_tree_finds_the_same_hits_as_the_sah_tree(monkeypatch):
    rng = np.random.default_rng(7)
    spheres = crowd(rng, 3000)
    sah = QuadricIndex([spheres])
    monkeypatch.setattr(quadric_bvh, "SAH_BUILD_LIMIT", 100)
    morton = QuadricIndex([spheres])
    assert len(morton.node_lo) != len(sah.node_lo)          # really another tree
    o, d = rays(rng, 3000)
    tmin, tmax = np.full(len(o), FTINY), np.full(len(o), np.inf)
    for query in ("nearest", "nearest_compiled"):
        a = getattr(sah, query)(o, d, tmin, tmax)
        b = getattr(morton, query)(o, d, tmin, tmax)
        assert np.array_equal(a.t, b.t) and np.array_equal(a.row, b.row)
    assert (morton.node_count[morton.node_left >= 0] == 0).all()
    leaves = morton.node_count > 0
    assert morton.node_count[leaves].sum() == len(spheres)
    assert np.array_equal(np.sort(morton.order), np.arange(len(spheres)))


def test_morton_boxes_hold_their_primitives():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-10, 10, (500, 3))
    hi = lo + rng.uniform(0, 1, (500, 3))
    node_lo, node_hi, left, right, first, count, order, depth = _morton_build(lo, hi)
    for node in np.flatnonzero(count > 0):
        members = order[first[node]:first[node] + count[node]]
        assert (lo[members] >= node_lo[node]).all() and (hi[members] <= node_hi[node]).all()
    for node in np.flatnonzero(left >= 0):
        for child in (left[node], right[node]):
            assert (node_lo[child] >= node_lo[node]).all()
            assert (node_hi[child] <= node_hi[node]).all()
    assert depth <= int(np.ceil(np.log2(500 / quadric_bvh.LEAF_SIZE))) + 2


def test_infinite_boxes_build():
    lo = np.array([[-np.inf, 0, 0]] * 20 + [[0, 0, 0]] * 20)
    hi = np.array([[np.inf, 1, 1]] * 20 + [[1, 1, 1]] * 20)
    _morton_build(lo, hi)


def test_large_scene_builds_quickly():
    """200k spheres: 24 s with the SAH sweep per node; the Morton build takes ~1 s."""
    rng = np.random.default_rng(1)
    spheres = crowd(rng, 200_000)
    started = time.perf_counter()
    index = QuadricIndex([spheres])
    elapsed = time.perf_counter() - started
    assert elapsed < 10.0, f"{elapsed:.1f} s"
    o, d = rays(rng, 2000)
    hits = index.nearest_compiled(o, d, np.full(len(o), FTINY), np.full(len(o), np.inf))
    assert (hits.row >= 0).sum() > 0
