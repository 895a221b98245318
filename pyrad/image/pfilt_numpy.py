"""pfilt_jit's kernels in numpy, for pictures too small to pay for numba's start-up.

Each function takes the arguments of its namesake in pfilt_jit.py and gives bit-identical
results: every output pixel sums the same terms in the same order and precision (rows outer,
columns inner, single precision like Radiance's COLOR, the weight sum in double). The loops run
over the filter's taps, each one vectorized over all output pixels of the band; a tap outside
an output pixel's set adds an exact zero. The first pass sums brightness in file order
(``np.cumsum`` adds sequentially, as the compiled loop does).
"""

from __future__ import annotations

import numpy as np

FTINY = 1e-6


def brightness_sum(colrs, steps, coef, xyz, hot_level, average_hot) -> tuple[float, int]:
    """pfilt_jit.brightness_sum: (sum of brightness, pixels counted) over (n, width, 4)."""
    e = colrs[..., 3].reshape(-1)
    rgb = colrs[..., :3].reshape(-1, 3).astype(np.float32)
    rgb += np.float32(0.5)
    rgb *= steps[e][:, None]
    value = rgb.astype(np.float64)
    if xyz:
        bright = value[:, 1]
    else:
        bright = coef[0] * value[:, 0] + coef[1] * value[:, 1] + coef[2] * value[:, 2]
    counted = (e != 0) & (bright > 0.0)
    if not average_hot:
        counted &= bright < hot_level
    chosen = bright[counted]
    total = float(np.cumsum(chosen)[-1]) if chosen.size else 0.0
    return total, int(chosen.size)


def _wrapped(x: np.ndarray, xres: int) -> np.ndarray:
    """Column indices taken back into the picture once, as the kernels do."""
    x = np.where(x < 0, x + xres, x)
    return np.where(x >= xres, x - xres, x)


def box_band(rows, row0, ylo, ycount, xlo, xcount, out) -> None:
    """pfilt_jit.box_band: output row r averages input rows ylo[r]..ylo[r]+ycount[r]-1,
    output column c input columns xlo[c]..xlo[c]+xcount[c]-1 (modulo the width)."""
    nrows, xres = rows.shape[0], rows.shape[1]
    total = np.zeros((out.shape[0], out.shape[1], 3), dtype=np.float32)
    for j in range(int(ycount.max(initial=0))):
        ys = np.clip(ylo - row0 + j, 0, max(nrows - 1, 0))
        yuse = j < ycount
        band = rows[ys]
        for k in range(int(xcount.max(initial=0))):
            xs = np.clip(_wrapped(xlo + k, xres), 0, xres - 1)
            xuse = k < xcount
            if yuse.all() and xuse.all():      # every output pixel takes this tap
                total += band[:, xs]
                continue
            use = yuse[:, None] & xuse[None, :]
            total += np.where(use[..., None], band[:, xs], np.float32(0.0))
    n = ycount[:, None] * xcount[None, :]
    scaled = (total.astype(np.float64) * (1.0 / np.maximum(n, 1))[..., None]).astype(np.float32)
    out[...] = np.where((n > 1)[..., None], scaled, total)


def gauss_band(rows, row0, ycent, ky, dy2, yin, xcent, kx, dx2, xin, table, out) -> None:
    """pfilt_jit.gauss_band: weights table[(int)(20 (dx^2 + dy^2) + .5)] for every input
    pixel within the filter's taps, the weighted sum over the sum of the weights."""
    nrows, xres = rows.shape[0], rows.shape[1]
    last = table.shape[0] - 1
    acc = np.zeros((out.shape[0], out.shape[1], 3), dtype=np.float32)
    wsum = np.zeros((out.shape[0], out.shape[1]), dtype=np.float64)
    for i in range(ky.shape[0]):
        ys = np.clip(ycent + ky[i] - row0, 0, max(nrows - 1, 0))
        band = rows[ys]
        for j in range(kx.shape[0]):
            xs = (xcent + kx[j]) % xres
            use = yin[:, i, None].astype(bool) & xin[None, :, j].astype(bool)
            index = np.minimum((20.0 * (dy2[:, i, None] + dx2[None, :, j]) + 0.5)
                               .astype(np.int64), last)
            w = np.where(use, table[index], np.float32(0.0))
            wsum += w
            acc += np.where(use[..., None], band[:, xs] * w[..., None], np.float32(0.0))
    scale = 1.0 / (FTINY + wsum)
    out[...] = (acc.astype(np.float64) * scale[..., None]).astype(np.float32)
