"""Polygons to triangles, the way Radiance's polygons cover the plane.

Radiance keeps a polygon as its vertex list and tests a hit point against it by counting edge
crossings (src/common/face.c inface), so a polygon may be concave, and a hole is made by a seam:
the outline runs in to the hole along an edge, around the hole the other way, and back out along
the same (coincident) edge. pyrad traces triangles, so each polygon becomes n-2 triangles that
cover exactly the same region:

* triangles and convex polygons are fanned from vertex 0 (vectorized over all polygons with the
  same vertex count: the usual case, box faces from genbox, is handled without a Python loop);
* quadrilaterals are always done vectorized: a simple quad has at most one reflex vertex and the
  diagonal from it splits the quad into two triangles inside it;
* other concave polygons (and polygons with seams) go through ear clipping, one by one.

Vertex lists are projected onto the plane of the polygon's largest normal component (as face.c
does for its inside test) and handled in 2-D; the triangles reuse the original 3-D vertices.
Every function returns vertex indices local to each polygon, ordered counter-clockwise as seen
from the front (into the polygon's normal), like the polygon itself.
"""

from __future__ import annotations

import numpy as np

# Largest |normal| component of each polygon picks the projection that drops it.
_DROP_TO_KEEP = np.array([[1, 2], [2, 0], [0, 1]])


def polygon_area_vectors(verts: np.ndarray) -> np.ndarray:
    """Area vectors (normal * area, the Newell sum) of polygons ``verts`` (P, n, 3)."""
    nxt = np.roll(verts, -1, axis=1)
    return 0.5 * np.cross(verts, nxt).sum(axis=1)


def project_2d(verts: np.ndarray, area_vectors: np.ndarray) -> np.ndarray:
    """(P, n, 2) coordinates in the plane that keeps the polygons counter-clockwise."""
    axis = np.abs(area_vectors).argmax(axis=1)
    keep = _DROP_TO_KEEP[axis]                                  # (P, 2)
    xy = np.take_along_axis(verts, keep[:, None, :].repeat(verts.shape[1], axis=1), axis=2)
    # Seen along the dropped axis, the polygon turns counter-clockwise when that normal
    # component is positive; flip the second coordinate otherwise.
    sign = np.sign(np.take_along_axis(area_vectors, axis[:, None], axis=1))[:, 0]
    xy[:, :, 1] *= np.where(sign < 0, -1.0, 1.0)[:, None]
    return xy


def _turns(xy: np.ndarray) -> np.ndarray:
    """z of cross(prev->v, v->next) at every vertex of (P, n, 2) polygons."""
    prev = np.roll(xy, 1, axis=1)
    nxt = np.roll(xy, -1, axis=1)
    a = xy - prev
    b = nxt - xy
    return a[..., 0] * b[..., 1] - a[..., 1] * b[...,0]


def fan(n: int) -> np.ndarray:
    """(n-2, 3) local indices of the fan from vertex 0."""
    k = np.arange(1, n - 1)
    return np.stack([np.zeros_like(k), k, k + 1], axis=1)


def triangulate_quads(xy: np.ndarray) -> np.ndarray:
    """(P, 2, 3) local triangles of quads (P, 4, 2): split along the diagonal through the
    reflex vertex, if there is one (a simple quad has at most one)."""
    turns = _turns(xy)
    odd_reflex = (turns[:, 1] < 0) | (turns[:, 3] < 0)
    by_02 = np.array([[0, 1, 2], [0, 2, 3]])
    by_13 = np.array([[1, 2, 3], [1, 3, 0]])
    return np.where(odd_reflex[:, None, None], by_13, by_02)


def convex_mask(xy: np.ndarray) -> np.ndarray:
    """Which polygons of (P, n, 2) are convex (no right turn beyond rounding)."""
    turns = _turns(xy)
    scale = np.abs(turns).max(axis=1, keepdims=True)
    return (turns >= -1e-12 * scale).all(axis=1)


def triangulate_group(verts: np.ndarray, area_vectors: np.ndarray) -> np.ndarray:
    """(P, n-2, 3) local triangle indices for P polygons with n vertices each."""
    count, n = verts.shape[:2]
    if n == 3:
        return np.broadcast_to(fan(3), (count, 1, 3)).copy()
    xy = project_2d(verts, area_vectors)
    if n == 4:
        return triangulate_quads(xy)
    result = np.broadcast_to(fan(n), (count, n - 2, 3)).copy()
    for p in np.flatnonzero(~convex_mask(xy)):
        result[p] = ear_clip(xy[p])
    return result


def ear_clip(xy: np.ndarray) -> np.ndarray:
    """(n-2, 3) triangles of one counter-clockwise simple (or seamed) polygon ``xy`` (n, 2).

    An ear is a convex vertex whose triangle with its two neighbours holds no other remaining
    vertex (vertices that coincide with the triangle's corners, as seam vertices do, do not
    count). Degenerate vertices (no turn) are cut off as zero-area triangles, so the triangle
    count is always n-2 and the areas always sum to the polygon's."""
    n = len(xy)
    remaining = list(range(n))
    triangles: list[tuple[int, int, int]] = []
    extent = float(np.ptp(xy, axis=0).max()) or 1.0
    tiny = 1e-12 * extent * extent
    start = 0
    while len(remaining) > 3:
        ear = _find_ear(xy, remaining, start, tiny)
        m = len(remaining)
        a, b, c = remaining[(ear - 1) % m], remaining[ear], remaining[(ear + 1) % m]
        triangles.append((a, b, c))
        del remaining[ear]
        start = (ear - 1) % len(remaining)
    triangles.append(tuple(remaining))
    return np.array(triangles, dtype=np.int64)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - \
        (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _find_ear(xy: np.ndarray, remaining: list[int], start: int, tiny: float) -> int:
    """Position in ``remaining`` of the vertex to cut next."""
    pts = xy[remaining]
    m = len(remaining)
    prev = np.roll(pts, 1, axis=0)
    nxt = np.roll(pts, -1, axis=0)
    turn = _cross(prev, pts, nxt)
    flat = np.flatnonzero(np.abs(turn) <= tiny)
    if len(flat):
        return int(flat[0])               # zero-area corner: cutting it changes nothing
    order = [(start + k) % m for k in range(m)]
    for k in order:
        if turn[k] <= 0:
            continue                      # reflex corner
        if not _holds_vertex(pts[k - 1], pts[k], pts[(k + 1) % m], pts):
            return k
    # Rounding left no clean ear (nearly degenerate input): cut the sharpest convex corner.
    return int(np.argmax(turn))


def _holds_vertex(a: np.ndarray, b: np.ndarray, c: np.ndarray, pts: np.ndarray) -> bool:
    """Does the counter-clockwise triangle abc hold (inside or on its boundary) a point of
    ``pts`` other than points equal to a, b or c?"""
    inside = (_cross(a, b, pts) >= 0) & (_cross(b, c, pts) >= 0) & (_cross(c, a, pts) >= 0)
    corner = (pts == a).all(axis=1) | (pts == b).all(axis=1) | (pts == c).all(axis=1)
    return bool((inside & ~corner).any())
