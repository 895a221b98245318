"""The irradiance cache: Radiance 6's ambient.c record store and lookup, over batches.

Records live in arrays (pyrad.render.ambient.records) and are indexed like Radiance's ambient
octree: a record goes into the node of the scene cube whose size s is the largest with
s/2 <= radius[1] x -aa (avinsert), and a query visits every node whose cube, widened by its
size on each side (by 2 sizes above it, OCTSCALE 1), holds the query point (sumambient).
Nodes are keys (depth, ix, iy, iz) in a sorted array (and a hash set); each (query, node)
pair a query visits takes the node's records through Radiance's rules (cache_kernels; the
numpy reference, cache_reference.py, expands them to (query, record) pairs and tests those all
at once):

* level: a record made at a deeper ambient level, or at the same level by a much lighter
  ray (weight < 0.9 x the ray's), is not used;
* angle: the unperturbed normals differ by less than 10 degrees + -aa radians (narrowed for
  light rays: (maxangle - pi/2) x weight^0.13 + pi/2);
* the point is not behind the record's plane (by more than minarad x -aa) and within its
  Hessian ellipse scaled by -aa;
* no occluder toward the record when its corral flags mark the direction (plugaleak);
* the value extrapolated with the position and rotation gradients stays above 0.05
  (extambient); the weight is the product of the two hat functions.

Radiance's tree rule "good enough" is kept: when a node's children give a weight of at least
0.05 and the child size x -aa exceeds minarad, the node's own (larger) records are skipped.
The sums run bottom-up over the visited nodes of each query.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from pyrad.render.ambient.records import AmbientRecords
from pyrad.scene.chains import find_material
from pyrad.scene.types import TYPES

FTINY = 1e-6
MIN_ANGLE = 10.0 * math.pi / 180.0
MAX_DEPTH = 19
COS70_SQ = 0.1169778
# Query points searched at once (a piece: each thread holds one). A query visits ~90 (node,
# depth) pairs at -ab 2, each pair ~80 bytes through the search and the sums: pieces of 1 << 15
# made the IBL 200x133 -ab 2 render's peak 1504 MiB; 1 << 12: 717 MiB, same time (63-64 s).
LOOKUP_CHUNK = 1 << 12
PARALLEL_LOOKUP = 1024   # from this many query points, lookups use the tracer's threads
_RAY_COUNT_LOCK = threading.Lock()


def scene_cube(scene) -> tuple[np.ndarray, float]:
    """Radiance's thescene cuorg/cusize as oconv sets them from the scene's bounds."""
    margin = 10 * FTINY
    if scene.bounds is None:
        return np.full(3, -0.5), 1.0
    low = np.asarray(scene.bounds[0], np.float64) - margin
    high = np.asarray(scene.bounds[1], np.float64) + margin
    size = float(np.max(high - low))
    if size <= 0:
        size = 1.0
    return (low + high - size) * 0.5, size


def radius_limits(cube_size: float, resolution: int) -> tuple[float, float]:
    """Radiance's setambres(): (minarad, maxarad) from -ar and the scene cube."""
    if resolution <= 0:
        minarad, maxarad = 0.0, cube_size * 0.2
    else:
        minarad = cube_size / resolution
        maxarad = min(64.0 * minarad, cube_size * 0.2)
    if minarad <= FTINY:
        minarad = 10.0 * FTINY
    if maxarad <= minarad:
        maxarad = 64.0 * minarad
    return minarad, maxarad


def node_key(depth, ix, iy, iz):
    """A node (depth, ix, iy, iz) as one int64: the depth above bit 57, 19 bits a coordinate."""
    return ((depth.astype(np.int64) << 57) | (ix.astype(np.int64) << 38)
            | (iy.astype(np.int64) << 19) | iz.astype(np.int64))


class AmbientCache:
    """The records made so far and the octree-like index Radiance's lookup walks."""

    def __init__(self, scene, params):
        self.scene = scene
        self.params = params
        self.origin, self.size = scene_cube(scene)
        self.minarad, self.maxarad = radius_limits(self.size, params.ambient_resolution)
        self.accuracy = params.ambient_accuracy
        self.records = AmbientRecords.empty()
        self.log_sum = 0.0          # Radiance's avsum: sum of log record brightness
        self.log_count = 0          # navsum
        self._transparent_cache: dict[int, bool] = {}
        # the node index (_build_index): records sorted by node, the tree's node keys
        self._indexed = 0
        self._keys_sorted = np.zeros(0, np.int64)
        self._order = np.zeros(0, np.int64)
        self._tree_keys = np.zeros(0, np.int64)
        self._key_table, self._key_bits = np.zeros(0, np.int64), 0   # _hash_keys
        self._unhashed: list[np.ndarray] = []
        self._max_depth = 0

    # ----- records in, records out (the ambient-file module uses these) ---------------------

    def add_records(self, records: AmbientRecords) -> None:
        """Store records (Radiance's avstore): they join the index and the -aw average."""
        if not len(records):
            return
        if (records.radius[:, 0] <= FTINY).any():
            raise ValueError("zero ambient radius in add_records")
        self.records = AmbientRecords.concatenate([self.records, records])
        from pyrad.render.ambient.sampling import pbright
        b = pbright(records.value)
        good = b > FTINY
        self.log_sum += float(np.log(b[good]).sum())
        self.log_count += int(good.sum())

    def all_records(self) -> AmbientRecords:
        return self.records

    def __len__(self) -> int:
        return len(self.records)

    # ----- the node index -------------------------------------------------------------------

    def _record_depth(self, rad1: np.ndarray) -> np.ndarray:
        target = rad1.astype(np.float64) * self.accuracy
        depth = np.zeros(len(rad1), np.int64)
        s = np.full(len(rad1), self.size)
        for _ in range(MAX_DEPTH):              # avinsert's descent, at most MAX_DEPTH levels
            deeper = s * 0.5 > target
            if not deeper.any():
                break
            depth += deeper
            s = np.where(deeper, s * 0.5, s)
        return depth

    def _coords(self, points, depth):
        cells = np.left_shift(1, depth)
        s = self.size / cells
        c = np.floor((points - self.origin) / s[:, None]).astype(np.int64)
        return np.clip(c, 0, (cells - 1)[:, None])

    def _build_index(self) -> None:
        """Bring the index up to date with the records: only the records added since the
        last lookup are placed (a render adds a batch between lookups; rebuilding the whole
        index each time grew with the square of the record count, 7 s of an 800x800 IBL
        render)."""
        rec = self.records
        done = self._indexed
        if done == len(rec):
            return
        new = rec.subset(slice(done, None))
        depth = self._record_depth(new.radius[:, 1])
        coords = self._coords(new.position, depth)
        keys = node_key(depth, coords[:, 0], coords[:, 1], coords[:, 2])
        # records sorted by node key, equal keys in the order they were added (stable):
        # the new ones go after the old ones of their node
        order = np.argsort(keys, kind="stable")
        at = np.searchsorted(self._keys_sorted, keys[order], side="right")
        self._keys_sorted = np.insert(self._keys_sorted, at, keys[order])
        self._order = np.insert(self._order, at, done + order)
        first = _run_starts(self._keys_sorted)
        self._node_keys, self._node_start = self._keys_sorted[first], first
        self._node_end = np.append(self._node_start[1:], len(self._keys_sorted))
        self._node_minlevel = np.minimum.reduceat(rec.level[self._order], self._node_start)
        # every node on the way from the root to a record node (the tree Radiance walks)
        ancestors = _ancestor_keys(keys, depth, coords)
        self._tree_keys = _sorted_union(self._tree_keys, ancestors)
        self._unhashed.append(ancestors)
        self._max_depth = max(self._max_depth, int(depth.max()))
        self._indexed = len(rec)

    def _hash_keys(self) -> None:
        """Bring the compiled node search's hash set of the tree keys up to date: the keys
        added since (_unhashed) go in, or once it would be more than a quarter full, it is
        made anew with eight slots a key."""
        if not self._unhashed:
            return
        from pyrad.render.ambient import cache_kernels
        if len(self._tree_keys) * 4 > len(self._key_table):
            self._key_bits = max(10, int(len(self._tree_keys) * 8 - 1).bit_length())
            self._key_table = np.full(1 << self._key_bits, cache_kernels.EMPTY, np.int64)
            self._unhashed = [self._tree_keys]
        for keys in self._unhashed:
            cache_kernels.hash_insert(self._key_table, self._key_bits, keys)
        self._unhashed = []

    # ----- lookup ------------------------------------------------------------------------------

    def lookup(self, ctx, point, ron, rn, ray_weight, level):
        """Interpolated values (N,3) and weight sums (N,) at points with oriented unperturbed
        normals ``ron`` and (perturbed) normals ``rn`` for rays of weight ``ray_weight`` at
        ambient ``level`` (Radiance's sumambient from the trunk)."""
        n = len(point)
        wsum = np.zeros(n)
        acol = np.zeros((n, 3))
        if n == 0 or not len(self.records):
            return acol, wsum
        self._build_index()
        self._hash_keys()               # here, before the pieces' threads start
        threads = ctx.tracer.threads if n >= PARALLEL_LOOKUP else 1
        if n > LOOKUP_CHUNK or threads > 1:
            # in pieces: bounded memory ((n,64,3) candidates), and on the tracer's threads
            # (the kernels release the GIL; each query's answer is its own, whatever piece
            # it is in)
            pieces = max(-(-n // LOOKUP_CHUNK), threads)
            bounds = [n * k // pieces for k in range(pieces + 1)]

            def piece(k):
                part = slice(bounds[k], bounds[k + 1])
                acol[part], wsum[part] = self._lookup_piece(ctx, point[part], ron[part],
                                                            rn[part], ray_weight[part], level)
            from pyrad.render.trace import run_threaded
            run_threaded(piece, list(range(pieces)), threads)
            return acol, wsum
        return self._lookup_piece(ctx, point, ron, rn, ray_weight, level)

    def _lookup_piece(self, ctx, point, ron, rn, ray_weight, level):
        """lookup() for at most LOOKUP_CHUNK points, the index built."""
        n = len(point)
        pairs = self._visited_nodes(point)          # list per depth of (query, node key)
        own_w, own_c = self._own_sums(ctx, pairs, point, ron, rn, ray_weight, level)
        return self._combine(pairs, own_w, own_c, n)

    def _visited_nodes(self, point):
        """For every depth 0..max: (query index, node key) of the tree nodes visited (the
        compiled kernel; cache_reference.visited_nodes is its numpy reference)."""
        from pyrad.render.ambient import cache_kernels
        n = len(point)
        point = np.ascontiguousarray(point, np.float64)
        origin = np.ascontiguousarray(self.origin, np.float64)
        self._hash_keys()               # (lookup() has done it before its threads start)
        out = [(np.arange(n), np.zeros(n, np.int64))]             # the root
        for depth in range(1, self._max_depth + 1):
            cells = 1 << depth
            out.append(cache_kernels.nodes_at_depth(point, origin, self.size / cells, cells,
                                                    depth, self._key_table, self._key_bits))
        return out

    def _own_sums(self, ctx, pairs, point, ron, rn, ray_weight, level):
        """The weight and weighted colour each visited node's own records give (per pair):
        the compiled kernel (cache_kernels.own_sums; cache_reference.own_sums is its numpy
        reference). The kernel reports the records the light-leak test must look at; when it
        plugs some, the pairs that hold them are summed again without them."""
        from pyrad.render.ambient import cache_kernels
        rec = self.records
        point, ron, rn, ray_weight = (np.ascontiguousarray(a, np.float64)
                                      for a in (point, ron, rn, ray_weight))
        # the kernel's arguments that every depth shares: the node index, the queries, rules
        shared = (self._node_keys, self._node_start, self._node_end, self._node_minlevel,
                  self._order, point, ron, rn, ray_weight, int(level), MIN_ANGLE,
                  float(self.minarad * self.accuracy), float(self.accuracy))
        records = (rec.level, rec.weight, rec.normal, rec.position, rec.radius, rec.udir,
                   rec.corral, rec.gpos, rec.gdir, rec.value)
        nothing = np.zeros(0, np.int64)
        own_w, own_c = [], []
        for q, keys in pairs:
            q, keys = np.ascontiguousarray(q, np.int64), np.ascontiguousarray(keys, np.int64)
            w, c, (pair, r, angle) = cache_kernels.own_sums(
                np.arange(len(q)), q, keys, *shared, nothing, nothing, *records)
            if len(pair):
                plug = self._plug_leaks(ctx, rec.position[r], rec.normal[r], point[q[pair]],
                                        ron[q[pair]], rec.corral[r], angle)
                if plug.any():
                    again = np.unique(pair[plug])
                    w[again], c[again], _ = cache_kernels.own_sums(
                        again, q, keys, *shared, pair[plug], r[plug], *records)
            own_w.append(w)
            own_c.append(c)
        return own_w, own_c

    def _combine(self, pairs, own_w, own_c, n):
        """Bottom-up sums over each query's visited nodes with Radiance's early return: the
        compiled kernel (cache_kernels.combine; cache_reference.combine is its numpy
        reference)."""
        from pyrad.render.ambient import cache_kernels
        depth_start = np.cumsum([0] + [len(q) for q, _ in pairs]).astype(np.int64)
        return cache_kernels.combine(
            np.concatenate([q for q, _ in pairs]).astype(np.int64),
            np.concatenate([keys for _, keys in pairs]).astype(np.int64),
            np.concatenate(own_w), np.concatenate(own_c), depth_start, float(self.size),
            float(self.accuracy), float(self.minarad), n)

    # ----- light leaks ---------------------------------------------------------------------------

    def _plug_leaks(self, ctx, rpos, anorm, rop, ron, corral, ang):
        """Radiance's plugaleak(): True where an opaque surface lies between the query point
        and a point 20 degrees above its plane along the record's normal."""
        ang = ang + 2.0 * np.pi * (ang < 0)
        sector = (ang * (16.0 / np.pi)).astype(np.int64) & 31
        flagged = ((corral.astype(np.int64) >> sector) & 1) == 1
        plug = np.zeros(len(ang), bool)
        if not flagged.any():
            return plug
        f = np.flatnonzero(flagged)
        vdif = rpos[f] - rop[f]
        normdot = np.einsum("ij,ij->i", anorm[f], ron[f])
        ndotd = np.einsum("ij,ij->i", vdif, ron[f])
        nadotd = np.einsum("ij,ij->i", vdif, anorm[f])
        a = normdot * normdot - COS70_SQ
        b = 2.0 * (normdot * ndotd - nadotd * COS70_SQ)
        c = ndotd * ndotd - np.einsum("ij,ij->i", vdif, vdif) * COS70_SQ
        t_far, two = _far_root(a, b, c)
        plug[f[~two]] = True
        test = two & (t_far > FTINY)
        if not test.any():
            return plug
        g = f[test]
        direction = vdif[test] + anorm[f][test] * t_far[test][:, None]
        length = np.linalg.norm(direction, axis=1)
        direction /= length[:, None]
        plug[g] = self._opaque_between(ctx, rop[g], direction, length)
        return plug

    def _opaque_between(self, ctx, origin, direction, length):
        blocked = np.zeros(len(origin), bool)
        todo = np.arange(len(origin))
        origin = origin.copy()
        remaining = length.copy()
        for _ in range(16):                     # see through at most 16 transparent layers
            if not len(todo):
                break
            hits = ctx.tracer.nearest(origin[todo], direction[todo], remaining[todo])
            with _RAY_COUNT_LOCK:               # lookups run on several threads
                ctx.ray_count += len(todo)
            hit = hits.hit
            if not hit.any():
                break
            opaque = np.zeros(len(todo), bool)
            opaque[hit] = ~self._transparent(hits.surface[hit])
            blocked[todo[opaque]] = True
            go = hit & ~opaque
            origin[todo[go]] = hits.point[go]
            remaining[todo[go]] -= hits.t[go]
            todo = todo[go]
        return blocked

    def _transparent(self, surfaces):
        """Whether each surface's material lets light through (Radiance's istransp)."""
        mods = self.scene.arrays["surface_modifier"][surfaces]
        out = np.zeros(len(mods), bool)
        for m in np.unique(mods):
            out[mods == m] = self._is_transparent(int(m))
        return out

    def _is_transparent(self, modifier: int) -> bool:
        transparent = self._transparent_cache.get(modifier)
        if transparent is None:
            material = find_material(self.scene.modifiers, modifier)
            transparent = material >= 0 and TYPES[self.scene.modifiers[material].type].transparent
            self._transparent_cache[modifier] = transparent
        return transparent


def _ancestor_keys(keys, depth, coords) -> np.ndarray:
    """The keys of the nodes themselves and of every node above them up to the root."""
    found = [keys]
    d, c = depth.copy(), coords.copy()
    while (d > 0).any():
        up = d > 0
        d, c = d[up] - 1, c[up] >> 1
        found.append(node_key(d, c[:, 0], c[:, 1], c[:, 2]))
    return np.concatenate(found)


def _sorted_union(sorted_unique: np.ndarray, more: np.ndarray) -> np.ndarray:
    """A sorted array of distinct keys with ``more`` merged in (without sorting it again)."""
    more = np.sort(more)
    more = more[_run_starts(more)]
    if not len(sorted_unique):
        return more
    at = np.searchsorted(sorted_unique, more)
    present = (at < len(sorted_unique)) & \
        (sorted_unique[np.minimum(at, len(sorted_unique) - 1)] == more)
    return np.insert(sorted_unique, at[~present], more[~present])


def _run_starts(sorted_keys: np.ndarray) -> np.ndarray:
    """Positions where a new value starts in a sorted array (np.unique's return_index, without
    its hash table or sort)."""
    if not len(sorted_keys):
        return np.zeros(0, np.int64)
    return np.flatnonzero(np.concatenate(([True], sorted_keys[1:] != sorted_keys[:-1])))


def _far_root(a, b, c):
    """The larger real root of a t^2 + b t + c (Radiance's quadratic) and whether there are two."""
    two = np.zeros(len(a), bool)
    root = np.zeros(len(a))
    quad = np.abs(a) > FTINY
    hb = 0.5 * b
    disc = hb * hb - a * c
    ok = quad & (disc > FTINY * FTINY)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = (-hb - sq) / a
        r2 = (-hb + sq) / a
    root = np.where(ok, np.maximum(r1, r2), 0.0)
    two[ok] = True
    return root, two
