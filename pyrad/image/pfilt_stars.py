"""pfilt's star patterns (-n, -s, -h): diffraction spikes from hot pixels (Radiance's pf2.c).

Every pixel at least as bright as the hot level gets ONE star point: a line through it whose
slope is ``tan(pi*(0.5 - (k+0.5)/npts))`` for a random ``k`` in [0, npts). Pixels along that
line (one scanline step of it, rounded toward zero as C's int conversion does) receive the hot
pixel's value, times ``sprdfact/d2`` beyond distance sqrt(sprdfact); the hot pixel itself gets
nothing. A picture with a bright area thus shows a star of up to 2*npts points.

The random ``k`` is Radiance's ``irandom(npts) = (random() * npts) >> 31`` with ``random()``
being the C library's ``lrand48()`` never seeded: the 48-bit linear congruential sequence
X' = (0x5DEECE66D X + 11) mod 2**48 from X = 0, returning the top 31 bits. Hot pixels draw in
file order (scanline by scanline), so pyrad's stars are Radiance's stars.
"""

from __future__ import annotations

import math

import numpy as np

FTINY = 1e-6
_LRAND_A = 0x5DEECE66D
_LRAND_C = 0xB
_LRAND_MASK = (1 << 48) - 1
_CHUNK_PIXELS = 1 << 22  # star pixels handled at once (bounded memory)


def lrand48_sequence(count: int, state: int = 0) -> np.ndarray:
    """The first ``count`` values of an unseeded lrand48() (glibc starts from state 0)."""
    out = np.empty(count, dtype=np.int64)
    # Jump-ahead in blocks: X_{n+k} = A_k X_n + C_k, computed for a block of k at once.
    block = min(count, 4096)
    mult = np.empty(block, dtype=object)
    add = np.empty(block, dtype=object)
    a, c = 1, 0
    for k in range(block):
        a, c = (a * _LRAND_A) & _LRAND_MASK, (c * _LRAND_A + _LRAND_C) & _LRAND_MASK
        mult[k], add[k] = a, c
    x = state
    for start in range(0, count, block):
        n = min(block, count - start)
        values = (mult[:n] * x + add[:n]) % (1 << 48)
        out[start:start + n] = (values >> 17).astype(np.int64)
        x = int(values[n - 1])
    return out


def star_slopes(count: int, npts: int) -> np.ndarray:
    """The slope of each hot pixel's star point, as float32 like pfilt's HOTPIX.slope."""
    k = (lrand48_sequence(count) * npts) >> 31
    angles = math.pi * (0.5 - (k + 0.5) / npts)
    return np.tan(angles).astype(np.float32)


def _c_int(values: np.ndarray) -> np.ndarray:
    """C's double -> int conversion on x86: truncation, INT_MIN when out of range."""
    out = np.full(values.shape, -(1 << 31), dtype=np.int64)
    ok = np.abs(values) < 2.0 ** 31
    out[ok] = np.trunc(values[ok]).astype(np.int64)
    return out


def star_patterns(pixels: np.ndarray, bright: np.ndarray, hot_level: float, npts: int,
                  sprdfact: float) -> np.ndarray:
    """The star light pass two adds to ``pixels`` (before exposure), float32 like the input."""
    yres, xres = pixels.shape[:2]
    hot_y, hot_x = np.nonzero((bright > 0) & (bright >= hot_level))
    stars = np.zeros((yres, xres, 3), dtype=np.float64)
    if hot_y.size == 0:
        return stars.astype(np.float32)
    slopes = star_slopes(hot_y.size, npts).astype(np.float64)
    values = pixels[hot_y, hot_x].astype(np.float64)
    rows = np.arange(yres)
    per_chunk = max(1, _CHUNK_PIXELS // (yres * 4))
    for start in range(0, hot_y.size, per_chunk):
        part = slice(start, start + per_chunk)
        _add_stars(stars, rows, hot_x[part], hot_y[part], slopes[part], values[part], sprdfact)
    return stars.astype(np.float32)


def _segments(rows, hx, hy, slope, xres):
    """Per (hot pixel, scanline): the x range [xmin, xmax] its star point covers (pf2.c)."""
    dy = rows[None, :] - hy[:, None]
    s = slope[:, None]
    steep_up = s > FTINY
    steep_down = s < -FTINY
    safe = np.where(steep_up | steep_down, s, 1.0)
    lo_off = np.where(steep_up, dy - 0.5, dy + 0.5) / safe + hx[:, None]
    hi_off = np.where(steep_up, dy + 0.5, dy - 0.5) / safe + hx[:, None]
    xmin = _c_int(lo_off)
    xmax = _c_int(hi_off)
    flat = ~(steep_up | steep_down)
    on_row = flat & (dy == 0)
    xmin = np.where(flat, np.where(on_row, 0, 1), xmin)
    xmax = np.where(flat, np.where(on_row, xres - 1, 0), xmax)
    return np.maximum(xmin, 0), np.minimum(xmax, xres - 1)


def _add_stars(stars, rows, hx, hy, slope, values, sprdfact) -> None:
    yres, xres = stars.shape[:2]
    xmin, xmax = _segments(rows, hx, hy, slope, xres)
    length = np.maximum(xmax - xmin + 1, 0).ravel()
    if length.sum() == 0:
        return
    seg = np.repeat(np.arange(length.size), length)
    within = np.arange(seg.size) - np.repeat(np.cumsum(length) - length, length)
    hot = seg // yres
    y = seg % yres
    x = xmin.ravel()[seg] + within
    d2 = (x - hx[hot]).astype(np.float64) ** 2 + (y - hy[hot]).astype(np.float64) ** 2
    with np.errstate(divide="ignore"):
        far = np.where(d2 > 0, sprdfact / np.where(d2 > 0, d2, 1.0), 0.0)
    weight = np.where(d2 > sprdfact, np.where(far < FTINY, 0.0, far),
                      np.where(d2 > FTINY, 1.0, 0.0))
    keep = weight > 0
    np.add.at(stars, (y[keep], x[keep]), values[hot[keep]] * weight[keep, None])
