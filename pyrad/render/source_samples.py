"""Where shadow rays aim: Radiance's source sampling (srcsamp.c nextssamp, flatpart, cylpart;
source.c srcray), vectorized over every (hit point, source) pair at once.

With -ds > 0 a flat source (polygon, disc) seen from closer than its size over -ds is split in
halves, recursively, along its longer size vector, until each part is small enough for its
distance (at most 64 parts; Radiance's flt_partit); a cylinder is split along its axis
(cyl_partit); spheres and distant sources are never split. The split threshold scales with the
ray's weight, so dim rays get fewer parts. Each part gets one sample: its centre, moved by
-dj times a uniform offset within the part when -dj > 0. Parts are numbered in Radiance's order
(lower half before upper half, depth first).

Each sample carries the solid angle Radiance gives it: the part's fraction of the source, times
the cosine at the source surface for flat sources (the projected area), times ss2 / d^2 (or
times the solid angle for distant sources). Circular sources sampled in several parts have
their square sample grid pulled in to the circle (Radiance's trim). Samples whose projected
size is below 1e-4 of the part (seen edge-on or from behind) are dropped, as are samples beyond
a glow's radius and outside a spotlight's cone; a spotlight's solid angle follows its focus
distance (the length of its direction vector).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.render.source_shapes import CIRCULAR, CYLINDER, DISTANT, FLAT, FTINY, PROX, SPOT

MAXSPART = 64
FHUGE = 1e10
CIRCLE_TRIM = 1.12837917          # 2/sqrt(pi): undoes setflatss()'s square of equal area
SPHERE_TRIM = 1.0 / 0.7236        # undoes sphsetsrc()'s cube
CYLINDER_INSIDE = 1.365           # cylpart's "extended cylinder" factor


@dataclass
class SourceTable:
    """All sources as arrays (S rows), Radiance's SRCREC fields."""
    sloc: np.ndarray        # (S,3)
    ss: np.ndarray          # (S,3,3)
    ss2: np.ndarray         # (S,)
    srad: np.ndarray        # (S,)
    flags: np.ndarray       # (S,) int
    prox: np.ndarray        # (S,) glow radius (inf: no proximity limit)
    spot_aim: np.ndarray    # (S,3) unit spotlight direction
    spot_size: np.ndarray   # (S,) spotlight cone solid angle
    spot_flen: np.ndarray   # (S,) focus distance behind the source
    sampled: np.ndarray     # (S,) bool: not SKIP


@dataclass
class Samples:
    """M source samples, ordered by hit row, then source, then part."""
    row: np.ndarray         # (M,) index of the hit point
    source: np.ndarray      # (M,) source index
    direction: np.ndarray   # (M,3) unit, from the hit point toward the sample
    distance: np.ndarray    # (M,) FHUGE for distant sources
    omega: np.ndarray       # (M,) solid angle the sample stands for
    parts: np.ndarray       # (M,) parts of its source at this point (Radiance's si.np)

    def __len__(self) -> int:
        return len(self.row)


def sample_sources(table: SourceTable, origins: np.ndarray, weight: np.ndarray,
                   size_ratio: float, jitter: float, rng: np.random.Generator,
                   sources: np.ndarray | None = None) -> Samples:
    """Every sample of every source for every origin (nextssamp + srcray in a batch)."""
    n = len(origins)
    active = np.flatnonzero(table.sampled) if sources is None else np.asarray(sources)
    row = np.repeat(np.arange(n), len(active))
    src = np.tile(active, n)
    row, src = _drop_out_of_reach(table, origins, row, src)
    parts = _partition(table, origins, weight, row, src, size_ratio)
    return _place_samples(table, origins, row, src, parts, jitter, rng)


def _drop_out_of_reach(table, origins, row, src):
    """srcskip: a glow's sphere of influence (radius + size) does not reach the point."""
    local_prox = (table.flags[src] & (PROX | DISTANT)) == PROX
    if not local_prox.any():
        return row, src
    d2 = ((origins[row] - table.sloc[src]) ** 2).sum(axis=1)
    reach = table.prox[src] + table.srad[src]
    keep = ~local_prox | (d2 <= reach * reach)
    return row[keep], src[keep]


@dataclass
class _Parts:
    pair: np.ndarray        # (L,) index into the (row, src) pairs
    center: np.ndarray      # (L,3) int part centre, units of 1/MAXSPART
    size: np.ndarray        # (L,3) int part size, units of 1/MAXSPART
    count: np.ndarray       # (L,) number of parts of its pair


def _partition(table, origins, weight, row, src, size_ratio) -> _Parts:
    """The parts of each (row, src) pair. Only flat sources and cylinders can be split
    (and skipped, from behind or inside), so only their pairs are examined; every other
    pair is one whole part."""
    p = len(row)
    keep = np.ones(p, bool)
    split = np.zeros(p, bool)
    du2 = dv2 = None
    if size_ratio > FTINY:
        flags = table.flags[src]
        shaped = np.flatnonzero((flags & (FLAT | CYLINDER)) != 0)
        if len(shaped):
            keep_s, split_s, du2, dv2 = _split_tests(table, origins, weight, row[shaped],
                                                     src[shaped], flags[shaped], size_ratio)
            keep[shaped], split[shaped] = keep_s, split_s
            du2_all, dv2_all = np.zeros(p), np.zeros(p)
            du2_all[shaped], dv2_all[shaped] = du2, dv2
            du2, dv2 = du2_all, dv2_all
    whole = np.flatnonzero(keep & ~split)
    divided = np.flatnonzero(split & keep)
    if not len(divided):
        leaf_pair = whole
        center = np.zeros((len(whole), 3), np.int64)
        size = np.full((len(whole), 3), MAXSPART, np.int64)
    else:
        ds = src[divided]
        pair, center, size = _split_parts(origins[row[divided]], table.sloc[ds],
                                          table.ss[ds, 0], table.ss[ds, 1], du2[divided],
                                          dv2[divided], np.ones(len(divided), bool))
        # whole pairs are one part each; a stable sort by pair keeps each divided pair's
        # parts in Radiance's order
        leaf_pair = np.concatenate([divided[pair], whole])
        center = np.concatenate([center, np.zeros((len(whole), 3), np.int64)])
        size = np.concatenate([size, np.full((len(whole), 3), MAXSPART, np.int64)])
        order = np.argsort(leaf_pair, kind="stable")
        leaf_pair, center, size = leaf_pair[order], center[order], size[order]
    count = np.bincount(leaf_pair, minlength=p)[leaf_pair]
    return _Parts(leaf_pair, center, size, count)


def _split_tests(table, origins, weight, row, src, flags, size_ratio):
    """For pairs with a flat or cylindrical source: (kept, to be split, du2, dv2).

    flatpart: a flat source seen from behind gives nothing; a part is small enough once
    it is farther than 2 * weight / -ds times each of its half-sizes. cylpart: a point
    inside the (extended) cylinder sees nothing; near enough, the cylinder is split along
    its axis."""
    p = len(row)
    flat = (flags & FLAT) != 0
    cyl = (flags & CYLINDER) != 0
    rel = origins[row] - table.sloc[src]
    keep = ~(flat & (np.einsum("ij,ij->i", rel, table.ss[src, 2]) <= 0.0))
    split = flat.copy()
    du2 = np.zeros(p)
    dv2 = np.full(p, -np.inf)
    scale = (2.0 * weight[row] / size_ratio) ** 2
    u, v = table.ss[src, 0], table.ss[src, 1]
    du2 = np.where(flat, scale * np.einsum("ij,ij->i", u, u), du2)
    dv2 = np.where(flat, scale * np.einsum("ij,ij->i", v, v), dv2)
    if cyl.any():
        u2 = np.einsum("ij,ij->i", u, u)
        along = np.einsum("ij,ij->i", rel, u)
        with np.errstate(divide="ignore", invalid="ignore"):
            across2 = np.einsum("ij,ij->i", rel, rel) - along * along / np.where(
                u2 > 0, u2, 1)
        rad2 = CYLINDER_INSIDE * np.einsum("ij,ij->i", v, v)
        inside = cyl & (across2 <= rad2)
        keep &= ~inside
        safe2 = u2 * 4.0 * weight[row] ** 2 / size_ratio ** 2
        whole = cyl & ((across2 <= 4 * rad2) | (np.einsum("ij,ij->i", rel, rel) >= safe2))
        du2 = np.where(cyl, safe2, du2)
        dv2 = np.where(cyl, -np.inf, dv2)
        split |= cyl & ~whole
    return keep, split, du2, dv2


def _split_parts(ro, cent, u, v, du2, dv2, split):
    """flt_partit / cyl_partit for all pairs at once, level by level.

    Returns (pair, centre, size) of the leaf parts, sorted by pair then depth-first order."""
    k = len(ro)
    if k == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64)
    pair = np.arange(k)
    center = np.zeros((k, 3), np.int64)
    size = np.full((k, 3), MAXSPART, np.int64)
    key = np.zeros(k, np.int64)
    depth = np.zeros(k, np.int64)
    mp = np.full(k, MAXSPART, np.int64)
    done_pair, done_center, done_size, done_order = [], [], [], []
    open_ = split.copy()
    cent = cent.copy()
    while True:
        d2 = ((ro - cent) ** 2).sum(axis=1)
        leaf = ~open_ | (mp < 2) | ((d2 >= du2) & (d2 >= dv2))
        if leaf.any():
            done_pair.append(pair[leaf])
            done_center.append(center[leaf])
            done_size.append(size[leaf])
            done_order.append(key[leaf] << (7 - depth[leaf]))
        go = ~leaf
        if not go.any():
            break
        ro, cent, u, v, du2, dv2 = ro[go], cent[go], u[go], v[go], du2[go], dv2[go]
        pair, center, size, key, depth, mp = (pair[go], center[go], size[go], key[go],
                                              depth[go], mp[go])
        along_u = du2 > dv2
        half = np.where(along_u[:, None], 0.5 * u, 0.5 * v)
        u = np.where(along_u[:, None], half, u)
        v = np.where(along_u[:, None], v, half)
        du2 = np.where(along_u, du2 * 0.25, du2)
        dv2 = np.where(along_u, dv2, dv2 * 0.25)
        axis = np.where(along_u, 0, 1)
        m = np.arange(len(pair))
        size = size.copy()
        size[m, axis] //= 2
        low_center, high_center = center.copy(), center.copy()
        low_center[m, axis] -= size[m, axis]
        high_center[m, axis] += size[m, axis]
        ro, u, v, du2, dv2 = (np.concatenate([a, a]) for a in (ro, u, v, du2, dv2))
        cent = np.concatenate([cent - half, cent + half])
        center = np.concatenate([low_center, high_center])
        size = np.concatenate([size, size])
        pair = np.concatenate([pair, pair])
        key = np.concatenate([2 * key, 2 * key + 1])
        depth = np.concatenate([depth, depth]) + 1
        mp = np.concatenate([mp, mp]) // 2
        open_ = np.ones(len(pair), bool)
    pair = np.concatenate(done_pair)
    order = np.lexsort((np.concatenate(done_order), pair))
    return pair[order], np.concatenate(done_center)[order], np.concatenate(done_size)[order]


def _place_samples(table, origins, row, src, parts: _Parts, jitter, rng) -> Samples:
    row, src = row[parts.pair], src[parts.pair]
    flags = table.flags[src]
    flat = (flags & FLAT) != 0
    distant = (flags & DISTANT) != 0
    size = parts.size.astype(np.float64)
    vpos = parts.center / MAXSPART
    if jitter > FTINY:
        offset = 1.0 - 2.0 * rng.random((len(row), 3))
        offset[flat, 2] = 0.0
        vpos = vpos + jitter * offset * size / MAXSPART
    vpos = _trim_circular(vpos, flags, parts.count, jitter)
    if len(src) and src.min() == src.max():      # one source: no (M,3,3) gather
        target = table.sloc[src[0]] + vpos @ table.ss[src[0]]
    else:
        target = table.sloc[src] + np.einsum("mi,mij->mj", vpos, table.ss[src])
    all_distant = bool(distant.all())
    direction = target if all_distant else \
        np.where(distant[:, None], target, target - np.take(origins, row, axis=0))
    dist = np.sqrt(np.einsum("ij,ij->i", direction, direction))
    ok = dist > 0.0
    direction = direction / np.where(ok, dist, 1.0)[:, None]
    frac = np.where(flat, size[:, 0] * size[:, 1] / MAXSPART ** 2,
                    size[:, 0] * size[:, 1] * size[:, 2] / MAXSPART ** 3)
    dom = frac if not flat.any() else \
        np.where(flat, -np.einsum("ij,ij->i", table.ss[src, 2], direction) * frac, frac)
    cyl = (flags & CYLINDER) != 0
    if cyl.any():
        u = table.ss[src, 0]
        along = np.einsum("ij,ij->i", direction, u)
        form = np.sqrt(np.maximum(1.0 - along * along / np.einsum("ij,ij->i", u, u), 0.0))
        dom = np.where(cyl, form * size[:, 0] / MAXSPART, dom)
    ss2 = table.ss2[src]
    if all_distant:
        omega = dom * ss2
        dist = np.full(len(dist), FHUGE)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            omega = np.where(distant, dom * ss2, dom * ss2 / np.where(ok, dist, 1.0) ** 2)
        ok &= distant | (dom > 1e-4)
        dist = np.where(distant, FHUGE, dist)
        # srcray: glow radius
        ok &= distant | ((flags & PROX) == 0) | (dist <= table.prox[src])
    # srcray: spotlight cone
    spot = (flags & SPOT) != 0
    if spot.any():
        cos_aim = np.einsum("ij,ij->i", table.spot_aim[src], direction)
        ok &= ~spot | (table.spot_size[src] >= 2 * np.pi * (1.0 + cos_aim))
        focus = dist + table.spot_flen[src]
        omega = np.where(spot & ~distant, omega * dist ** 2 / focus ** 2, omega)
    if ok.all():
        return Samples(row, src, direction, dist, omega, parts.count)
    keep = np.flatnonzero(ok)
    return Samples(row[keep], src[keep], direction[keep], dist[keep], omega[keep],
                   parts.count[keep])


def _trim_circular(vpos, flags, count, jitter):
    """Pull square/cubic sample grids in to the disc or sphere (nextssamp's 'trim')."""
    circular = ((flags & CIRCULAR) != 0) & ((count > 1) | (jitter > 0.7))
    if not circular.any():
        return vpos
    vpos = vpos.copy()
    sel = np.flatnonzero(circular)
    p = vpos[sel]
    planar = (flags[sel] & (FLAT | DISTANT)) != 0
    trim = np.empty_like(p)
    trim[:, 0] = CIRCLE_TRIM * np.sqrt(1.0 - 0.5 * p[:, 1] ** 2)
    trim[:, 1] = CIRCLE_TRIM * np.sqrt(1.0 - 0.5 * p[:, 0] ** 2)
    trim[:, 2] = 0.0
    sq = p ** 2
    total = sq.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ball = np.where(total > FTINY * FTINY,
                        SPHERE_TRIM * np.sqrt(sq.max(axis=1) / np.where(total > 0, total, 1)),
                        0.0)
    trim = np.where(planar[:, None], trim, ball[:, None])
    vpos[sel] = p * trim
    return vpos
