"""Compiled (numba) kernel of colorpict's picture interpolation (PictureData.lookup).

Profiled on the tutorial's image-based lighting (-ab 1), looking up the probe for every
ambient sample that leaves the scene was the largest single stage of shading: the numpy
version (PictureData.lookup_numpy, the reference) gathers four neighbours per
row and evaluates all three branches of datavalue()'s step for each. This kernel takes one
branch per value with the same arithmetic, so both give identical numbers; the test checks it.

Imported on first use; the kernel compiles on first call (cached on disk).
"""

from __future__ import annotations

import numpy as np
from numba import njit

JIT = dict(cache=True, nogil=True)


@njit(**JIT)
def cell(coordinate, extent, count):
    """One value's cell index (C truncation, clamped) and pixel position (the reference's
    _grid_position)."""
    x = coordinate / extent * (count - 1)
    i = np.trunc(x)
    if i < 0.0:
        i = 0.0
    elif i > count - 2:
        i = float(count - 2)
    return int(i), x


@njit(**JIT)
def step(y0, y1, i, x):
    """datavalue()'s step between neighbours y0 (at i) and y1 (at i + 1), one value."""
    fi = float(i)
    if x > fi + 2:
        return (2 * y1 - y0) / (x - (fi - 1))
    if x < fi - 1:
        return (2 * y0 - y1) / (fi - x)
    return y0 * ((fi + 1) - x) + y1 * (x - fi)


@njit(**JIT)
def lookup(pixels, height, width, u, v):
    """Interpolated (N,3) values of ``pixels`` (rows from the bottom) at (u, v)."""
    rows, columns = pixels.shape[0], pixels.shape[1]
    out = np.empty((u.shape[0], 3))
    for k in range(u.shape[0]):
        iy, y = cell(v[k], height, rows)
        ix, x = cell(u[k], width, columns)
        for c in range(3):
            below = step(pixels[iy, ix, c], pixels[iy, ix + 1, c], ix, x)
            above = step(pixels[iy + 1, ix, c], pixels[iy + 1, ix + 1, c], ix, x)
            out[k, c] = step(below, above, iy, y)
    return out
