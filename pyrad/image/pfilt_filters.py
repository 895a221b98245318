"""pfilt's box and Gaussian filters (Radiance's pf3.c dobox and dogauss), vectorized.

Both filters compute each output pixel (r, c) from the input pixels around its centre
``(ycent[r], xcent[c])``. Pictures are in file order, float32 (yres, xres, 3).

Box: the input rows whose position maps into the output row (``-0.5 <= y_r*y - (r+.5) < 0.5``
when shrinking, the centre row alone when enlarging), inside a window of ``ybrad`` rows either
side of the centre; likewise for columns. The set is a product of a row range and a column
range, so the box is separable: sum rows, then columns, then divide by the count.

Gaussian: every input pixel within ``xrad``/``yrad`` of the centre, weighted by Radiance's
lookup table ``T[(int)(20*(dx*dx+dy*dy)+.5)]`` (exp(-s) in steps of 0.05, flat inside the
output pixel's own area), normalized by the sum of the weights. The table's quantization makes
the weight non-separable, so it is applied tap by tap: for each offset (ky, kx) from the centre,
one vectorized multiply-add over a band of output rows. When the output size divides the input
size exactly every output pixel sees the same weights at the same offsets, and the taps are
strided views of the input (no gathering, no per-pixel weights).

Work is done in bands of output rows (bounded memory), two bands at a time on two threads
(numpy releases the GIL inside its loops).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from pyrad.image.pfilt_base import FTINY, Geometry

CHECKRAD = 2.0  # pfilt.c: radius (in output pixels) over which the Gaussian is summed
BAND_BYTES = 24 << 20  # input held per band of output rows


def _workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def _bands(nrows: int, rows_per_band: int) -> list[tuple[int, int]]:
    step = max(1, rows_per_band)
    return [(r0, min(nrows, r0 + step)) for r0 in range(0, nrows, step)]


def _run_bands(function, bands) -> list:
    if len(bands) == 1 or _workers() == 1:
        return [function(band) for band in bands]
    with ThreadPoolExecutor(max_workers=_workers()) as pool:
        return list(pool.map(function, bands))


# ---------------------------------------------------------------------------------------------
# box
def box_ranges(cent: np.ndarray, n_in: int, ratio: float, brad: int,
               wrap: bool) -> tuple[np.ndarray, np.ndarray]:
    """For each output index: (first input index, count) of the pixels dobox averages.

    Indices may fall outside [0, n_in) only when ``wrap`` is set (they wrap around).
    """
    n_out = cent.size
    offsets = np.arange(2 * brad) + 1 - brad
    cand = cent[:, None] + offsets[None, :]
    if ratio < 1.0:
        d = ratio * cand - (np.arange(n_out)[:, None] + 0.5)
    else:
        d = (cand - cent[:, None]).astype(np.float64)
    valid = (d >= -0.5) & (d < 0.5)
    if not wrap:
        valid &= (cand >= 0) & (cand < n_in)
    count = valid.sum(axis=1)
    first = np.where(count > 0, cand[np.arange(n_out), np.argmax(valid, axis=1)], 0)
    return first, count


def box_filter(pixels: np.ndarray, g: Geometry) -> np.ndarray:
    """Radiance's default box filter over the whole picture."""
    ylo, ycount = box_ranges(g.ycent(), g.yres, g.y_r, g.ybrad, False)
    xlo, xcount = box_ranges(g.xcent(), g.xres, g.x_c, g.xbrad, g.wrap)
    rows_per_band = max(1, BAND_BYTES // max(1, pixels[0].nbytes * max(1, g.yres // g.nrows)))

    def band(rng: tuple[int, int]) -> np.ndarray:
        r0, r1 = rng
        return _box_band(pixels, ylo[r0:r1], ycount[r0:r1], xlo, xcount, g.xres)

    return np.concatenate(_run_bands(band, _bands(g.nrows, rows_per_band)), axis=0)


def _box_band(pixels, ylo, ycount, xlo, xcount, xres) -> np.ndarray:
    rowsum = np.zeros((ylo.size, xres, 3), dtype=np.float32)
    for j in range(int(ycount.max(initial=0))):
        use = np.flatnonzero(j < ycount)
        rowsum[use] += pixels[ylo[use] + j]
    total = np.zeros((ylo.size, xlo.size, 3), dtype=np.float32)
    for j in range(int(xcount.max(initial=0))):
        take = (xlo + j) % xres
        inside = (j < xcount).astype(np.float32)
        total += rowsum[:, take] * inside[None, :, None]
    count = ycount[:, None].astype(np.float64) * xcount[None, :]
    scale = np.where(count > 1, 1.0 / np.maximum(count, 1), 1.0)
    return (total * scale[..., None]).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# Gaussian
def gauss_table(g: Geometry, radius: float) -> np.ndarray:
    """pf3.c initmask: exp(-0.05 i), flat at exp(-d) for i*0.05 <= d (float32)."""
    size = int(444 * CHECKRAD * CHECKRAD)
    d = g.x_c * g.y_r * 0.25 / (radius * radius)
    s = np.arange(size) * 0.05
    return np.where(s <= d, np.exp(-d), np.exp(-s)).astype(np.float32)


def lookgauss(table: np.ndarray, s: np.ndarray) -> np.ndarray:
    """pf3.c lookgauss: table[(int)(20*s + .5)] (beyond the table: its last, ~0, entry)."""
    index = (20.0 * s + 0.5).astype(np.int64)
    np.minimum(index, table.size - 1, out=index)
    return table[index]


def _taps(cent, n_in, ratio, radius, rad_taps):
    """Offsets, squared distances (output pixel units / radius) and validity of each tap."""
    offsets = np.arange(-rad_taps, rad_taps + 1)
    pos = cent[:, None] + offsets[None, :]
    out_index = np.arange(cent.size)[:, None]
    dist = (ratio * (pos + 0.5) - (out_index + 0.5)) / radius
    inside = (pos >= 0) & (pos < n_in)
    return offsets, dist * dist, inside


def _is_regular(cent: np.ndarray, dist2: np.ndarray) -> bool:
    """True when every output pixel sees the same distances at the same offsets."""
    if cent.size < 2:
        return True
    steps = np.diff(cent)
    return bool(np.all(steps == steps[0]) and steps[0] > 0 and np.all(dist2 == dist2[0]))


def gaussian_filter(pixels: np.ndarray, g: Geometry, radius: float) -> np.ndarray:
    """Radiance's -r Gaussian filter (dogauss) over the whole picture."""
    xrad = int(CHECKRAD * radius / g.x_c + 1)
    yrad = int(CHECKRAD * radius / g.y_r + 1)
    table = gauss_table(g, radius)
    xcent, ycent = g.xcent(), g.ycent()
    kx, dx2, xin = _taps(xcent, g.xres, g.x_c, radius, xrad)
    ky, dy2, yin = _taps(ycent, g.yres, g.y_r, radius, yrad)
    xvalid = np.ones_like(xin) if g.wrap else xin
    regular = _is_regular(xcent, dx2) and _is_regular(ycent, dy2)

    in_rows_per_out = max(1.0, g.yres / g.nrows)
    row_bytes = (g.xres + 2 * xrad) * 3 * 4
    rows_per_band = max(1, int(BAND_BYTES / (row_bytes * in_rows_per_out)))

    def band(rng: tuple[int, int]) -> np.ndarray:
        r0, r1 = rng
        padded, base = _padded_band(pixels, ycent[r0] - yrad, ycent[r1 - 1] + yrad + 1,
                                    xrad, g.wrap)
        ys = ycent[r0:r1] - base
        if regular:
            return _gauss_regular(padded, ys, xcent + xrad, ky, kx, dy2[r0], dx2[0],
                                  yin[r0:r1], xvalid, table)
        return _gauss_general(padded, ys, xcent + xrad, ky, kx, dy2[r0:r1], dx2,
                              yin[r0:r1], xvalid, table)

    return np.concatenate(_run_bands(band, _bands(g.nrows, rows_per_band)), axis=0)


def _padded_band(pixels, y0, y1, xpad, wrap) -> tuple[np.ndarray, int]:
    """Channel planes (3, y1-y0, xres+2*xpad) of input rows y0..y1-1; outside rows are zero.

    Columns beyond the edges are zero, or the picture's other edge when it wraps around.
    """
    yres, xres = pixels.shape[:2]
    planes = np.zeros((3, y1 - y0, xres + 2 * xpad), dtype=np.float32)
    a, b = max(0, y0), min(yres, y1)
    if b > a:
        planes[:, a - y0:b - y0, xpad:xpad + xres] = pixels[a:b].transpose(2, 0, 1)
        if wrap and xpad > 0:
            idx = np.arange(-xpad, 0) % xres
            planes[:, a - y0:b - y0, :xpad] = pixels[a:b, idx].transpose(2, 0, 1)
            idx = np.arange(xres, xres + xpad) % xres
            planes[:, a - y0:b - y0, xpad + xres:] = pixels[a:b, idx].transpose(2, 0, 1)
    return planes, y0


def _finish(acc: np.ndarray, wsum: np.ndarray) -> np.ndarray:
    """dogauss's last step: the weighted sum times 1/(FTINY + sum of weights), as float32."""
    scale = 1.0 / (FTINY + wsum)
    return (acc * scale[None]).astype(np.float32).transpose(1, 2, 0)


def _gauss_regular(planes, ys, xs, ky, kx, dy2, dx2, yin, xvalid, table) -> np.ndarray:
    """Same weights for every output pixel: each tap is a strided view times a constant."""
    weights = lookgauss(table, dy2[:, None] + dx2[None, :]).astype(np.float64)
    nr, nc = ys.size, xs.size
    sy = int(ys[1] - ys[0]) if nr > 1 else 1
    sx = int(xs[1] - xs[0]) if nc > 1 else 1
    acc = np.zeros((3, nr, nc), dtype=np.float32)
    tmp = np.empty_like(acc)
    for i, oy in enumerate(ky):
        rows = slice(int(ys[0] + oy), int(ys[0] + oy) + sy * (nr - 1) + 1, sy)
        for j, ox in enumerate(kx):
            w = weights[i, j]
            if w == 0.0:
                continue
            cols = slice(int(xs[0] + ox), int(xs[0] + ox) + sx * (nc - 1) + 1, sx)
            np.multiply(planes[:, rows, cols], np.float32(w), out=tmp)
            acc += tmp
    wsum = yin.astype(np.float64) @ weights @ xvalid.astype(np.float64).T
    return _finish(acc, wsum)


def _gauss_general(planes, ys, xs, ky, kx, dy2, dx2, yin, xvalid, table) -> np.ndarray:
    """Per-pixel weights: for each tap, gather the input pixels and their table weights."""
    nr, nc = ys.size, xs.size
    acc = np.zeros((3, nr, nc), dtype=np.float32)
    wsum = np.zeros((nr, nc), dtype=np.float64)
    xmask = xvalid.astype(np.float32)
    ymask = yin.astype(np.float32)
    for i, oy in enumerate(ky):
        rows = planes[:, ys + oy, :]
        for j, ox in enumerate(kx):
            w = lookgauss(table, dy2[:, i, None] + dx2[None, :, j])
            w *= ymask[:, i, None]
            w *= xmask[None, :, j]
            wsum += w
            acc += rows[:, :, xs + ox] * w[None]
    return _finish(acc, wsum)


# ---------------------------------------------------------------------------------------------
# compiled filters, streaming input rows band by band
#
# ``rows(lo, hi)`` gives the exposed input rows lo..hi-1 as float32 (hi-lo, xres, 3); it is
# called from two threads at once. Only the rows a band of output rows needs are converted, so
# the float picture never exists whole.
STREAM_BAND_BYTES = 6 << 20  # float input rows per band


def _stream_bands(g: Geometry, rows, kernel, first_row, last_row, sink=None):
    """Run ``kernel(band_rows, row0, r0, r1, out_band)`` over bands of output rows.

    ``first_row(r)`` / ``last_row(r)``: the input rows output row r reads (inclusive range).
    Without ``sink`` the whole output is returned; with it, ``sink(r0, out_band)`` gets the
    bands in order as they are done and only a few bands are ever held (issue 12: a
    20000 x 20000 output took 8 GB).
    """
    in_rows_per_out = max(1.0, g.yres / g.nrows)
    row_bytes = max(g.xres, g.ncols) * 3 * 4
    rows_per_band = max(1, int(STREAM_BAND_BYTES / (row_bytes * in_rows_per_out)))
    bands = _bands(g.nrows, rows_per_band)
    out = np.empty((g.nrows, g.ncols, 3), dtype=np.float32) if sink is None else None

    def band(rng: tuple[int, int]) -> np.ndarray:
        r0, r1 = rng
        lo = max(0, first_row(r0))
        hi = min(g.yres, max(lo, last_row(r1 - 1) + 1))
        target = out[r0:r1] if out is not None else \
            np.empty((r1 - r0, g.ncols, 3), dtype=np.float32)
        kernel(rows(lo, hi), lo, r0, r1, target)
        return target

    if sink is None:
        _run_bands(band, bands)
        return out
    step = _workers()
    for first in range(0, len(bands), step):
        group = bands[first:first + step]
        for (r0, _), done in zip(group, _run_bands(band, group)):
            sink(r0, done)
    return None


def compiled_box_filter(rows, g: Geometry, sink=None, kernels=None):
    """box_filter with pfilt_jit's kernel (or pfilt_numpy's, the same sums), summing in
    Radiance's order."""
    if kernels is None:
        from pyrad.image import pfilt_jit as kernels

    ylo, ycount = box_ranges(g.ycent(), g.yres, g.y_r, g.ybrad, False)
    xlo, xcount = box_ranges(g.xcent(), g.xres, g.x_c, g.xbrad, g.wrap)
    ylo, ycount = ylo.astype(np.int64), ycount.astype(np.int64)
    xlo, xcount = xlo.astype(np.int64), xcount.astype(np.int64)

    def kernel(band_rows, row0, r0, r1, out_band):
        kernels.box_band(band_rows, row0, ylo[r0:r1], ycount[r0:r1], xlo, xcount, out_band)

    return _stream_bands(g, rows, kernel, lambda r: int(ylo[r]),
                         lambda r: int(ylo[r] + max(ycount[r], 1) - 1), sink)


def compiled_gaussian_filter(rows, g: Geometry, radius: float, sink=None, kernels=None):
    """gaussian_filter with pfilt_jit's kernel (or pfilt_numpy's, the same sums): per-pixel
    table weights, any size ratio."""
    if kernels is None:
        from pyrad.image import pfilt_jit as kernels

    xrad = int(CHECKRAD * radius / g.x_c + 1)
    yrad = int(CHECKRAD * radius / g.y_r + 1)
    table = gauss_table(g, radius)
    xcent, ycent = g.xcent(), g.ycent()
    kx, dx2, xin = _taps(xcent, g.xres, g.x_c, radius, xrad)
    ky, dy2, yin = _taps(ycent, g.yres, g.y_r, radius, yrad)
    xvalid = np.ones_like(xin) if g.wrap else xin

    def kernel(band_rows, row0, r0, r1, out_band):
        kernels.gauss_band(band_rows, row0, ycent[r0:r1], ky, dy2[r0:r1], yin[r0:r1],
                             xcent, kx, dx2, xvalid, table, out_band)

    return _stream_bands(g, rows, kernel, lambda r: int(ycent[r] - yrad),
                         lambda r: int(ycent[r] + yrad), sink)
