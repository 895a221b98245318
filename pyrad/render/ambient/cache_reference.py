"""The numpy reference of the ambient cache's compiled lookup (cache_kernels).

AmbientCache's node search, per-node sums and bottom-up combination run as compiled kernels;
these are the same steps in numpy, every (query, record) pair of a depth expanded and tested
at once, which the kernels are tested against (tests/test_ambient.py: the same visited pairs,
the same combined sums bit for bit, the own sums to rounding). Each takes the cache whose
node index (AmbientCache._build_index) it reads. Nothing in a render imports this module.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.render.ambient.cache import MIN_ANGLE, node_key


def visited_nodes(cache, point):
    """For every depth 0..max: (query index, node key) of the tree nodes visited."""
    out = []
    n = len(point)
    offsets = np.array(np.meshgrid([-2, -1, 0, 1], [-2, -1, 0, 1], [-2, -1, 0, 1],
                                   indexing="ij")).reshape(3, -1).T     # (64,3)
    for depth in range(cache._max_depth + 1):
        cells = 1 << depth
        s = cache.size / cells
        if depth == 0:
            q = np.arange(n)
            keys = np.zeros(n, np.int64)
        else:
            x = (point - cache.origin) / s
            base = np.floor(x).astype(np.int64)
            cand = base[:, None, :] + offsets[None]                    # (n,64,3)
            low = cache.origin + cand * s
            inside = ((cand >= 0) & (cand < cells)
                      & (point[:, None, :] >= low - s)
                      & (point[:, None, :] <= low + 2.0 * s)).all(axis=2)
            q, k = np.nonzero(inside)
            c = cand[q, k]
            keys = node_key(np.full(len(q), depth), c[:, 0], c[:, 1], c[:, 2])
            pos = np.searchsorted(cache._tree_keys, keys)
            exists = (pos < len(cache._tree_keys)) & \
                (cache._tree_keys[np.minimum(pos, len(cache._tree_keys) - 1)] == keys)
            q, keys = q[exists], keys[exists]
        out.append((q, keys))
    return out


def own_sums(cache, ctx, pairs, point, ron, rn, ray_weight, level):
    """AmbientCache._own_sums over numpy arrays: every (query, record) pair of a depth expanded
    and tested at once."""
    acc = cache.accuracy
    own_w, own_c = [], []
    for q, keys in pairs:
        w = np.zeros(len(q))
        c = np.zeros((len(q), 3))
        pos = np.searchsorted(cache._node_keys, keys)
        has = (pos < len(cache._node_keys)) & \
            (cache._node_keys[np.minimum(pos, len(cache._node_keys) - 1)] == keys)
        pair_idx = np.flatnonzero(has)
        if not len(pair_idx):
            own_w.append(w)
            own_c.append(c)
            continue
        node = pos[pair_idx]
        start, end = cache._node_start[node], cache._node_end[node]
        count = end - start
        pair_of = np.repeat(pair_idx, count)
        first = np.repeat(start - np.cumsum(count) + count, count)
        ridx = cache._order[np.arange(len(pair_of)) + first]
        qi = q[pair_of]
        # the node's maximum angle (narrowed for light rays if its first record is usable)
        maxangle = np.full(len(pair_idx), MIN_ANGLE + acc)
        narrow = (cache._node_minlevel[node] <= level) & (ray_weight[q[pair_idx]] < 0.6)
        maxangle = np.where(narrow, (maxangle - math.pi / 2)
                            * np.power(ray_weight[q[pair_idx]], 0.13) + math.pi / 2,
                            maxangle)
        maxangle = np.repeat(maxangle, count)
        weight, value = _pair_weights(cache, ctx, ridx, qi, point, ron, rn,
                                                 ray_weight, level, maxangle)
        # per-pair sums in pair order (what np.add.at gives, several times faster)
        w += np.bincount(pair_of, weights=weight, minlength=len(w))
        for channel in range(3):
            c[:, channel] += np.bincount(pair_of, weights=value[:, channel],
                                         minlength=len(w))
        own_w.append(w)
        own_c.append(c)
    return own_w, own_c


def _pair_weights(cache, ctx, ridx, qi, point, ron, rn, ray_weight, level,
                        maxangle):
    acc = cache.accuracy
    rec = cache.records
    m = len(ridx)
    weight = np.zeros(m)
    value = np.zeros((m, 3))
    lvl = rec.level[ridx]
    ok = ~((lvl > level) | ((lvl == level) & (rec.weight[ridx] < 0.9 * ray_weight[qi])))
    sgn = np.where(np.einsum("ij,ij->i", ron, rn) < 0, -1.0, 1.0)[qi]
    nrec = rec.normal[ridx]
    d = sgn * np.einsum("ij,ij->i", nrec, ron[qi])
    ok &= d > 0.0
    delta_r2 = 2.0 - 2.0 * d
    ok &= delta_r2 < maxangle * maxangle
    ck0 = point[qi] - rec.position[ridx]
    rad = rec.radius[ridx].astype(np.float64)
    dn = np.einsum("ij,ij->i", ck0, nrec)
    ok &= dn >= -cache.minarad * acc
    dt2 = (dn / rad[:, 0]) ** 2
    ok &= dt2 < acc * acc
    udir = rec.udir[ridx]
    vdir = np.cross(nrec, udir)
    u = np.einsum("ij,ij->i", ck0, udir)
    v = np.einsum("ij,ij->i", ck0, vdir)
    dt2 = dt2 + (u / rad[:, 0]) ** 2 + (v / rad[:, 1]) ** 2
    ok &= dt2 < acc * acc
    leaky = ok & (rec.corral[ridx] != 0)
    if leaky.any():
        li = np.flatnonzero(leaky)
        plug = cache._plug_leaks(ctx, rec.position[ridx[li]], nrec[li], point[qi[li]],
                                ron[qi[li]], rec.corral[ridx[li]], np.arctan2(v[li], u[li]))
        ok[li[plug]] = False
    # extrapolation with the gradients (extambient)
    gpos = rec.gpos[ridx].astype(np.float64)
    gdir = rec.gdir[ridx].astype(np.float64)
    ext = 1.0 + np.einsum("ij,ij->i", ck0, gpos[:, :1] * udir + gpos[:, 1:] * vdir)
    v1 = np.cross(nrec, rn[qi])
    ext += np.einsum("ij,ij->i", v1, gdir[:, :1] * udir + gdir[:, 1:] * vdir)
    ext = np.clip(ext, 0.05, 20.0)
    ok &= ext > 0.05
    hat = (1.0 - np.sqrt(np.maximum(delta_r2, 0.0)) / maxangle) * \
        (1.0 - np.sqrt(np.maximum(dt2, 0.0)) / acc)
    weight = np.where(ok, hat, 0.0)
    value = rec.value[ridx] * (ext * weight)[:, None]
    return weight, value


def combine(cache, pairs, own_w, own_c, n):
    """AmbientCache._combine over numpy arrays, one depth at a time."""
    kid_w = [np.zeros(len(q)) for q, _ in pairs]
    kid_c = [np.zeros((len(q), 3)) for q, _ in pairs]
    total_w = total_c = None
    for depth in range(len(pairs) - 1, -1, -1):
        q, keys = pairs[depth]
        child_size = cache.size / (1 << (depth + 1))
        enough = (kid_w[depth] >= 0.05) & (child_size * cache.accuracy > cache.minarad)
        total_w = kid_w[depth] + np.where(enough, 0.0, own_w[depth])
        total_c = kid_c[depth] + np.where(enough[:, None], 0.0, own_c[depth])
        if depth == 0:
            break
        # hand the totals to the parent pairs (query, parent node)
        pq, pkeys = pairs[depth - 1]
        d = depth - 1
        ix = (keys >> 38) & ((1 << 19) - 1)
        iy = (keys >> 19) & ((1 << 19) - 1)
        iz = keys & ((1 << 19) - 1)
        parent = node_key(np.full(len(q), d), ix >> 1, iy >> 1, iz >> 1)
        if d == 0:
            parent = np.zeros(len(q), np.int64)
        target = _pair_positions(cache, pq, pkeys, q, parent)
        m = len(pq)
        kid_w[d] += np.bincount(target, weights=total_w, minlength=m)
        for channel in range(3):
            kid_c[d][:, channel] += np.bincount(target, weights=total_c[:, channel],
                                                minlength=m)
    wsum = np.zeros(n)
    acol = np.zeros((n, 3))
    q0 = pairs[0][0]
    wsum[q0] = total_w
    acol[q0] = total_c
    return acol, wsum


def _pair_positions(cache, pq, pkeys, q, keys):
    """Positions in the pair list (pq, pkeys) of the pairs (q, keys), all present: each
    pair as one number, query x tree size + the node's rank among the tree's keys, and
    one search (the lists come in query, then key order; sorted here if not)."""
    size = len(cache._tree_keys)
    pair_id = pq * size + np.searchsorted(cache._tree_keys, pkeys)
    wanted = q * size + np.searchsorted(cache._tree_keys, keys)
    if len(pair_id) > 1 and (pair_id[1:] < pair_id[:-1]).any():
        order = np.argsort(pair_id, kind="stable")
        return order[np.searchsorted(pair_id[order], wanted)]
    return np.searchsorted(pair_id, wanted)
