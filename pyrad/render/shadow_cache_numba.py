"""Compiled (numba) ray tests against one given surface per ray, for the shadow cache.

ShadowCache checks every sample of a source in one part against its cell's cached blocker
(and, for a local source, the source itself): one ray, one object. The numpy version of these
tests (ObjectTests.intersect_numpy) grouped the rays by kind and expanded each polygon's
triangles per ray, which cost more per sample than the shadow rays the cache saves. Here each
ray is one loop iteration: the quadrics through quadric_numba's scalar twins (the same
arithmetic as the numpy tables), polygons through the same Moeller-Trumbore test over the
polygon's triangles as the numpy version, operation for operation (dot products as
(x + y) + z), so both give the same distances.

Importing this module imports numba; each kernel compiles on its first call (cache=True).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pyrad.geometry.quadric_numba import JIT, cone_t, ring_t, sphere_t

FTINY = 1e-6
SPHERE, CONE, RING, POLYGON = 0, 1, 2, 3


@njit(**JIT)
def _polygon_t(tri_v, tri_n, start, count, o0, o1, o2, d0, d1, d2, tmax):
    """Nearest t in (FTINY, tmax) of the ray with the polygon's triangles; inf on a miss."""
    best = np.inf
    for k in range(start, start + count):
        v00, v01, v02 = tri_v[k, 0, 0], tri_v[k, 0, 1], tri_v[k, 0, 2]
        e10, e11, e12 = tri_v[k, 1, 0] - v00, tri_v[k, 1, 1] - v01, tri_v[k, 1, 2] - v02
        e20, e21, e22 = tri_v[k, 2, 0] - v00, tri_v[k, 2, 1] - v01, tri_v[k, 2, 2] - v02
        # p = d x e2
        p0 = d1 * e22 - d2 * e21
        p1 = d2 * e20 - d0 * e22
        p2 = d0 * e21 - d1 * e20
        det = e10 * p0 + e11 * p1 + e12 * p2
        if det == 0.0:
            continue
        facing = abs(d0 * tri_n[k, 0] + d1 * tri_n[k, 1] + d2 * tri_n[k, 2]) > FTINY
        if not facing:
            continue
        inv = 1.0 / det
        s0, s1, s2 = o0 - v00, o1 - v01, o2 - v02
        u = (s0 * p0 + s1 * p1 + s2 * p2) * inv
        # q = s x e1
        q0 = s1 * e12 - s2 * e11
        q1 = s2 * e10 - s0 * e12
        q2 = s0 * e11 - s1 * e10
        w = (d0 * q0 + d1 * q1 + d2 * q2) * inv
        tt = (e20 * q0 + e21 * q1 + e22 * q2) * inv
        if u >= 0 and w >= 0 and u + w <= 1 and tt > FTINY and tt < tmax and tt < best:
            best = tt
    return best


@njit(**JIT)
def object_t(surface, family, qrow, qdata, tri_start, tri_count, tri_v, tri_n,
             origins, dirs, tmax, out):
    """out[i]: distance t in (FTINY, tmax[i]) of ray i to surface[i]; inf where it misses or
    the surface has no test (family -1)."""
    for i in range(len(surface)):
        out[i] = _one_t(surface[i], family, qrow, qdata, tri_start, tri_count, tri_v, tri_n,
                        origins[i, 0], origins[i, 1], origins[i, 2],
                        dirs[i, 0], dirs[i, 1], dirs[i, 2], tmax[i])


@njit(**JIT)
def blocked_rays(obs, source_surface, local, family, qrow, qdata, tri_start, tri_count,
                 tri_v, tri_n, origins, dirs, out):
    """srcblocked for each ray: whether it meets obs[i] (>= 0), and, where local[i], does
    not meet its source (source_surface[i]) before it."""
    for i in range(len(obs)):
        out[i] = False
        s = obs[i]
        if s < 0:
            continue
        o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
        d0, d1, d2 = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        t = _one_t(s, family, qrow, qdata, tri_start, tri_count, tri_v, tri_n,
                   o0, o1, o2, d0, d1, d2, np.inf)
        if not math.isfinite(t):
            continue
        if local[i]:
            ts = _one_t(source_surface[i], family, qrow, qdata, tri_start, tri_count, tri_v,
                        tri_n, o0, o1, o2, d0, d1, d2, t)
            out[i] = not math.isfinite(ts)
        else:
            out[i] = True


@njit(inline="always", **JIT)
def _one_t(s, family, qrow, qdata, tri_start, tri_count, tri_v, tri_n,
           o0, o1, o2, d0, d1, d2, tmax):
    f = family[s]
    t = np.inf
    if f == SPHERE:
        t = sphere_t(qdata, qrow[s], o0, o1, o2, d0, d1, d2, FTINY, np.inf)
    elif f == CONE:
        t = cone_t(qdata, qrow[s], o0, o1, o2, d0, d1, d2, FTINY, np.inf)
    elif f == RING:
        t = ring_t(qdata, qrow[s], o0, o1, o2, d0, d1, d2, FTINY, np.inf)
    elif f == POLYGON:
        t = _polygon_t(tri_v, tri_n, tri_start[s], tri_count[s], o0, o1, o2, d0, d1, d2, tmax)
    return t if t < tmax else np.inf


@njit(**JIT)
def distant_cells(src, origin, d_ax, d_o, d_e, sloc, s2, out):
    """ShadowCache._distant_cells for each ray (its source's local cell, -1: none), with the
    same arithmetic in the same order (Radiance's srcobstructp for SDISTANT)."""
    for i in range(len(src)):
        k = src[i]
        ax = d_ax[k]
        ax1 = (ax + 1) % 3
        ax2 = (ax + 2) % 3
        t = (d_o[k, ax] - origin[i, ax]) / sloc[k, ax]
        x1 = s2 * d_e[k, 0] * (origin[i, ax1] + t * sloc[k, ax1] - d_o[k, ax1])
        x2 = s2 * d_e[k, 1] * (origin[i, ax2] + t * sloc[k, ax2] - d_o[k, ax2])
        c1 = np.trunc(x1)                   # staying a float (inf, nan: no cell)
        c2 = np.trunc(x2)
        ondx = s2 * c1 + c2
        if t > FTINY and ondx >= 0 and ondx < s2 * s2:
            out[i] = np.int64(ondx)
        else:
            out[i] = -1


@njit(inline="always", **JIT)
def _distant_cell(k, o0, o1, o2, d_ax, d_o, d_e, sloc, s2):
    """distant_cells for one ray of source k (-1: none)."""
    ax = d_ax[k]
    if ax == 0:
        oa, ob, oc, ax1, ax2 = o0, o1, o2, 1, 2
    elif ax == 1:
        oa, ob, oc, ax1, ax2 = o1, o2, o0, 2, 0
    else:
        oa, ob, oc, ax1, ax2 = o2, o0, o1, 0, 1
    t = (d_o[k, ax] - oa) / sloc[k, ax]
    x1 = s2 * d_e[k, 0] * (ob + t * sloc[k, ax1] - d_o[k, ax1])
    x2 = s2 * d_e[k, 1] * (oc + t * sloc[k, ax2] - d_o[k, ax2])
    ondx = s2 * np.trunc(x1) + np.trunc(x2)
    if t > FTINY and ondx >= 0 and ondx < s2 * s2:
        return np.int64(ondx)
    return -1


@njit(**JIT)
def blocked_distant(src, origins, dirs, d_ax, d_o, d_e, sloc, s2, offset, obs,
                    family, qrow, qdata, tri_start, tri_count, tri_v, tri_n, out):
    """srcblocked for rays of distant sources, in one pass: each ray's cell, its cached
    blocker (obs, -1: none) and the ray's test against it."""
    for i in range(len(src)):
        out[i] = False
        k = src[i]
        o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
        cell = _distant_cell(k, o0, o1, o2, d_ax, d_o, d_e, sloc, s2)
        if cell < 0:
            continue
        s = obs[offset[k] + cell]
        if s < 0:
            continue
        t = _one_t(s, family, qrow, qdata, tri_start, tri_count, tri_v, tri_n,
                   o0, o1, o2, dirs[i, 0], dirs[i, 1], dirs[i, 2], np.inf)
        out[i] = math.isfinite(t)


@njit(**JIT)
def record_distant(src, origins, d_ax, d_o, d_e, sloc, s2, offset, surface, obs):
    """srcblocker for misses of distant sources, in order: each ray's first-hit surface goes
    to its cell (the last of a cell wins)."""
    for i in range(len(src)):
        k = src[i]
        cell = _distant_cell(k, origins[i, 0], origins[i, 1], origins[i, 2], d_ax, d_o, d_e,
                             sloc, s2)
        if cell >= 0:
            obs[offset[k] + cell] = surface[i]
