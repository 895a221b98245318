"""Compiled (numba) kernels of the irradiance cache: the node search
(AmbientCache._visited_nodes, over a hash set of the tree keys), each visited node's own sums
(AmbientCache._own_sums: the (record, query) pair tests) and the bottom-up sums over the
visited nodes (AmbientCache._combine).

The numpy node search (cache_reference.visited_nodes) builds a (queries, 64, 3) array of
candidate cells per tree depth, which at deep -ab levels (hundreds of thousands of queries per
round) was the largest stage of the lookup. This kernel visits the same candidates in the
same order (query, then offsets dx, dy, dz from -2 to 1) with the same arithmetic, so both
give identical (query, node key) lists. The numpy own sums expand every visited node into its
(query, record) pairs and test them with a dozen (pairs, 3) temporaries; the kernel walks each
node's records and takes each pair through the tests once, stopping at the first that fails.
At -ab 2 on the tutorial's traditional scene a query meets ~235 records (77M pairs in a
128x85 render): with the pair tests compiled but the pairs expanded and summed in numpy, the
own sums took 14.6 s of the lookup threads' time (4.6 s of it in the tests), and the lookups
4.5-5.4 s of the render's 9.5-12 s; walking the nodes here, 1.4-2.0 s. The numpy sums find each
pair's parent pair by sorting and searching the pair lists of every depth, 10% of an
800x800 IBL render's main process; the kernel walks each query's pairs in order.
tests/test_ambient.py checks the kernels against their references.

Imported on first use; the kernels compile on first call (cached on disk).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

JIT = dict(cache=True, nogil=True)


# ---- the tree's node keys as a hash set -----------------------------------------------------
# A query tests 27 candidate cells at each of up to 16 depths for existence; a binary search
# of the ~90,000 sorted keys each time was 55 % of a lookup (800x800 IBL). Open addressing
# with linear probing, keys >= 0 (EMPTY marks a free slot), Fibonacci hashing of the key.
EMPTY = -1
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@njit(**JIT)
def _slot(key, bits):
    return np.int64((np.uint64(key) * _GOLDEN) >> np.uint64(64 - bits))


@njit(**JIT)
def hash_insert(table, bits, keys):
    """Add keys (int64 >= 0) to the table of 2**bits slots (it must keep free slots)."""
    mask = (np.int64(1) << bits) - 1
    for key in keys:
        h = _slot(key, bits)
        while table[h] != key:
            if table[h] == EMPTY:
                table[h] = key
                break
            h = (h + 1) & mask


@njit(**JIT)
def _exists(table, bits, key):
    mask = (np.int64(1) << bits) - 1
    h = _slot(key, bits)
    while table[h] != EMPTY:
        if table[h] == key:
            return True
        h = (h + 1) & mask
    return False


@njit(**JIT)
def nodes_at_depth(point, origin, s, cells, depth, table, bits):
    """(query index, node key) of the existing tree nodes at ``depth`` (cube size ``s``,
    ``cells`` per axis) whose cube widened by ``s`` on each side holds the query point;
    ``table``, ``bits``: the tree's keys (hash_insert)."""
    n = point.shape[0]
    q_out = np.empty(n * 64, np.int64)
    k_out = np.empty(n * 64, np.int64)
    m = 0
    top = np.int64(depth) << 57
    for i in range(n):
        b0 = np.int64(math.floor((point[i, 0] - origin[0]) / s))
        b1 = np.int64(math.floor((point[i, 1] - origin[1]) / s))
        b2 = np.int64(math.floor((point[i, 2] - origin[2]) / s))
        for d0 in range(-2, 2):
            c0 = b0 + d0
            lo0 = origin[0] + c0 * s
            if c0 < 0 or c0 >= cells or point[i, 0] < lo0 - s or point[i, 0] > lo0 + 2.0 * s:
                continue
            for d1 in range(-2, 2):
                c1 = b1 + d1
                lo1 = origin[1] + c1 * s
                if (c1 < 0 or c1 >= cells or point[i, 1] < lo1 - s
                        or point[i, 1] > lo1 + 2.0 * s):
                    continue
                for d2 in range(-2, 2):
                    c2 = b2 + d2
                    lo2 = origin[2] + c2 * s
                    if (c2 < 0 or c2 >= cells or point[i, 2] < lo2 - s
                            or point[i, 2] > lo2 + 2.0 * s):
                        continue
                    key = top | (c0 << 38) | (c1 << 19) | c2
                    if _exists(table, bits, key):
                        q_out[m] = i
                        k_out[m] = key
                        m += 1
    return q_out[:m].copy(), k_out[:m].copy()


@njit(**JIT)
def own_sums(pairs, q, keys, node_keys, node_start, node_end, node_minlevel, order, point,
             ron, rn, ray_weight, level, min_angle, min_behind, acc, plugged_pair,
             plugged_rec, r_level, r_weight, r_normal, r_position, r_radius, r_udir,
             r_corral, r_gpos, r_gdir, r_value):
    """cache_reference.own_sums for the visited pairs ``pairs`` (positions into q, keys)
    of one depth: each pair's node found, its records taken through Radiance's sumambient
    tests one at a time (stopping at the first that fails), the hat weights and extrapolated
    values summed in the node's record order, as the reference's bincount sums them.

    Returns (weight (P,), colour (P,3), leaks): leaks (pair, record, angle) of the records
    that passed the tests up to the light-leak one and have corral flags, in iteration
    order; the caller runs plugaleak on them (it traces rays) and calls again for the pairs
    of the plugged ones, given as (plugged_pair, plugged_rec) in that order: those records
    are then left out of the sums (the reference zeroes their weights). Pairs are named by
    their index into q and keys."""
    npairs = pairs.shape[0]
    weight = np.zeros(npairs)
    colour = np.zeros((npairs, 3))
    nodes = node_keys.shape[0]
    cap = 256
    leak_pair = np.empty(cap, np.int64)
    leak_rec = np.empty(cap, np.int64)
    leak_angle = np.empty(cap)
    leaks = 0
    skip = 0                                    # next plugged record to leave out
    for p in range(npairs):
        i = pairs[p]
        node = np.searchsorted(node_keys, keys[i])
        if node >= nodes or node_keys[node] != keys[i]:
            continue                            # a tree node without records of its own
        qq = q[i]
        limit = min_angle + acc
        if node_minlevel[node] <= level and ray_weight[qq] < 0.6:
            limit = (limit - math.pi / 2) * ray_weight[qq] ** 0.13 + math.pi / 2
        sgn = 1.0
        if ron[qq, 0] * rn[qq, 0] + ron[qq, 1] * rn[qq, 1] + ron[qq, 2] * rn[qq, 2] < 0:
            sgn = -1.0
        for j in range(node_start[node], node_end[node]):
            r = order[j]
            if r_level[r] > level or (r_level[r] == level
                                      and r_weight[r] < 0.9 * ray_weight[qq]):
                continue
            n0, n1, n2 = r_normal[r, 0], r_normal[r, 1], r_normal[r, 2]
            d = sgn * (n0 * ron[qq, 0] + n1 * ron[qq, 1] + n2 * ron[qq, 2])
            if not d > 0.0:
                continue
            delta_r2 = 2.0 - 2.0 * d
            if not delta_r2 < limit * limit:
                continue
            c0 = point[qq, 0] - r_position[r, 0]
            c1 = point[qq, 1] - r_position[r, 1]
            c2 = point[qq, 2] - r_position[r, 2]
            rad0, rad1 = np.float64(r_radius[r, 0]), np.float64(r_radius[r, 1])
            dn = c0 * n0 + c1 * n1 + c2 * n2
            if not dn >= -min_behind:
                continue
            t = dn / rad0
            dt2 = t * t
            if not dt2 < acc * acc:
                continue
            u0, u1, u2 = r_udir[r, 0], r_udir[r, 1], r_udir[r, 2]
            v0, v1, v2 = n1 * u2 - n2 * u1, n2 * u0 - n0 * u2, n0 * u1 - n1 * u0
            u = c0 * u0 + c1 * u1 + c2 * u2
            v = c0 * v0 + c1 * v1 + c2 * v2
            tu, tv = u / rad0, v / rad1
            dt2 = dt2 + tu * tu + tv * tv
            if not dt2 < acc * acc:
                continue
            if r_corral[r] != 0:
                if skip < plugged_pair.shape[0] and plugged_pair[skip] == i \
                        and plugged_rec[skip] == r:
                    skip += 1
                    continue
                if leaks == cap:
                    cap *= 2
                    leak_pair = _grown(leak_pair, cap)
                    leak_rec = _grown(leak_rec, cap)
                    leak_angle = _grown(leak_angle, cap)
                leak_pair[leaks] = i
                leak_rec[leaks] = r
                leak_angle[leaks] = math.atan2(v, u)
                leaks += 1
            # extrapolation with the gradients (extambient)
            gp0, gp1 = np.float64(r_gpos[r, 0]), np.float64(r_gpos[r, 1])
            gd0, gd1 = np.float64(r_gdir[r, 0]), np.float64(r_gdir[r, 1])
            ext = 1.0 + (c0 * (gp0 * u0 + gp1 * v0) + c1 * (gp0 * u1 + gp1 * v1)
                         + c2 * (gp0 * u2 + gp1 * v2))
            w0 = n1 * rn[qq, 2] - n2 * rn[qq, 1]
            w1 = n2 * rn[qq, 0] - n0 * rn[qq, 2]
            w2 = n0 * rn[qq, 1] - n1 * rn[qq, 0]
            ext += (w0 * (gd0 * u0 + gd1 * v0) + w1 * (gd0 * u1 + gd1 * v1)
                    + w2 * (gd0 * u2 + gd1 * v2))
            ext = min(max(ext, 0.05), 20.0)
            if not ext > 0.05:
                continue
            hat = (1.0 - math.sqrt(max(delta_r2, 0.0)) / limit) * \
                (1.0 - math.sqrt(max(dt2, 0.0)) / acc)
            weight[p] += hat
            for c in range(3):
                colour[p, c] += r_value[r, c] * (ext * hat)
    return weight, colour, (leak_pair[:leaks].copy(), leak_rec[:leaks].copy(),
                            leak_angle[:leaks].copy())


@njit(**JIT)
def _grown(a, size):
    out = np.empty(size, a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(**JIT)
def _parent_key(key, depth):
    """The key of the node one level up (at ``depth``) from a node key one level deeper."""
    mask = (np.int64(1) << 19) - 1
    ix = (key >> 38) & mask
    iy = (key >> 19) & mask
    iz = key & mask
    if depth == 0:
        return np.int64(0)
    return (np.int64(depth) << 57) | ((ix >> 1) << 38) | ((iy >> 1) << 19) | (iz >> 1)


@njit(**JIT)
def combine(q, keys, own_w, own_c, depth_start, size, accuracy, minarad, n):
    """cache_reference.combine over the visited pairs of every depth concatenated
    (depth d's pairs at depth_start[d]:depth_start[d+1], each depth's in query, then key,
    order): bottom-up, a pair's total (its children's sum, plus its node's own records unless
    the children already weigh 0.05 and are not too small) is added to its parent pair, in
    pair order like the reference's bincount, so both give the same sums bit for bit.
    Returns the (n,3) colour and (n,) weight sums of the root pairs' queries."""
    m = q.shape[0]
    kid_w = np.zeros(m)
    kid_c = np.zeros((m, 3))
    wsum = np.zeros(n)
    acol = np.zeros((n, 3))
    depths = depth_start.shape[0] - 1
    for depth in range(depths - 1, -1, -1):
        small = size / (1 << (depth + 1)) * accuracy > minarad
        lo, hi = depth_start[depth], depth_start[depth + 1]     # one level up ends at lo
        first = depth_start[depth - 1] if depth > 0 else 0    # a query's first pair one up
        for i in range(lo, hi):
            skip = small and kid_w[i] >= 0.05
            total_w = kid_w[i] + (0.0 if skip else own_w[i])
            t0 = kid_c[i, 0] + (0.0 if skip else own_c[i, 0])
            t1 = kid_c[i, 1] + (0.0 if skip else own_c[i, 1])
            t2 = kid_c[i, 2] + (0.0 if skip else own_c[i, 2])
            if depth == 0:
                wsum[q[i]] = total_w
                acol[q[i], 0] = t0
                acol[q[i], 1] = t1
                acol[q[i], 2] = t2
                continue
            while first < lo and q[first] < q[i]:     # queries come in order
                first += 1
            parent = _parent_key(keys[i], depth - 1)
            j = first               # a query has a few pairs a depth: a scan beats a search
            while j < lo and q[j] == q[i] and keys[j] != parent:
                j += 1
            if j >= lo or q[j] != q[i]:
                continue        # cannot happen: a visited node's parent is visited too
            kid_w[j] += total_w
            kid_c[j, 0] += t0
            kid_c[j, 1] += t1
            kid_c[j, 2] += t2
    return acol, wsum
