"""Compiled (numba) searches of pyrad.probes.path: the point of a polyline closest to each
point (nearest) and to each line (projection), over blocks of segments bounded by capsules.

Per row, the blocks are visited in order of their lower bound (the distance to the block's
capsule) until the next bound exceeds the best distance found. Equal distances are decided the
same way whatever the order: by |s| (projection: the crossing nearer the line's origin), then
by the lower segment. tests/test_probe_sequence.py compares both with brute-force searches
over densely sampled paths (numpy).

Imported on first use; compiled on first call (cached on disk).
"""

from __future__ import annotations

import numpy as np
from numba import njit

JIT = dict(cache=True, nogil=True)
TIE = 1e-12           # relative difference of squared distances taken as equal
PARALLEL = 1e-12      # |segment across the line|^2 below this x |segment|^2: parallel


@njit(**JIT)
def _better(d2, s, segment, best_d2, best_s, best_segment):
    if best_d2 == np.inf:
        return True
    scale = max(d2, best_d2, 1e-300)
    if d2 < best_d2 - TIE * scale:
        return True
    if d2 > best_d2 + TIE * scale:
        return False
    if abs(s) != abs(best_s):
        return abs(s) < abs(best_s)
    return segment < best_segment


@njit(**JIT)
def _point_on_segment(p0, p1, p2, a, b):
    """t in [0, 1] of the point of segment (a, b) nearest (p0, p1, p2); its squared distance."""
    u0, u1, u2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    w0, w1, w2 = p0 - a[0], p1 - a[1], p2 - a[2]
    uu = u0 * u0 + u1 * u1 + u2 * u2
    t = 0.0
    if uu > 0.0:
        t = min(max((w0 * u0 + w1 * u1 + w2 * u2) / uu, 0.0), 1.0)
    r0, r1, r2 = w0 - t * u0, w1 - t * u1, w2 - t * u2
    return t, r0 * r0 + r1 * r1 + r2 * r2


@njit(**JIT)
def _line_and_segment(p, d, a, b):
    """(t, squared distance, s) of the closest pair between line p + s d and segment a..b."""
    u0, u1, u2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    w0, w1, w2 = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    ud = u0 * d[0] + u1 * d[1] + u2 * d[2]
    wd = w0 * d[0] + w1 * d[1] + w2 * d[2]
    a0, a1, a2 = w0 - wd * d[0], w1 - wd * d[1], w2 - wd * d[2]
    b0, b1, b2 = u0 - ud * d[0], u1 - ud * d[1], u2 - ud * d[2]
    bb = b0 * b0 + b1 * b1 + b2 * b2
    uu = u0 * u0 + u1 * u1 + u2 * u2
    if uu == 0.0:
        t = 0.0
    elif bb <= PARALLEL * uu:
        t = min(max((w0 * u0 + w1 * u1 + w2 * u2) / uu, 0.0), 1.0)
    else:
        t = min(max((a0 * b0 + a1 * b1 + a2 * b2) / bb, 0.0), 1.0)
    r0, r1, r2 = a0 - t * b0, a1 - t * b1, a2 - t * b2
    return t, r0 * r0 + r1 * r1 + r2 * r2, t * ud - wd


@njit(**JIT)
def _next_block(bound, visited):
    pick, least = -1, np.inf
    for k in range(bound.shape[0]):
        if not visited[k] and bound[k] < least:
            pick, least = k, bound[k]
    return pick


@njit(**JIT)
def nearest(vertices, start, end, radius, block, points):
    n, segments = points.shape[0], vertices.shape[0] - 1
    out_segment = np.zeros(n, np.int64)
    out_t = np.zeros(n)
    bound = np.empty(start.shape[0])
    visited = np.zeros(start.shape[0], np.bool_)
    for k in range(n):
        p0, p1, p2 = points[k, 0], points[k, 1], points[k, 2]
        for j in range(start.shape[0]):
            _, d2 = _point_on_segment(p0, p1, p2, start[j], end[j])
            gap = max(np.sqrt(d2) - radius[j], 0.0)
            bound[j] = gap * gap
            visited[j] = False
        best_d2, best_segment, best_t = np.inf, 0, 0.0
        while True:
            j = _next_block(bound, visited)
            if j < 0 or bound[j] > best_d2 * (1.0 + 1e-9):
                break
            visited[j] = True
            for s in range(j * block, min((j + 1) * block, segments)):
                t, d2 = _point_on_segment(p0, p1, p2, vertices[s], vertices[s + 1])
                if _better(d2, 0.0, s, best_d2, 0.0, best_segment):
                    best_d2, best_segment, best_t = d2, s, t
        out_segment[k], out_t[k] = best_segment, best_t
    return out_segment, out_t


@njit(**JIT)
def projection(vertices, start, end, radius, block, origins, directions):
    n, segments = origins.shape[0], vertices.shape[0] - 1
    out_segment = np.zeros(n, np.int64)
    out_t = np.zeros(n)
    bound = np.empty(start.shape[0])
    visited = np.zeros(start.shape[0], np.bool_)
    for k in range(n):
        p, d = origins[k], directions[k]
        for j in range(start.shape[0]):
            _, d2, _ = _line_and_segment(p, d, start[j], end[j])
            gap = max(np.sqrt(d2) - radius[j], 0.0)
            bound[j] = gap * gap
            visited[j] = False
        best_d2, best_s, best_segment, best_t = np.inf, np.inf, 0, 0.0
        while True:
            j = _next_block(bound, visited)
            if j < 0 or bound[j] > best_d2 * (1.0 + 1e-9):
                break
            visited[j] = True
            for s in range(j * block, min((j + 1) * block, segments)):
                t, d2, along = _line_and_segment(p, d, vertices[s], vertices[s + 1])
                if _better(d2, along, s, best_d2, best_s, best_segment):
                    best_d2, best_s, best_segment, best_t = d2, along, s, t
        out_segment[k], out_t[k] = best_segment, best_t
    return out_segment, out_t
