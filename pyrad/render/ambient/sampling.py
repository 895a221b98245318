"""Hemisphere sampling for the ambient calculation: Radiance 6's ambcomp.c, over batches.

A batch of H hemispheres (one per shading point that needs a new ambient value) is sampled
at once. Each hemisphere gets n x n stratified, cosine-weighted divisions, n = sqrt(-ad x
weight) (at least 7 with the cache on, 1 with -aa 0), mapped from the square to the disk by
Shirley and Chiu's concentric map (Radiance's square2disk) and lifted onto the hemisphere
about the oriented unperturbed normal. All sample rays of all hemispheres with the same n are
traced together (nested ambient levels happen inside, through the materials). Then
(samp_hemi / ambsupersamp / getambdiffs) super-samples go to the divisions whose neighbours
differ most, and (doambient / ambHessian / eigenvectors / ambdirgrad / ambcorral) the
Hessian of the irradiance gives the record's anisotropic radii and axes, the form-factor
gradient the translational gradient, and the samples the rotational gradient.

Everything is arrays of shape (G, n, n) for the G hemispheres of one division count; the
only Python loops are over distinct division counts and, in the super-sampling budget,
over the n x n divisions (Radiance's sequential allocation, vectorized across hemispheres).

Differences from Radiance, deliberately: directions are jittered with numpy's generator
instead of Radiance's quasi-random multisamp() and its used-sample "trade lot" that avoids
near-coincident neighbours (ambcollision/trade_patchsamp); the sample distance is the first
hit's (Radiance's raydistance prefers the mirror distance behind a mostly-specular
surface); transmitted (back-side) ambient rays use pyrad's AMBIENT type (Radiance's TAMBIENT
does not start a new reflection level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pyrad.render.interaction import Shading
from pyrad.render.ambient.records import AVGREFL
from pyrad.render.rays import AMBIENT, distinct, intensity, spawn

FTINY = 1e-6
FHUGE = 1e10
MINADIV = 7            # least divisions per axis with the cache on
# Memory bounds (issue 12): a hemisphere has at most MAXADIV x MAXADIV divisions (-ad 1e8
# would otherwise ask for 1e8 samples of ~300 bytes each), the hemispheres of one call are
# sampled in batches of at most SAMPLE_BATCH first samples, and rays are traced TRACE_SLICE
# at a time. Calls within these sizes (renders at usual settings) run exactly as before.
MAXADIV = 1024
SAMPLE_BATCH = 1 << 20
TRACE_SLICE = 1 << 17
MINSDIST = 0.2
CIE = np.array([0.265074126, 0.670114631, 0.064811243])   # Radiance's pbright weights


def pbright(color: np.ndarray) -> np.ndarray:
    return color @ CIE


@dataclass
class HemisphereResult:
    """What doambient() returns for each of H hemispheres."""

    status: np.ndarray      # (H,) int: 0 failure, -1 value only, 1 value and gradients
    value: np.ndarray       # (H,3) the sum of division values times their coefficients
    uv: np.ndarray          # (H,2,3) tangent axes (eigenvectors of the Hessian)
    radius: np.ndarray      # (H,2)
    gpos: np.ndarray        # (H,2)
    gdir: np.ndarray        # (H,2)
    corral: np.ndarray      # (H,) uint32

    @classmethod
    def empty(cls, h: int) -> "HemisphereResult":
        return cls(np.zeros(h, np.int64), np.zeros((h, 3)), np.zeros((h, 2, 3)),
                   np.zeros((h, 2)), np.zeros((h, 2)), np.zeros((h, 2)),
                   np.zeros(h, np.uint32))


def division_count(ctx, rcol: np.ndarray, weight: np.ndarray, ray_weight: np.ndarray,
                   cached: bool) -> np.ndarray:
    """Radiance's samp_hemi(): divisions per axis (0: insignificant, no sampling)."""
    p = ctx.params
    d = intensity(rcol)
    wt = np.abs(weight).astype(np.float64)
    if not cached:
        # avoid ray termination: fewer divisions where each sample's weight would be tiny
        limit = d * 0.8 * ray_weight / (p.ambient_divisions * p.min_weight + 1e-20)
        wt = np.where(wt > limit, limit, wt)
    n = (np.sqrt(p.ambient_divisions * wt) + 0.5).astype(np.int64)
    n = np.maximum(n, MINADIV if cached else 1)
    return np.where(d <= FTINY, 0, _limited_divisions(n)), wt


_warned_divisions = False


def _limited_divisions(n: np.ndarray) -> np.ndarray:
    global _warned_divisions
    if n.size and n.max() > MAXADIV:
        if not _warned_divisions:
            _warned_divisions = True
            from pyrad.diagnostics import warn
            warn(f"ambient divisions reduced to {MAXADIV} x {MAXADIV} per hemisphere "
                 f"({int(n.max())} x {int(n.max())} asked for)")
        n = np.minimum(n, MAXADIV)
    return n


def square_to_disk(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shirley-Chiu concentric map of [0,1)^2 onto the unit disk (Radiance's square2disk)."""
    a = 2.0 * x - 1.0
    b = 2.0 * y - 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(a > -b, np.where(a > b, a, b), np.where(a < b, -a, -b))
        phi = np.where(a > -b,
                       np.where(a > b, (np.pi / 4) * (b / a), (np.pi / 4) * (2.0 - a / b)),
                       np.where(a < b, (np.pi / 4) * (4.0 + b / a),
                                np.where(b != 0.0, (np.pi / 4) * (6.0 - a / b), 0.0)))
    phi = np.nan_to_num(phi)
    r = r * 0.9999999999999
    return r * np.cos(phi), r * np.sin(phi)


def tangent_axes(rng, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A random unit tangent ux perpendicular to each normal, and uy = normal x ux
    (Radiance's getperpendicular(ux, onrm, 1))."""
    h = len(normal)
    ux = np.zeros((h, 3))
    todo = np.ones(h, bool)
    while todo.any():
        v = 0.5 - rng.random((int(todo.sum()), 3))
        v -= np.einsum("ij,ij->i", v, normal[todo])[:, None] * normal[todo]
        length = np.linalg.norm(v, axis=1)
        good = length > 1e-3
        idx = np.flatnonzero(todo)[good]
        ux[idx] = v[good] / length[good, None]
        todo[idx] = False
    return ux, np.cross(normal, ux)


# ----- tracing sample rays ------------------------------------------------------------------

def trace_samples(ctx, shading: Shading, rows: np.ndarray, directions: np.ndarray,
                  weight_coef: np.ndarray):
    """Trace one ambient ray per entry of ``rows`` (a shading row) in ``directions``.

    ``weight_coef`` (M,3) is the coefficient Radiance's rayorigin() sees (it sets the child's
    weight and decides -lw/-lr termination). Returns (ok (M,), value (M,3), distance (M,)):
    the ray's value times any Russian-roulette promotion factor (not times weight_coef)."""
    m = len(rows)
    parent = shading.rays.subset(rows).apart()
    p = ctx.params
    child = spawn(parent, shading.t[rows], AMBIENT, shading.point[rows], directions,
                  weight_coef, p.max_depth, p.min_weight, ctx.rng)
    ok = np.zeros(m, bool)
    value = np.zeros((m, 3))
    distance = np.full(m, FHUGE)
    if not len(child):
        return ok, value, distance
    index = child.slot
    ok[index] = True
    promotion = child.coef / np.where(weight_coef[index] > 0, weight_coef[index], 1.0)
    found = _first_hits(ctx, child)
    value[index] = found[0] * promotion
    distance[index] = found[1]
    return ok, value, distance


def _first_hits(ctx, rays):
    """Values and first-hit distances of rays, each traced once: the integrator shades
    the hits and the misses (distant sources, glow skies) in one work list."""
    hits = ctx.tracer.nearest(rays.origin, rays.direction, rays.tmax)
    ctx.ray_count += len(rays)
    distance = np.where(hits.hit, hits.t, FHUGE)
    return ctx.evaluate_traced(rays, hits), distance


# ----- the hemisphere calculation -------------------------------------------------------------

def sample_hemispheres(ctx, shading: Shading, normal: np.ndarray, rcol: np.ndarray,
                       weight: np.ndarray, cached: bool,
                       want_dirgrad: np.ndarray | None = None,
                       minarad: float = 0.0, maxarad: float = 1.0,
                       scene_size: float = 1.0) -> HemisphereResult:
    """Radiance's doambient() for H hemispheres.

    ``normal`` (H,3): the oriented unperturbed normal (onrm; already negated for the back
    side); ``rcol`` (H,3): the input colour (-aa 0: the material coefficient; cached: AVGREFL);
    ``weight`` (H,): Radiance's wt (sign ignored here). With ``cached`` radii, gradients and
    corral flags are computed; with -aa 0 only the rotational gradient where
    ``want_dirgrad``."""
    h = len(shading)
    result = HemisphereResult.empty(h)
    if h == 0:
        return result
    n, wt = division_count(ctx, rcol, weight, shading.rays.weight, cached)
    for batch in _hemisphere_batches(n):
        _sample_batch(ctx, shading, batch, normal, rcol, wt, cached, want_dirgrad, minarad,
                      maxarad, scene_size, result)
    return result


def _hemisphere_batches(n: np.ndarray) -> list[list[tuple[int, np.ndarray]]]:
    """The hemispheres as batches of (division count, rows) whose first samples number at
    most SAMPLE_BATCH (a single hemisphere may exceed it); one batch when all fit."""
    groups = [(int(ns), np.flatnonzero(n == ns)) for ns in distinct(n[n > 0])]
    if sum(ns * ns * len(rows) for ns, rows in groups) <= SAMPLE_BATCH:
        return [groups] if groups else []
    batches, current, size = [], [], 0
    for ns, rows in groups:
        per_batch = max(1, SAMPLE_BATCH // (ns * ns))
        for start in range(0, len(rows), per_batch):
            piece = rows[start:start + per_batch]
            if current and size + ns * ns * len(piece) > SAMPLE_BATCH:
                batches.append(current)
                current, size = [], 0
            current.append((ns, piece))
            size += ns * ns * len(piece)
    batches.append(current)
    return batches


def _sample_batch(ctx, shading, batch, normal, rcol, wt, cached, want_dirgrad, minarad,
                  maxarad, scene_size, result) -> None:
    # the first samples of every division count are traced as one batch (one work list)
    groups = [_GroupSamples(ctx, rows, ns, normal, rcol, cached) for ns, rows in batch]
    traced = _trace_in_slices(ctx, shading, np.concatenate([gs.rows for gs in groups]),
                              np.concatenate([gs.directions.reshape(-1, 3) for gs in groups]),
                              np.concatenate([gs.wc for gs in groups]))
    first = 0
    for gs in groups:
        part = slice(first, first + len(gs.rows))
        first = part.stop
        group = gs.group
        _finish_group(ctx, shading, gs, *(a[part] for a in traced), wt[group], cached,
                      None if want_dirgrad is None else want_dirgrad[group],
                      minarad, maxarad, scene_size, result)


def _trace_in_slices(ctx, shading, rows, directions, weight_coef):
    """trace_samples, TRACE_SLICE rays at a time (a traced ray holds ~1 kB while its
    children are shaded); one call when they fit, as at usual settings."""
    if len(rows) <= TRACE_SLICE:
        return trace_samples(ctx, shading, rows, directions, weight_coef)
    pieces = [trace_samples(ctx, shading, rows[k:k + TRACE_SLICE],
                            directions[k:k + TRACE_SLICE], weight_coef[k:k + TRACE_SLICE])
              for k in range(0, len(rows), TRACE_SLICE)]
    return tuple(np.concatenate(parts) for parts in zip(*pieces))


class _GroupSamples:
    """The first samples of the hemispheres with ``ns`` x ``ns`` divisions: one jittered
    direction per division (i rows (y), j columns (x)), about a random tangent frame."""

    def __init__(self, ctx, group, ns, normal, rcol, cached):
        g = len(group)
        self.group, self.ns = group, ns
        self.onrm = normal[group]
        self.acoef = rcol[group] / (ns * ns)                   # (g,3)
        self.ux, self.uy = tangent_axes(ctx.rng, self.onrm)
        jitter = ctx.rng.random((g, ns, ns, 2))
        i_idx = np.arange(ns)[None, :, None]
        j_idx = np.arange(ns)[None, None, :]
        sx, sy = square_to_disk((j_idx + jitter[..., 1]) / ns, (i_idx + jitter[..., 0]) / ns)
        self.directions = _lift(sx, sy, self.ux, self.uy, self.onrm)      # (g,ns,ns,3)
        self.rows = np.repeat(group, ns * ns)
        self.weight_coef = np.full((g, 3), AVGREFL) if cached else self.acoef
        self.wc = np.repeat(self.weight_coef, ns * ns, axis=0)


def _finish_group(ctx, shading, gs: _GroupSamples, ok, value, distance, wt, cached,
                  want_dirgrad, minarad, maxarad, scene_size, result: HemisphereResult) -> None:
    """doambient() after the first samples of one division count: super-samples, then the
    value, radii and gradients written into ``result``."""
    p = ctx.params
    group, ns, g = gs.group, gs.ns, len(gs.group)
    acoef, weight_coef, directions = gs.acoef, gs.weight_coef, gs.directions
    ux, uy, onrm = gs.ux, gs.uy, gs.onrm
    coef = np.repeat(acoef, ns * ns, axis=0)
    value = np.where(ok[:, None], value * coef, 0.0).reshape(g, ns, ns, 3)
    ok = ok.reshape(g, ns, ns)
    distance = distance.reshape(g, ns, ns)
    recip = np.where(ok, 1.0 / np.maximum(distance, FTINY), 0.0)
    clamp = 10.0 * scene_size + 1000.0
    origin = shading.point[group]
    points = origin[:, None, None, :] + directions * np.minimum(distance, clamp)[..., None]
    sampled = ok.reshape(g, -1).sum(axis=1)
    acol = value.reshape(g, -1, 3).sum(axis=1)
    status = np.where(sampled == 0, 0, np.where(sampled < ns * ns, -1, 1))
    # super-sampling where the divisions differ most
    # (at most SAMPLE_BATCH super-samples a hemisphere: the memory bound of -as)
    nss = np.minimum(p.ambient_supersamples * wt + 0.5, SAMPLE_BATCH).astype(np.int64)
    extra = (status == 1) & (sampled > MINADIV * MINADIV) & (nss >= 4 * ns)
    if extra.any():
        value = _supersample(ctx, shading, group, ns, extra, nss, value, recip, acoef,
                             weight_coef, ux, uy, onrm, cached)
        acol = value.reshape(g, -1, 3).sum(axis=1)
    result.value[group] = acol
    result.status[group] = np.where(status == 0, 0, -1)
    full = status == 1
    if cached:
        analyse = full & (ns >= MINADIV)
    else:
        analyse = full & (ns >= MINADIV) & want_dirgrad
    if not analyse.any():
        return
    a = np.flatnonzero(analyse)
    _analyse(ctx, group[a], ns, value[a], recip[a], points[a], origin[a], onrm[a], ux[a],
             uy[a], acol[a], wt[a], cached, minarad, maxarad, result)


def _lift(sx, sy, ux, uy, onrm):
    zd = np.sqrt(np.maximum(1.0 - sx * sx - sy * sy, 0.0))
    d = (sx[..., None] * ux[:, None, None, :] + sy[..., None] * uy[:, None, None, :]
         + zd[..., None] * onrm[:, None, None, :])
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


# ----- super-sampling (ambsupersamp, getambdiffs) ----------------------------------------------

def division_differences(value: np.ndarray, acoef: np.ndarray) -> np.ndarray:
    """Radiance's getambdiffs(): per-division variance estimates (g,ns,ns) from the squared
    brightness differences with the 8 neighbours, corrected for missing neighbours and
    blurred."""
    g, ns = value.shape[:2]
    normf = 1.0 / (pbright(acoef) + FTINY)[:, None, None]
    b = pbright(value)
    e = np.zeros((g, ns, ns))

    def pair(b0, b1):
        d2 = b0 - b1
        return d2 * d2 * normf / (b0 + b1 + FTINY)

    up = pair(b[:, 1:, :], b[:, :-1, :])          # (i,j) with (i-1,j)
    e[:, 1:, :] += up
    e[:, :-1, :] += up
    left = pair(b[:, :, 1:], b[:, :, :-1])        # (i,j) with (i,j-1)
    e[:, :, 1:] += left
    e[:, :, :-1] += left
    diag = pair(b[:, 1:, 1:], b[:, :-1, :-1])     # (i,j) with (i-1,j-1)
    e[:, 1:, 1:] += diag
    e[:, :-1, :-1] += diag
    corr = np.ones((ns, ns))
    corr[0, :] = corr[-1, :] = corr[:, 0] = corr[:, -1] = 6.0 / 5.0
    corr[0, 0] = corr[0, -1] = corr[-1, 0] = corr[-1, -1] = 6.0 / 3.0
    e *= corr
    out = np.zeros_like(e)
    inner = e[:, :-1, :-1]
    out[:, :-1, :-1] += 0.5 * inner + 0.125 * (e[:, :-1, 1:] + e[:, 1:, :-1])
    out[:, :-1, 1:] += 0.125 * inner
    out[:, 1:, :-1] += 0.125 * inner
    return out


def supersample_counts(rng, earr: np.ndarray, budget: np.ndarray) -> np.ndarray:
    """Radiance's ambsupersamp() budget: divisions in order, each getting its share of the
    remaining count in proportion to its share of the remaining variance (g,ns,ns)."""
    g = len(earr)
    flat = earr.reshape(g, -1)
    e2rem = flat.sum(axis=1)
    cnt = budget.astype(np.int64).copy()
    counts = np.zeros_like(flat, dtype=np.int64)
    live = np.ones(g, bool)
    for k in range(flat.shape[1]):
        live &= (e2rem > FTINY) & (cnt > 0)
        if not live.any():
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            want = (flat[:, k] / np.where(live, e2rem, 1.0) * cnt + rng.random(g))
        # an overflowing variance (a glow of 1e200) gives inf/nan shares: no super-samples
        # there, where a cast to int64 would make huge negative counts
        want = np.where(live & np.isfinite(want), np.floor(want), 0)
        want = np.clip(want, 0, cnt).astype(np.int64)
        take = np.minimum(want, cnt)
        counts[:, k] = take
        cnt -= take
        e2rem = e2rem - np.where(live, flat[:, k], 0.0)
    return counts.reshape(earr.shape)


def _supersample(ctx, shading, group, ns, extra, nss, value, recip, acoef, weight_coef,
                 ux, uy, onrm, cached):
    e = np.flatnonzero(extra)
    earr = division_differences(value[e], acoef[e])
    counts = supersample_counts(ctx.rng, earr, nss[e])       # (ge,ns,ns)
    total = counts.reshape(-1)
    if not total.sum():
        return value
    sums = np.zeros((len(e) * ns * ns, 3))
    good = np.zeros(len(e) * ns * ns, np.int64)
    near = np.zeros(len(e) * ns * ns)
    divisions = ns * ns
    for first, last in _runs_within(counts.reshape(len(e), -1).sum(axis=1), SAMPLE_BATCH):
        # one run and one batch at usual settings; runs bound the memory of ``cell``
        cell = np.repeat(np.arange(first * divisions, last * divisions),
                         total[first * divisions:last * divisions])   # flat (hemi, i, j)
        for start in range(0, len(cell), TRACE_SLICE):
            _supersample_batch(ctx, shading, group, ns, e, cell[start:start + TRACE_SLICE],
                               acoef, weight_coef, ux, uy, onrm, sums, good, near)
    # each division's value becomes the mean of its first and its good extra samples
    sub = value[e].reshape(-1, 3)
    merged = (sub + sums) / (1.0 + good)[:, None]
    value = value.copy()
    value[e] = merged.reshape(len(e), ns, ns, 3)
    # nearer distances replace the recorded reciprocal distance (the point stays the first)
    flat_recip = recip[e].reshape(-1)
    recip[e] = np.maximum(flat_recip, near).reshape(len(e), ns, ns)
    return value


def _runs_within(sizes: np.ndarray, budget: int) -> list[tuple[int, int]]:
    """Consecutive runs [first, last) of ``sizes`` each summing to at most ``budget`` (a
    run holds at least one element)."""
    runs, first, size = [], 0, 0
    for index, value in enumerate(sizes.tolist()):
        if index > first and size + value > budget:
            runs.append((first, index))
            first, size = index, 0
        size += value
    if len(sizes):
        runs.append((first, len(sizes)))
    return runs


def _supersample_batch(ctx, shading, group, ns, e, cell, acoef, weight_coef, ux, uy, onrm,
                       sums, good, near) -> None:
    """Trace the super-samples of divisions ``cell``; their values, counts and nearest
    reciprocal distances are added into ``sums``, ``good`` and ``near``."""
    hemi, rest = np.divmod(cell, ns * ns)
    i, j = np.divmod(rest, ns)
    jitter = ctx.rng.random((len(cell), 2))
    sx, sy = square_to_disk((j + jitter[:, 1]) / ns, (i + jitter[:, 0]) / ns)
    zd = np.sqrt(np.maximum(1.0 - sx * sx - sy * sy, 0.0))
    hg = e[hemi]
    d = sx[:, None] * ux[hg] + sy[:, None] * uy[hg] + zd[:, None] * onrm[hg]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ok, v, dist = trace_samples(ctx, shading, group[hg], d, weight_coef[hg])
    v = np.where(ok[:, None], v * acoef[hg], 0.0)
    np.add.at(sums, cell[ok], v[ok])
    good += np.bincount(cell[ok], minlength=len(good))
    np.maximum.at(near, cell[ok], 1.0 / np.maximum(dist[ok], FTINY))


# ----- Hessian, gradients, radii (ambHessian and friends) ----------------------------------------

def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def hessian_and_gradient(points, origin, onrm, single, recip):
    """ambHessian: Hessian (g,3,3) and displacement gradient (g,3) of g hemispheres, by the
    compiled kernel (pyrad.render.ambient.sampling_kernels, imported on first use; its numpy
    reference is sampling_reference.py). A grid of fewer than 2 x 2 samples has no triangles:
    both sums are empty."""
    if points.shape[1] < 2:
        return np.zeros((len(points), 3, 3)), np.zeros((len(points), 3))
    from pyrad.render.ambient import sampling_kernels
    return sampling_kernels.hessian_and_gradient(
        *(np.ascontiguousarray(a, np.float64) for a in (points, origin, onrm, single, recip)))


def eigen_radii(hess, ux, uy, maxarad):
    """Radiance's eigenvectors(): radii (g,2) and axes (g,2,3) from the Hessian projected onto
    the tangent plane; the smaller radius along the first axis."""
    a = np.einsum("gij,gj->gi", hess, ux)
    b = np.einsum("gij,gj->gi", hess, uy)
    h00, h01 = _dot(ux, a), _dot(ux, b)
    h10, h11 = _dot(uy, a), _dot(uy, b)
    bq = -(h00 + h11) * 0.5
    cq = h00 * h11 - h01 * h10
    disc = bq * bq - cq
    none = disc < -FTINY * FTINY
    double = ~none & (disc <= FTINY * FTINY)
    sq = np.sqrt(np.maximum(disc, 0.0))
    e0 = np.where(double, -bq, -bq - sq)
    e1 = np.where(double, -bq, -bq + sq)
    e0, e1 = np.abs(e0), np.abs(e1)
    bad = none | (e0 <= FTINY * FTINY) | (e1 <= FTINY * FTINY)
    big = np.maximum(e0, e1)
    small = np.minimum(e0, e1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ra = np.stack([np.sqrt(np.sqrt(4.0 / big)), np.sqrt(np.sqrt(4.0 / small))], axis=1)
    ra[bad] = maxarad
    uv = np.stack([ux, uy], axis=1)
    rotate = ~bad & (np.abs(h01) > FTINY)
    if rotate.any():
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = (small - h00) / h01
        xmag = np.sqrt(1.0 / (1.0 + slope * slope))
        vb = xmag[:, None] * ux + (slope * xmag)[:, None] * uy
        va = (slope * xmag)[:, None] * ux - xmag[:, None] * uy
        uv[rotate, 0] = va[rotate]
        uv[rotate, 1] = vb[rotate]
    return ra, uv


def direction_gradient(points, origin, onrm, single, uv):
    """Radiance's ambdirgrad(): rotational gradient (g,2)."""
    vd = points - origin[:, None, None, :]
    gfact = single / _dot(onrm[:, None, None, :], vd)
    s0 = -(_dot(uv[:, None, None, 1], vd) * gfact).sum(axis=(1, 2))
    s1 = (_dot(uv[:, None, None, 0], vd) * gfact).sum(axis=(1, 2))
    count = points.shape[1] * points.shape[2]
    return np.stack([s0, s1], axis=1) / count


def atan2a(v, u):
    """Radiance's atan2a (atan2 with atan2(0,0) = 0)."""
    return np.arctan2(v, u)


def corral_flags(ns, recip, points, origin, uv, r0, r1, minarad, ambacc):
    """Radiance's ambcorral(): flags of directions where a near occluder limits the record."""
    g = len(recip)
    flags = np.zeros(g, np.uint64)
    if ns < 8:
        return flags.astype(np.uint32)
    max_d = 1.0 / (minarad * ambacc + 0.001)
    ang_res = 0.5 * np.pi / ns
    ang_step = ang_res / (int(16 / np.pi * ang_res) + 1.01)
    lo, hi = ns >> 2, ns * 3 // 4
    avg_d = recip[:, lo:hi, lo:hi].sum(axis=(1, 2)) * 4.0 / (ns * ns)
    active = (avg_d * r0 < 1.0) & (avg_d < max_d)
    border = np.zeros((ns, ns), bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    d = recip[:, border]                               # (g,B)
    vec = points[:, border] - origin[:, None, :]
    u = _dot(vec, uv[:, None, 0])
    v = _dot(vec, uv[:, None, 1])
    inside = ((r0[:, None] ** 2 * u * u + r1[:, None] ** 2 * v * v) * d * d > u * u + v * v)
    use = active[:, None] & (d > FTINY) & (d < max_d) & inside
    ang = atan2a(v, u)
    a1 = ang - ang_res
    steps = int(math.floor((2 * ang_res) / ang_step)) + 2
    for k in range(steps):
        a = a1 + k * ang_step
        within = use & (a <= ang + ang_res)
        a = a + 2.0 * np.pi * (a < 0)
        bit = (16.0 / np.pi * a).astype(np.int64) & 63
        bits = np.where(within, np.left_shift(np.uint64(1), bit.astype(np.uint64)),
                        np.uint64(0))
        flags |= np.bitwise_or.reduce(bits, axis=1)
    return (flags & np.uint64(0xFFFFFFFF)).astype(np.uint32)


def _analyse(ctx, rows, ns, value, recip, points, origin, onrm, ux, uy, acol, wt, cached,
             minarad, maxarad, result: HemisphereResult) -> None:
    """doambient() after sampling: normalised single-channel values, Hessian radii,
    gradients, corral flags; writes status 1 rows of ``result``."""
    ambacc = ctx.params.ambient_accuracy
    mean = acol.mean(axis=1)
    lit = mean > FTINY
    dnorm = np.where(lit, 0.99 * (ns * ns) / np.where(lit, mean, 1.0), 0.0)
    k = np.where(lit, 0.01, 1.0)
    single = value.mean(axis=-1) * dnorm[:, None, None] + k[:, None, None]
    result.status[rows] = 1
    if not cached:
        uv = np.stack([ux, uy], axis=1)
        dg = direction_gradient(points, origin, onrm, single, uv)
        dg[~lit] = 0.0
        result.uv[rows] = uv
        result.gdir[rows] = dg
        return
    hess, grad = hessian_and_gradient(points, origin, onrm, single, recip)
    ra, uv = eigen_radii(hess, ux, uy, maxarad)
    pg = np.stack([_dot(grad, uv[:, 0]), _dot(grad, uv[:, 1])], axis=1)
    pg[~lit] = 0.0
    dg = direction_gradient(points, origin, onrm, single, uv)
    dg[~lit] = 0.0
    # scale and clamp the radii (doambient)
    with np.errstate(divide="ignore"):
        for axis in (0, 1):
            d = np.abs(pg[:, axis])
            over = lit & (ra[:, axis] * d > 1.0)
            ra[over, axis] = 1.0 / d[over]
    ra[:, 0] = np.where(lit & (ra[:, 0] > ra[:, 1]), ra[:, 1], ra[:, 0])
    small = ra[:, 0] < minarad
    ra[small, 0] = minarad
    ra[small, 1] = np.maximum(ra[small, 1], minarad)
    scale = 1.0 / np.sqrt(np.abs(wt))
    ra[:, 0] *= scale
    ra[:, 1] = np.minimum(ra[:, 1] * scale, 2.0 * ra[:, 0])
    over = ra[:, 1] > maxarad
    ra[over, 1] = maxarad
    ra[over, 0] = np.minimum(ra[over, 0], maxarad)
    corral = corral_flags(ns, recip, points, origin, uv, ra[:, 0] * ambacc,
                          ra[:, 1] * ambacc, minarad, ambacc)
    corral[~lit] = 0
    cap = pg[:, 0] ** 2 * ra[:, 0] ** 2 + pg[:, 1] ** 2 * ra[:, 1] ** 2
    big = cap > 1.0
    pg[big] /= np.sqrt(cap[big])[:, None]
    result.uv[rows] = uv
    result.radius[rows] = ra
    result.gpos[rows] = pg
    result.gdir[rows] = dg
    result.corral[rows] = corral
