"""Compiled (numba) kernels of pfilt's box and Gaussian filters and its first pass.

Each output pixel is computed the way Radiance's pf3.c computes it (dobox, dogauss): the input
pixels around its centre, rows outer, columns inner, summed in single precision like Radiance's
COLOR, the weight sum in double. The numpy code in pfilt_filters.py is the reference these are
tested against. Imported only when pfilt runs (numba's import costs about half a second);
``cache=True`` keeps the compiled code between runs; ``nogil`` lets two bands of output rows
run on two threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FTINY = 1e-6


@njit(cache=True, nogil=True)
def brightness_sum(colrs, steps, coef, xyz, hot_level, average_hot):  # pragma: no cover
    """pfilt's first pass over (n, width, 4) pixels: (sum of brightness, pixels counted).

    ``steps[e]`` is the float32 value of one mantissa step for exponent byte e (0 for e = 0).
    Brightness is CIE Y (``coef`` . rgb, or the Y of XYZ) of the decoded float32 pixel, in
    double; a pixel counts when it is above 0 and, unless ``average_hot``, below ``hot_level``.
    """
    total = 0.0
    count = 0
    for s in range(colrs.shape[0]):
        for x in range(colrs.shape[1]):
            e = np.int64(colrs[s, x, 3])
            if e == 0:
                continue
            f = steps[e]
            r = np.float64((np.float32(colrs[s, x, 0]) + np.float32(0.5)) * f)
            g = np.float64((np.float32(colrs[s, x, 1]) + np.float32(0.5)) * f)
            b = np.float64((np.float32(colrs[s, x, 2]) + np.float32(0.5)) * f)
            bright = g if xyz else coef[0] * r + coef[1] * g + coef[2] * b
            if bright > 0.0 and (average_hot or bright < hot_level):
                total += bright
                count += 1
    return total, count


@njit(cache=True, nogil=True)
def box_band(rows, row0, ylo, ycount, xlo, xcount, out):  # pragma: no cover - compiled
    """dobox for a band of output rows: ``rows`` holds input rows row0.. (float32, exposed).

    Output row r averages input rows ylo[r]..ylo[r]+ycount[r]-1, output column c input columns
    xlo[c].. (taken modulo the width: they leave the picture only when it wraps around).
    """
    xres = rows.shape[1]
    for r in range(out.shape[0]):
        for c in range(out.shape[1]):
            s0 = np.float32(0.0)
            s1 = np.float32(0.0)
            s2 = np.float32(0.0)
            for y in range(ylo[r] - row0, ylo[r] - row0 + ycount[r]):
                for k in range(xcount[c]):
                    x = xlo[c] + k
                    if x < 0:
                        x += xres
                    elif x >= xres:
                        x -= xres
                    s0 += rows[y, x, 0]
                    s1 += rows[y, x, 1]
                    s2 += rows[y, x, 2]
            n = ycount[r] * xcount[c]
            if n > 1:
                d = 1.0 / n
                out[r, c, 0] = np.float32(s0 * d)
                out[r, c, 1] = np.float32(s1 * d)
                out[r, c, 2] = np.float32(s2 * d)
            else:
                out[r, c, 0] = s0
                out[r, c, 1] = s1
                out[r, c, 2] = s2


@njit(cache=True, nogil=True)
def gauss_band(rows, row0, ycent, ky, dy2, yin, xcent, kx, dx2, xin, table,
               out):  # pragma: no cover - compiled
    """dogauss for a band of output rows: weights table[(int)(20 (dx^2 + dy^2) + .5)].

    ``dy2[r, i]``/``yin[r, i]``: squared distance (in filter radii) and validity of input row
    ycent[r] + ky[i] for output row r; likewise ``dx2``/``xin`` for columns (columns outside
    the picture are valid only when it wraps around, and then taken modulo the width: a
    filter wider than the picture, enlarging a narrow one, wraps around more than once).
    """
    xres = rows.shape[1]
    last = table.shape[0] - 1
    for r in range(out.shape[0]):
        for c in range(out.shape[1]):
            s0 = np.float32(0.0)
            s1 = np.float32(0.0)
            s2 = np.float32(0.0)
            wsum = 0.0
            for i in range(ky.shape[0]):
                if not yin[r, i]:
                    continue
                y = ycent[r] + ky[i] - row0
                for j in range(kx.shape[0]):
                    if not xin[c, j]:
                        continue
                    x = (xcent[c] + kx[j]) % xres  # a wide filter wraps more than once
                    index = min(np.int64(20.0 * (dy2[r, i] + dx2[c, j]) + 0.5), last)
                    w = table[index]
                    wsum += w
                    s0 += rows[y, x, 0] * w
                    s1 += rows[y, x, 1] * w
                    s2 += rows[y, x, 2] * w
            scale = 1.0 / (FTINY + wsum)
            out[r, c, 0] = np.float32(s0 * scale)
            out[r, c, 1] = np.float32(s1 * scale)
            out[r, c, 2] = np.float32(s2 * scale)
