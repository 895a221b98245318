"""Compiled (numba) kernels for RGBE run-length scanlines: the fast path of pyrad/image/rgbe.py.

Run-length decoding is sequential (each token's length says where the next one starts), so
numpy can only do it scanline by scanline with many small array operations; these kernels walk
the bytes directly, as Radiance's freadcolrs/fwritecolrs do, and release the GIL.

This module imports numba, which with the first cached kernel takes about 0.4 s, so rgbe.py
imports it only for pictures of at least rgbe.COMPILED_MIN_PIXELS pixels (smaller ones are
coded by rgbe_numpy.py); ``cache=True`` keeps the compiled code between runs. Tests check that
these kernels, rgbe_numpy and the numpy reference of rgbe_reference.py give identical bytes.

``decode_scanlines`` returns one of rgbe.py's error codes; rgbe.py turns them into messages.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pyrad.image.rgbe_base import (  # noqa: F401  (mantissa_steps: callers take it from here too)
    LENGTH_MISMATCH,
    MAXELEN,
    MINELEN,
    MINRUN,
    OK,
    PLANE_OVERRUN,
    SCAN_OVERRUN,
    TRUNCATED,
    mantissa_steps,
)


@njit(cache=True, nogil=True)
def decode_scanlines(buf, pos, out, last):  # pragma: no cover - compiled
    """Decode ``out.shape[0]`` scanlines from ``buf`` at ``pos`` into ``out`` (n, scanlen, 4).

    ``last`` is the previous scanline's last pixel (old-style runs may repeat it); it is
    updated. Returns (position after the data, scanlines done, error code).
    """
    nscans, width = out.shape[0], out.shape[1]
    size = buf.shape[0]
    rle_ok = MINELEN <= width <= MAXELEN
    for s in range(nscans):
        new_style = False
        if rle_ok:
            if pos + 4 > size:
                return pos, s, TRUNCATED
            if buf[pos] == 2 and buf[pos + 1] == 2 and (buf[pos + 2] & 0x80) == 0:
                if ((np.int64(buf[pos + 2]) << 8) | np.int64(buf[pos + 3])) != width:
                    return pos, s, LENGTH_MISMATCH
                new_style = True
        if new_style:
            pos += 4
            for plane in range(4):
                j = 0
                while j < width:
                    if pos >= size:
                        return pos, s, TRUNCATED
                    code = np.int64(buf[pos])
                    if code > 128:
                        count = code - 128
                        if j + count > width:
                            return pos, s, PLANE_OVERRUN if plane < 3 else SCAN_OVERRUN
                        if pos + 1 >= size:
                            return pos, s, TRUNCATED
                        value = buf[pos + 1]
                        for k in range(count):
                            out[s, j + k, plane] = value
                        pos += 2
                    else:
                        if j + code > width:
                            return pos, s, PLANE_OVERRUN if plane < 3 else SCAN_OVERRUN
                        if pos + 1 + code > size:
                            return pos, s, TRUNCATED
                        for k in range(code):
                            out[s, j + k, plane] = buf[pos + 1 + k]
                        pos += 1 + code
                    j += count if code > 128 else code
        else:
            # flat pixels; "1 1 1 n" repeats the previous pixel n << shift times, the shift
            # growing by 8 for each such marker directly after another.
            j = 0
            shift = 0
            while j < width:
                if pos + 4 > size:
                    return pos, s, TRUNCATED
                r, g, b, e = buf[pos], buf[pos + 1], buf[pos + 2], buf[pos + 3]
                pos += 4
                if r == 1 and g == 1 and b == 1:
                    repeat = np.int64(e) << min(shift, 40)
                    repeat = min(repeat, width - j)
                    for k in range(repeat):
                        for c in range(4):
                            out[s, j + k, c] = last[c]
                    j += repeat
                    shift += 8
                else:
                    out[s, j, 0] = r
                    out[s, j, 1] = g
                    out[s, j, 2] = b
                    out[s, j, 3] = e
                    for c in range(4):
                        last[c] = out[s, j, c]
                    j += 1
                    shift = 0
        for c in range(4):
            last[c] = out[s, width - 1, c]
    return pos, nscans, OK


@njit(cache=True, nogil=True)
def encode_scanlines(colrs, out):  # pragma: no cover - compiled
    """Run-length encode (n, width, 4) uint8 pixels into ``out``; returns the bytes used.

    The token choices are fwritecolrs's: for each byte plane, look for the next run of at least
    MINRUN equal bytes (runs counted in chunks of at most 127); the bytes before it go out as a
    short run when they are 2 or 3 equal bytes, else as literal tokens of at most 128 bytes.
    ``out`` must hold 4 + 4 * (width + width // 128 + 1) bytes per scanline.
    """
    nscans, width = colrs.shape[0], colrs.shape[1]
    o = 0
    for s in range(nscans):
        out[o] = 2
        out[o + 1] = 2
        out[o + 2] = width >> 8
        out[o + 3] = width & 0xFF
        o += 4
        for plane in range(4):
            j = 0
            while j < width:
                # the next run long enough to be written as a run
                beg = j
                cnt = 0
                while beg < width:
                    cnt = 1
                    while cnt < 127 and beg + cnt < width and \
                            colrs[s, beg + cnt, plane] == colrs[s, beg, plane]:
                        cnt += 1
                    if cnt >= MINRUN:
                        break
                    beg += cnt
                gap = beg - j
                if 1 < gap < MINRUN:
                    same = True
                    for k in range(j + 1, beg):
                        if colrs[s, k, plane] != colrs[s, j, plane]:
                            same = False
                            break
                    if same:
                        out[o] = 128 + gap
                        out[o + 1] = colrs[s, j, plane]
                        o += 2
                        j = beg
                while j < beg:
                    n = min(beg - j, 128)
                    out[o] = n
                    o += 1
                    for k in range(n):
                        out[o + k] = colrs[s, j + k, plane]
                    o += n
                    j += n
                if cnt >= MINRUN:
                    out[o] = 128 + cnt
                    out[o + 1] = colrs[s, beg, plane]
                    o += 2
                    j = beg + cnt
    return o


@njit(cache=True, nogil=True)
def colrs_to_float(colrs, steps, scale, out):  # pragma: no cover - compiled
    """Radiance's colr_color for (n, width, 4) pixels, times per-channel float32 ``scale``.

    ``steps`` is :func:`mantissa_steps`: (m + 0.5) * steps[e] is the pixel's float32 value.
    """
    nscans, width = colrs.shape[0], colrs.shape[1]
    for s in range(nscans):
        for x in range(width):
            e = np.int64(colrs[s, x, 3])
            if e == 0:
                for c in range(3):
                    out[s, x, c] = np.float32(0.0)
            else:
                f = steps[e]
                for c in range(3):
                    v = (np.float32(colrs[s, x, c]) + np.float32(0.5)) * f
                    out[s, x, c] = v * scale[c]
