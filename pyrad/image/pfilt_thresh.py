"""pfilt -m: the Gaussian filter that limits any input pixel's influence (Radiance's pf3.c).

Instead of gathering, this filter scatters: every input pixel is spread over the output pixels
around the output pixel it falls in, with a Gaussian whose width multiplier ``m`` is chosen per
input pixel so that the pixel contributes at most about ``-m frac`` of any output pixel
(pickfilt). How much a pixel stands out is judged against the neighbourhood's grey level:
``greybar`` is the box-filtered brightness of the output grid, and ``ringsum[i]``/``ringwt[i]``
are its sums and counts over rings of radius i (in output pixels) around the output pixel.

Vectorized over input pixels: pickfilt's iterative search runs for all pixels of a chunk at once
(each pixel stops when Radiance's loop would), and the spreading (sumans) is done per spread size
``ksiz`` with one scatter-add per offset.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.image.pfilt_base import FTINY, Geometry, brightness
from pyrad.image.pfilt_filters import CHECKRAD, box_filter, box_ranges, gauss_table, lookgauss

THRESHRAD = 5.0  # pfilt.c: maximum sample spread in output pixels (times the radius)
RSCA = 1.13  # pf3.c: square-radius multiplier, sqrt(4/pi)
TEPS = 0.2  # threshold proximity goal
REPS = 0.1  # radius proximity goal
_CHUNK = 1 << 18  # input pixels processed at once


def normalized_table(g: Geometry, radius: float) -> np.ndarray:
    """initmask with -m: the Gaussian table scaled so the filter integrates to x_c*y_r."""
    table = gauss_table(g, radius)
    d = g.x_c * g.y_r * 0.25 / (radius * radius)
    total = math.pi * d * math.exp(-d)  # the flat top
    r = math.sqrt(d) + 0.05
    while r <= RSCA * CHECKRAD:
        total += 0.1 * 2.0 * math.pi * r * math.exp(-r * r)
        r += 0.1
    factor = g.x_c * g.y_r / (radius * radius * total)
    return (table * factor).astype(np.float32)


def ring_sums(grey: np.ndarray, orad: int, wrap: bool) -> tuple[np.ndarray, np.ndarray]:
    """Sums and counts of ``grey`` over rings 0..orad around every output pixel.

    Added in Radiance's order (rows, then columns, of the offsets) in float32, as dothresh.
    """
    nrows, ncols = grey.shape
    sums = np.zeros((orad + 1, nrows, ncols), dtype=np.float32)
    counts = np.zeros((orad + 1, nrows, ncols), dtype=np.int32)
    rows = np.arange(nrows)
    cols = np.arange(ncols)
    for dr in range(-orad, orad + 1):
        src_r = rows + dr
        rin = (src_r >= 0) & (src_r < nrows)
        for dc in range(-orad, orad + 1):
            dist2 = dr * dr + dc * dc
            if dist2 > orad * orad:
                continue
            ring = int(math.sqrt(dist2))
            src_c = cols + dc
            cin = np.ones(ncols, bool) if wrap else (src_c >= 0) & (src_c < ncols)
            src_c = src_c % ncols
            mask = rin[:, None] & cin[None, :]
            shifted = grey[np.clip(src_r, 0, nrows - 1)][:, src_c]
            sums[ring] += np.where(mask, shifted, np.float32(0))
            counts[ring] += mask
    return sums, counts


def pick_filter(p0, rsum, rwt, radius, orad, thresh, table) -> np.ndarray:
    """pickfilt for many pixels: the multiplier m of each pixel's Gaussian width."""
    n = p0.size
    m = np.ones(n)
    lim0 = np.ones(n)
    lim1 = np.full(n, orad / radius / CHECKRAD)
    active = np.ones(n, dtype=bool)
    g0 = float(table[0])
    for _ in range(int(4.0 / TEPS)):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        mi = m[idx]
        count = np.minimum((RSCA * CHECKRAD * radius * mi + 0.5).astype(np.int64), orad)
        avg = np.zeros(idx.size)
        wsum = np.zeros(idx.size)
        for i in range(orad - 1, -1, -1):
            t = (i + 0.5) / (mi * radius)
            w = lookgauss(table, t * t).astype(np.float64)
            use = i < count
            avg += np.where(use, w * rsum[idx, i], 0.0)
            wsum += np.where(use, w * rwt[idx, i], 0.0)
        zero_avg = avg < 1e-20
        m[idx[zero_avg]] = 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            avg = avg / wsum
            ratio = p0[idx] / avg
        denom = mi * mi / g0 - ratio
        go_wide = ~zero_avg & (denom <= FTINY)
        stop_wide = go_wide & (mi >= lim1[idx] - REPS)
        jump = go_wide & ~stop_wide
        m[idx[jump]] = lim1[idx[jump]]
        rest = ~zero_avg & ~go_wide
        with np.errstate(divide="ignore", invalid="ignore"):
            num = np.abs(ratio - 1.0)
            t = num / denom
        below = t <= thresh
        stop = np.where(below,
                        (mi <= lim0[idx] + REPS) | ((thresh - t) / thresh <= TEPS),
                        (mi >= lim1[idx] - REPS) | ((t - thresh) / thresh <= TEPS))
        step = rest & ~stop
        active[idx[zero_avg | stop_wide | (rest & stop)]] = False
        s = idx[step]
        old = mi[step]
        new = np.sqrt(g0 * (num[step] / thresh + ratio[step]))
        shrink = new < old
        new = np.where(shrink & (new <= lim0[s] + FTINY), 0.5 * (lim0[s] + old), new)
        new = np.where(~shrink & (new >= lim1[s] - FTINY), 0.5 * (lim1[s] + old), new)
        lim1[s] = np.where(shrink, old, lim1[s])
        lim0[s] = np.where(shrink, lim0[s], old)
        m[s] = new
    return m


def threshold_filter(pixels: np.ndarray, g: Geometry, radius: float, thresh: float,
                     xyz: bool) -> np.ndarray:
    """Radiance's -m filter (dothresh/pickfilt/sumans) over the whole picture."""
    orad = int(CHECKRAD * THRESHRAD * radius + 1)
    table = normalized_table(g, radius)
    grey = brightness(box_filter(pixels, g), xyz).astype(np.float32)
    rsum, rwt = ring_sums(grey, orad, g.wrap)
    ylo, ycount = box_ranges(g.ycent(), g.yres, g.y_r, g.ybrad, False)
    xlo, xcount = box_ranges(g.xcent(), g.xres, g.x_c, g.xbrad, g.wrap)
    # (output column, input column) pairs of every box, then all (row, column) pairs.
    col_out = np.repeat(np.arange(g.ncols), xcount)
    col_in = np.repeat(xlo, xcount) + _within(xcount)
    row_out = np.repeat(np.arange(g.nrows), ycount)
    row_in = np.repeat(ylo, ycount) + _within(ycount)
    out = np.zeros((g.nrows, g.ncols, 3), dtype=np.float64)
    rows_per_chunk = max(1, _CHUNK // max(1, col_out.size))
    for start in range(0, row_out.size, rows_per_chunk):
        rr = slice(start, start + rows_per_chunk)
        r = np.repeat(row_out[rr], col_out.size)
        py = np.repeat(row_in[rr], col_out.size)
        c = np.tile(col_out, row_out[rr].size)
        px = np.tile(col_in, row_out[rr].size)
        pval = pixels[py, px % g.xres]
        p0 = brightness(pval, xyz)
        m = pick_filter(p0, rsum[:, r, c].T, rwt[:, r, c].T, radius, orad, thresh, table)
        _spread(out, pval, px, py, r, c, m, g, radius, orad, table)
    return out.astype(np.float32)


def _within(counts: np.ndarray) -> np.ndarray:
    """0..count-1 for each count, concatenated."""
    return np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)


def _spread(out, pval, px, py, rc, cc, m, g: Geometry, radius, orad, table) -> None:
    """sumans for many input pixels: add each, Gaussian-spread and normalized, to ``out``."""
    pc = g.x_c * (px + 0.5)
    pr = g.y_r * (py + 0.5)
    ksiz = np.minimum((CHECKRAD * m * radius + 1).astype(np.int64), orad)
    for k in np.unique(ksiz):
        sel = np.flatnonzero(ksiz == k)
        k = int(k)
        mr = m[sel] * radius
        offsets = np.arange(-k, k + 1)
        r = rc[sel, None, None] + offsets[None, :, None]  # (n, 2k+1, 1)
        c = cc[sel, None, None] + offsets[None, None, :]  # (n, 1, 2k+1)
        dy = (pr[sel, None, None] - (r + 0.5)) / mr[:, None, None]
        dx = (pc[sel, None, None] - (c + 0.5)) / mr[:, None, None]
        w = lookgauss(table, dx * dx + dy * dy).astype(np.float64)
        rin = (r >= 0) & (r < g.nrows)
        cin = np.ones_like(c, dtype=bool) if g.wrap else (c >= 0) & (c < g.ncols)
        inside = rin & cin
        w = np.where(inside, w, 0.0)
        norm = 1.0 / w.sum(axis=(1, 2))
        if g.x_c < 1.0:
            norm *= g.x_c
        if g.y_r < 1.0:
            norm *= g.y_r
        share = (w * norm[:, None, None]).reshape(sel.size, -1)
        rr = np.broadcast_to(r, w.shape).reshape(sel.size, -1)
        cw = np.broadcast_to(c % g.ncols, w.shape).reshape(sel.size, -1)
        keep = inside.reshape(sel.size, -1) if not g.wrap else np.broadcast_to(
            rin, w.shape).reshape(sel.size, -1)
        n_idx, o_idx = np.nonzero(keep)
        contrib = pval[sel][n_idx].astype(np.float64) * share[n_idx, o_idx][:, None]
        np.add.at(out, (rr[n_idx, o_idx], cw[n_idx, o_idx]), contrib)
