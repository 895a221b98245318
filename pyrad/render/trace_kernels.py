"""Compiled (numba) kernels of the Tracer's per-chunk work, around the Embree call.

Tracer's numpy methods are the reference; these repeat their arithmetic in the same order
(dot products as (x + y) + z), so both backends give bit-identical Hits (tests/test_trace.py).
Per chunk of rays the compiled path is: ``embree_rays`` (the float32 rays handed to Embree),
Embree itself, ``exact_triangles`` (float64 re-intersection of Embree's candidate), then
``finish_nearest`` or ``finish_occluded``, which traverse the quadric BVH with the triangle's
distance as the limit and write the results straight into the output arrays: no temporary
arrays per stage, and no GIL held (nogil), so the Tracer's threads run side by side.

Nothing compiles at import; each kernel compiles on first call (cached on disk, cache=True).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pyrad.geometry.quadratic import FTINY
from pyrad.geometry.quadric_numba import JIT, quadric_normal, traverse_rays

MISS, TRIANGLE, SPHERE = -1, 0, 1   # as pyrad.render.trace; quadric family k is kind SPHERE + k
EMBREE_FAR = float(np.float32(3e38))


@njit(**JIT)
def embree_rays(origins, dirs, push, tmax):
    """Float32 start points (origin + push dir), directions and far distances for Embree."""
    n = origins.shape[0]
    start = np.empty((n, 3), np.float32)
    dir32 = np.empty((n, 3), np.float32)
    far = np.empty(n, np.float32)
    for i in range(n):
        p = push[i]
        for k in range(3):
            start[i, k] = origins[i, k] + p * dirs[i, k]
            dir32[i, k] = dirs[i, k]
        f = min((tmax[i] - p) * (1 + 1e-6), EMBREE_FAR)
        far[i] = max(np.float32(f), np.float32(0))
    return start, dir32, far


@njit(**JIT)
def exact_triangles(prim, origins, dirs, tmax, tri_normal, tri_offset):
    """Float64 distance to Embree's candidate triangle of each ray.

    Returns (t, tri, retry): t and index where the exact distance is in (FTINY, tmax] (inf
    and -1 elsewhere), retry where Embree re-found the surface the ray starts on."""
    n = origins.shape[0]
    t_out = np.full(n, np.inf)
    tri_out = np.full(n, -1, np.int64)
    retry = np.zeros(n, np.bool_)
    for i in range(n):
        k = prim[i]
        if k < 0:
            continue
        n0, n1, n2 = tri_normal[k, 0], tri_normal[k, 1], tri_normal[k, 2]
        t = ((tri_offset[k] - (n0 * origins[i, 0] + n1 * origins[i, 1] + n2 * origins[i, 2]))
             / (n0 * dirs[i, 0] + n1 * dirs[i, 1] + n2 * dirs[i, 2]))
        if t > FTINY and t <= tmax[i]:
            t_out[i], tri_out[i] = t, k
        elif not t > tmax[i]:
            retry[i] = True
    return t_out, tri_out, retry


@njit(**JIT)
def _barycentric(vertices, indices, k, p0, p1, p2, uv):
    """(u, v) of the point in triangle k, as trace._barycentric (NaN -> 0, inf -> max)."""
    a, b, c = indices[k, 0], indices[k, 1], indices[k, 2]
    v0 = (np.float64(vertices[a, 0]), np.float64(vertices[a, 1]), np.float64(vertices[a, 2]))
    e10 = np.float64(vertices[b, 0]) - v0[0]
    e11 = np.float64(vertices[b, 1]) - v0[1]
    e12 = np.float64(vertices[b, 2]) - v0[2]
    e20 = np.float64(vertices[c, 0]) - v0[0]
    e21 = np.float64(vertices[c, 1]) - v0[1]
    e22 = np.float64(vertices[c, 2]) - v0[2]
    w0, w1, w2 = p0 - v0[0], p1 - v0[1], p2 - v0[2]
    d11 = e10 * e10 + e11 * e11 + e12 * e12
    d12 = e10 * e20 + e11 * e21 + e12 * e22
    d22 = e20 * e20 + e21 * e21 + e22 * e22
    x1 = w0 * e10 + w1 * e11 + w2 * e12
    x2 = w0 * e20 + w1 * e21 + w2 * e22
    det = d11 * d22 - d12 * d12
    uv[0] = np.nan_to_num((d22 * x1 - d12 * x2) / det)
    uv[1] = np.nan_to_num((d11 * x2 - d12 * x1) / det)


@njit(**JIT)
def finish_nearest(origins, dirs, tmax, t_tri, tri, tree, triangles,
                   kind, primitive, surface, t_out, point, normal, uv):
    """Nearest hit of each ray: the quadric BVH limited to just before the triangle's t (ties
    go to the triangle), then point, normal, surface and (u, v), into the output arrays.
    tree: QuadricIndex.kernel_arguments(); triangles: Tracer._triangle_arguments()."""
    data, family, row, inward, quadric_surface = tree[5], tree[6], tree[7], tree[8], tree[9]
    vertices, indices, report_normal, triangle_surface = triangles
    n = origins.shape[0]
    limit = np.empty(n)
    for i in range(n):
        limit[i] = np.nextafter(t_tri[i], -np.inf) if np.isfinite(t_tri[i]) else tmax[i]
    tq = np.empty(n)
    j_of = np.empty(n, np.int64)
    traverse_rays(tree, origins, dirs, np.full(n, FTINY), limit, False, tq, j_of)
    for i in range(n):
        o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
        d0, d1, d2 = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        j, k = j_of[i], tri[i]
        t = tq[i] if j >= 0 else t_tri[i]
        t_out[i] = t
        step = t if np.isfinite(t) else 0.0
        p0, p1, p2 = o0 + step * d0, o1 + step * d1, o2 + step * d2
        point[i, 0], point[i, 1], point[i, 2] = p0, p1, p2
        uv[i, 0], uv[i, 1] = 0.0, 0.0
        if j >= 0:
            kind[i], primitive[i], surface[i] = SPHERE + family[j], row[j], quadric_surface[j]
            quadric_normal(family[j], data[j], inward[j], p0, p1, p2, normal[i])
        elif k >= 0:
            kind[i], primitive[i], surface[i] = TRIANGLE, k, triangle_surface[k]
            normal[i, 0], normal[i, 1], normal[i, 2] = (report_normal[k, 0], report_normal[k, 1],
                                                        report_normal[k, 2])
            _barycentric(vertices, indices, k, p0, p1, p2, uv[i])
        else:
            kind[i], primitive[i], surface[i] = MISS, -1, -1
            normal[i, 0], normal[i, 1], normal[i, 2] = 0.0, 0.0, 0.0


@njit(**JIT)
def finish_occluded(origins, dirs, tmax, t_tri, tree, result):
    """True where a triangle (t_tri) or any quadric lies at FTINY < t < tmax."""
    n = origins.shape[0]
    limit = np.empty(n)
    for i in range(n):         # a ray a triangle blocks is not traced (limit below FTINY)
        limit[i] = -np.inf if t_tri[i] < tmax[i] else np.nextafter(tmax[i], -np.inf)
    tq = np.empty(n)
    j_of = np.empty(n, np.int64)
    traverse_rays(tree, origins, dirs, np.full(n, FTINY), limit, True, tq, j_of)
    for i in range(n):
        result[i] = t_tri[i] < tmax[i] or j_of[i] >= 0
