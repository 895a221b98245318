"""A bounding volume hierarchy over the exact quadrics (spheres, cones, rings), traversed for
whole batches of rays at once.

Testing every ray against every quadric costs rays x quadrics; genworm alone makes hundreds of
spheres and cones.  The hierarchy is built once (surface area heuristic splits of the box centroids,
a few primitives per leaf) and traversed breadth first over (ray, node) pairs: each round
tests all live pairs' boxes in one vectorized slab test, drops pairs whose box is missed or lies
beyond the ray's best hit so far, intersects the leaves' primitives family by family, and
replaces interior nodes by their two children.  The number of rounds is the tree depth; the work
per ray is the handful of boxes along its path, not the primitive count.

That numpy traversal is the reference.  ``nearest_compiled`` runs the same query through the
numba kernels of pyrad.geometry.quadric_numba (one ray at a time, depth first, GIL released),
which give bit-identical answers several times faster; numba is imported on its first call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEAF_SIZE = 4        # a node this small is always a leaf
MAX_LEAF_SIZE = 8    # ... and one larger never is
SAH_MAX_DEPTH = 48   # deeper nodes split at the median: the tree depth stays bounded
TRAVERSE_COST = 1.0  # surface area heuristic: a box test ...
INTERSECT_COST = 2.0  # ... against an exact quadric test (measured ratio, compiled kernels)
BOX_PAD = 1e-5   # relative padding: box tests run in float32, and must never lose a hit
# Beyond this many quadrics the tree is built from the Morton order of the centroids (a few
# numpy passes) instead of a SAH sweep per node (Python per node): 200k spheres took 24 s
# to build that way, 1.86M spheres over 300 s (issue 12). The nearest hit does not depend
# on the tree (ties go to the first primitive listed), only the time to find it.
SAH_BUILD_LIMIT = 50_000
# From this many quadrics the SAH tree is kept in pyrad's disk cache (pyrad.disk_cache): the
# tutorial's genworm (about 600 spheres and cones) takes 0.1 s to build, a millisecond to read.
CACHE_MIN_QUADRICS = 64


@dataclass(frozen=True)
class QuadricHits:
    t: np.ndarray        # (N,) float64, inf where nothing was hit
    family: np.ndarray   # (N,) int8 index into QuadricIndex.families, -1 for a miss
    row: np.ndarray      # (N,) int64 row within that family's table, -1 for a miss


class QuadricIndex:
    """Nearest-hit queries over several quadric tables (each with bounds/intersect/normals)."""

    def __init__(self, families):
        self.families = list(families)
        counts = [len(f) for f in self.families]
        self.prim_family = np.repeat(np.arange(len(counts), dtype=np.int8), counts)
        rows = [np.arange(c, dtype=np.int64) for c in counts]
        self.prim_row = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        boxes = [f.bounds() for f in self.families if len(f)]
        if boxes:
            lo = np.concatenate([b[0] for b in boxes])
            hi = np.concatenate([b[1] for b in boxes])
            pad = BOX_PAD * (np.abs(lo) + np.abs(hi) + (hi - lo)) + 1e-12
            lo, hi = lo - pad, hi + pad
        else:
            lo = hi = np.zeros((0, 3))
        self._build(lo, hi)

    def __len__(self) -> int:
        return len(self.prim_row)

    # ---- construction -------------------------------------------------------------------
    def _build(self, lo: np.ndarray, hi: np.ndarray) -> None:
        if len(lo) > SAH_BUILD_LIMIT:
            *tree, self.depth = _morton_build(lo, hi)
            self._store(*tree)
            return
        if len(lo) < CACHE_MIN_QUADRICS:
            *tree, self.depth = _sah_build(lo, hi)
        else:       # the same boxes give the same tree: built once, kept on disk
            from pyrad.disk_cache import NUMPY_ARRAYS, cached
            *tree, self.depth = cached(
                "quadric_bvh", ("geometry/quadric_bvh.py",),
                (np.ascontiguousarray(lo).tobytes(), np.ascontiguousarray(hi).tobytes()),
                lambda: _sah_build(lo, hi), lambda value: _valid_tree(value, len(lo)),
                NUMPY_ARRAYS)
        self._store(*tree)

    def _store(self, node_lo, node_hi, left, right, first, count, order) -> None:
        # Boxes are tested in float32 (half the memory traffic of the traversal's gathers);
        # the padding above dwarfs float32 rounding, so the test stays conservative.
        self.node_lo = np.array(node_lo, np.float32).reshape(-1, 3)
        self.node_hi = np.array(node_hi, np.float32).reshape(-1, 3)
        self.node_left = np.array(left, dtype=np.int64)
        self.node_right = np.array(right, dtype=np.int64)
        self.node_first = np.array(first, dtype=np.int64)
        self.node_count = np.array(count, dtype=np.int64)
        self.order = order
        # the compiled traversal tests the same padded boxes in float64
        self.node_lo64 = np.array(node_lo, np.float64).reshape(-1, 3)
        self.node_hi64 = np.array(node_hi, np.float64).reshape(-1, 3)
        self._kernel_args = None

    # ---- queries ------------------------------------------------------------------------
    def nearest(self, origins, dirs, tmin, tmax) -> QuadricHits:
        """Nearest quadric hit of each ray with t in (tmin, tmax] (per-ray arrays).  Among
        hits at exactly the same t (coincident surfaces) the primitive listed first wins:
        families in order, then rows, whatever the order the tree visits them in."""
        n = len(origins)
        best_t = np.full(n, np.inf)
        best_prim = np.full(n, -1, np.int64)
        if len(self.node_lo) == 0 or n == 0:
            return QuadricHits(best_t, np.full(n, -1, np.int8), best_prim)
        limit = np.array(tmax, np.float64, copy=True)   # shrinks to the best hit so far
        origins32 = origins.astype(np.float32)
        with np.errstate(divide="ignore", over="ignore"):
            inv_dir = (1.0 / dirs).astype(np.float32)
        tmin32 = np.asarray(tmin, np.float32)
        ray = np.arange(n)
        node = np.zeros(n, np.int64)
        while ray.size:
            t_enter, t_exit = _slab(self.node_lo[node], self.node_hi[node], origins32[ray],
                                    inv_dir[ray])
            # float32 entry/exit err by ~1e-7 t: compare with a margin, never losing a box
            slack_exit = t_exit * (1 + 1e-5) + 1e-6
            live = ((t_enter <= slack_exit) & (slack_exit > tmin32[ray])
                    & (t_enter * (1 - 1e-5) - 1e-6 <= limit[ray]))
            ray, node = ray[live], node[live]
            leaf = self.node_count[node] > 0
            self._intersect_leaves(ray[leaf], node[leaf], origins, dirs, tmin, limit,
                                   best_t, best_prim)
            inner_ray, inner_node = ray[~leaf], node[~leaf]
            ray = np.concatenate([inner_ray, inner_ray])
            node = np.concatenate([self.node_left[inner_node], self.node_right[inner_node]])
        hit = best_prim >= 0
        family = np.where(hit, self.prim_family[best_prim], -1).astype(np.int8)
        return QuadricHits(best_t, family, np.where(hit, self.prim_row[best_prim], -1))

    def kernel_arguments(self):
        """The tree and the primitives in leaf order, as quadric_numba's kernels take them:
        (box (nodes, 6), left, right, first, count, leaf_data (prims, 9), family, row,
        inward, surface).  The families must be (Spheres, Cones, Rings), as the Tracer's."""
        if self._kernel_args is None:
            from pyrad.geometry.quadric_numba import LEAF_COLUMNS, STACK_SIZE
            if self.depth >= STACK_SIZE:
                raise ValueError(f"quadric BVH depth {self.depth} exceeds the kernel stack")
            data = np.zeros((len(self), LEAF_COLUMNS))
            inward = np.zeros(len(self), bool)
            surface = np.zeros(len(self), np.int32)
            for k, table in enumerate(self.families):
                sel = self.prim_family == k
                rows = table.kernel_rows()
                data[sel, :rows.shape[1]] = rows
                inward[sel] = getattr(table, "inward", np.zeros(len(table), bool))
                surface[sel] = table.surface
            order = self.order
            c = np.ascontiguousarray
            self._kernel_args = (
                c(np.hstack([self.node_lo64, self.node_hi64])), c(self.node_left),
                c(self.node_right), c(self.node_first), c(self.node_count), c(data[order]),
                c(self.prim_family[order]), c(self.prim_row[order]), c(inward[order]),
                c(surface[order]))
        return self._kernel_args

    def nearest_compiled(self, origins, dirs, tmin, tmax, any_hit: bool = False) -> QuadricHits:
        """``nearest`` through the numba kernels (identical answers); with any_hit, stops at
        the first hit found (some hit in range, not necessarily the nearest)."""
        from pyrad.geometry.quadric_numba import nearest_quadrics
        n = len(origins)
        best_t = np.full(n, np.inf)
        family = np.full(n, -1, np.int8)
        row = np.full(n, -1, np.int64)
        tmin = np.ascontiguousarray(np.broadcast_to(np.asarray(tmin, np.float64), (n,)))
        tmax = np.ascontiguousarray(np.broadcast_to(np.asarray(tmax, np.float64), (n,)))
        nearest_quadrics(self.kernel_arguments(), np.ascontiguousarray(origins, np.float64),
                         np.ascontiguousarray(dirs, np.float64), tmin, tmax, any_hit,
                         best_t, family, row)
        return QuadricHits(best_t, family, row)

    def _intersect_leaves(self, ray, node, origins, dirs, tmin, limit, best_t, best_prim):
        if ray.size == 0:
            return
        counts = self.node_count[node]
        pair_ray = np.repeat(ray, counts)
        starts = np.repeat(self.node_first[node] - np.cumsum(counts) + counts, counts)
        prim = self.order[starts + np.arange(pair_ray.size)]
        fam_of = self.prim_family[prim]
        found_ray, found_t, found_prim = [], [], []
        for k, table in enumerate(self.families):
            sel = fam_of == k
            if not sel.any():
                continue
            r = pair_ray[sel]
            t = table.intersect(self.prim_row[prim[sel]], origins[r], dirs[r], tmin[r], limit[r])
            hit = np.isfinite(t)
            found_ray.append(r[hit]), found_t.append(t[hit]), found_prim.append(prim[sel][hit])
        if not found_ray:
            return
        r, t, p = (np.concatenate(x) for x in (found_ray, found_t, found_prim))
        # each ray's nearest candidate, the first-listed primitive among equal t ...
        first = np.lexsort((p, t, r))
        r, t, p = r[first], t[first], p[first]
        keep = np.ones(len(r), bool)
        keep[1:] = r[1:] != r[:-1]
        r, t, p = r[keep], t[keep], p[keep]
        # ... replaces the ray's best so far when nearer, or as near and listed first
        better = (t < best_t[r]) | ((t == best_t[r]) & (p < best_prim[r]))
        r, t, p = r[better], t[better], p[better]
        best_t[r], best_prim[r], limit[r] = t, p, t


def _part1by2(v: np.ndarray) -> np.ndarray:
    """The low 21 bits of v spread out to every third bit (Morton interleaving)."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF),
                        (8, 0x100F00F00F00F00F), (4, 0x10C30C30C30C30C3),
                        (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def _morton_order(centroid: np.ndarray) -> np.ndarray:
    """Primitives in the Morton order of their centroids' ranks along each axis (ranks, not
    coordinates: robust to infinite boxes and to clustered scenes)."""
    n = len(centroid)
    code = np.zeros(n, np.uint64)
    for axis in range(3):
        rank = np.empty(n, np.int64)
        rank[np.argsort(np.nan_to_num(centroid[:, axis]), kind="stable")] = np.arange(n)
        quantized = (rank * ((1 << 21) - 1)) // max(n - 1, 1)
        code |= _part1by2(quantized) << np.uint64(2 - axis)
    return np.argsort(code, kind="stable")


def _morton_build(lo: np.ndarray, hi: np.ndarray):
    """(node_lo, node_hi, left, right, first, count, order, depth) of a tree whose nodes halve
    ranges of the Morton order, built a level at a time: every step is one numpy pass over
    the level's nodes."""
    with np.errstate(invalid="ignore"):         # -inf + inf: a box spanning everything
        order = _morton_order(0.5 * (lo + hi))
    sorted_lo = np.vstack([lo[order], np.zeros((1, 3))])     # a last row for reduceat
    sorted_hi = np.vstack([hi[order], np.zeros((1, 3))])
    starts, ends = np.array([0]), np.array([len(lo)])
    node_lo, node_hi, left, right, first, count = [], [], [], [], [], []
    next_id, depth = 1, 0
    while len(starts):
        depth += 1
        bounds = np.empty(2 * len(starts), np.int64)
        bounds[0::2], bounds[1::2] = starts, ends
        node_lo.append(np.minimum.reduceat(sorted_lo, bounds, axis=0)[0::2])
        node_hi.append(np.maximum.reduceat(sorted_hi, bounds, axis=0)[0::2])
        sizes = ends - starts
        split = sizes > LEAF_SIZE
        children = np.full(len(starts), -1, np.int64)
        children[split] = next_id + 2 * np.arange(int(split.sum()))
        next_id += 2 * int(split.sum())
        left.append(children)
        right.append(np.where(split, children + 1, -1))
        first.append(starts)
        count.append(np.where(split, 0, sizes))
        mids = starts[split] + sizes[split] // 2
        starts = np.stack([starts[split], mids], axis=1).reshape(-1)
        ends = np.stack([mids, ends[split]], axis=1).reshape(-1)
    return (np.concatenate(node_lo), np.concatenate(node_hi), np.concatenate(left),
            np.concatenate(right), np.concatenate(first), np.concatenate(count), order, depth)


def _valid_tree(value, quadrics: int) -> bool:
    """Whether a tree read from pyrad's disk cache has _sah_build's shape: six node arrays of
    one length, nodes' children and ranges inside the tree, an order of every quadric, and a
    depth (an entry is untrusted input)."""
    if not (isinstance(value, tuple) and len(value) == 8 and isinstance(value[7], int)):
        return False
    node_lo, node_hi, left, right, first, count, order = value[:7]
    arrays = (node_lo, node_hi, left, right, first, count, order)
    if not all(isinstance(a, np.ndarray) and a.dtype.kind in "fiu" for a in arrays):
        return False
    nodes = len(left)
    if not (node_lo.shape == node_hi.shape == (nodes, 3) and
            right.shape == first.shape == count.shape == (nodes,) and
            order.shape == (quadrics,)):
        return False
    children = np.concatenate([left, right])
    return bool((children >= -1).all() and (children < nodes).all() and
                (first >= 0).all() and (count >= 0).all() and
                (first + count <= quadrics).all() and
                np.array_equal(np.sort(order), np.arange(quadrics)))


def _sah_build(lo: np.ndarray, hi: np.ndarray):
    """(node_lo, node_hi, left, right, first, count, order, depth) of the surface area
    heuristic tree (Python per node: up to SAH_BUILD_LIMIT quadrics)."""
    node_lo, node_hi, left, right, first, count = [], [], [], [], [], []
    order = np.arange(len(lo))
    tree_depth = 0
    centroid = 0.5 * (lo + hi)
    if len(lo):
        stack = [(0, len(lo), None, False, 1)]   # (start, end, parent, is_right, depth)
        while stack:
            start, end, parent, is_right, depth = stack.pop()
            tree_depth = max(tree_depth, depth)
            idx = order[start:end]
            node = len(node_lo)
            node_lo.append(lo[idx].min(axis=0))
            node_hi.append(hi[idx].max(axis=0))
            left.append(-1), right.append(-1), first.append(start), count.append(end - start)
            if parent is not None:
                (right if is_right else left)[parent] = node
            split = _split(idx, lo, hi, centroid, depth)
            if split is None:
                continue
            order[start:end], mid = split[0], start + split[1]
            count[node] = 0   # interior
            stack.append((mid, end, node, True, depth + 1))
            stack.append((start, mid, node, False, depth + 1))
    return (np.array(node_lo, np.float64).reshape(-1, 3),
            np.array(node_hi, np.float64).reshape(-1, 3), np.array(left, np.int64),
            np.array(right, np.int64), np.array(first, np.int64), np.array(count, np.int64),
            order, tree_depth)


def _split(idx, lo, hi, centroid, depth):
    """(idx reordered, count on the left) to split a node, or None to keep it a leaf.

    Surface area heuristic over every split of the centroids sorted along each axis: the
    expected cost of a ray that enters the node is TRAVERSE_COST plus INTERSECT_COST times
    the children's counts weighted by their box areas relative to the parent's.  Deep nodes
    and degenerate sets (all centroids equal) fall back to the median of the widest axis."""
    n = len(idx)
    if n <= LEAF_SIZE:
        return None
    c = centroid[idx]
    if depth >= SAH_MAX_DEPTH or np.all(c.max(axis=0) == c.min(axis=0)):
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        return idx[np.argsort(c[:, axis], kind="stable")], n // 2
    parent_area = _area(lo[idx].min(axis=0), hi[idx].max(axis=0))
    best = (np.inf, 0, 0, None)
    for axis in range(3):
        by_axis = idx[np.argsort(c[:, axis], kind="stable")]
        l_lo, l_hi = lo[by_axis], hi[by_axis]
        left_area = _area(np.minimum.accumulate(l_lo)[:-1], np.maximum.accumulate(l_hi)[:-1])
        right_area = _area(np.minimum.accumulate(l_lo[::-1])[::-1][1:],
                           np.maximum.accumulate(l_hi[::-1])[::-1][1:])
        n_left = np.arange(1, n)
        cost = left_area * n_left + right_area * (n - n_left)
        k = int(np.argmin(cost))
        if cost[k] < best[0]:
            best = (cost[k], axis, k + 1, by_axis)
    if best[3] is None:
        # every cost is NaN: boxes reaching infinity (radii near 1e308); split at the median
        axis = int(np.nanargmax(np.nan_to_num(c.max(axis=0) - c.min(axis=0), nan=np.inf)))
        return idx[np.argsort(c[:, axis], kind="stable")], n // 2
    split_cost = TRAVERSE_COST + INTERSECT_COST * best[0] / max(parent_area, 1e-300)
    if n <= MAX_LEAF_SIZE and INTERSECT_COST * n <= split_cost:
        return None
    return best[3], best[2]


def _area(lo, hi):
    """Half the surface area of boxes (the constant factor cancels in the heuristic)."""
    e = hi - lo
    return e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0]


def _slab(lo, hi, origin, inv_dir):
    """Entry and exit t of rays through boxes (NaN from 0 * inf is ignored by fmin/fmax,
    which keeps a ray lying in a slab's plane conservatively inside)."""
    with np.errstate(invalid="ignore"):
        t0 = (lo - origin) * inv_dir
        t1 = (hi - origin) * inv_dir
        near = np.fmin(t0, t1)
        far = np.fmax(t0, t1)
        t_enter = np.fmax(np.fmax(near[:, 0], near[:, 1]), near[:, 2])
        t_exit = np.fmin(np.fmin(far[:, 0], far[:, 1]), far[:, 2])
    return t_enter, t_exit
