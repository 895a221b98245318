"""Radiance's 4-byte pixels (RGBE/XYZE) and their run-length scanlines, vectorized with numpy.

A pixel is three 8-bit mantissas and a shared exponent (Radiance's COLR). Encoding follows
Radiance's setcolr exactly: the largest component ``d`` gives ``frexp(d) -> (m, e)``; each
component is truncated to ``int(c * 2**(8-e))`` and the exponent byte is ``e + 128``; values
at or below 1e-32 become all zeros. Decoding follows colr_color: ``(mantissa + 0.5) * 2**(E-136)``,
so decode(encode(x)) is within one mantissa step of x and encode(decode(p)) == p.

Scanlines are stored one of three ways (Radiance's color.c):
* new-style run-length: ``2 2 hi lo`` (hi/lo = scanline length), then each of the four byte
  planes as tokens: ``128+n v`` (a run of n copies of v) or ``n v1..vn`` (n literal bytes);
  used for scanline lengths 8..32767;
* flat: 4 bytes per pixel;
* old-style runs inside flat data: a pixel ``1 1 1 n`` repeats the previous pixel n times
  (consecutive such pixels count in higher bytes).
The writer produces exactly the bytes Radiance's fwritecolrs produces; the reader accepts all
three forms.

Run-length coding is sequential by nature (each token's length says where the next starts).
Pictures of at least ``COMPILED_MIN_PIXELS`` pixels are coded by rgbe_jit.py's numba kernels,
which walk the bytes as Radiance does; smaller ones by rgbe_numpy.py (plain Python token by
token, numpy), because numba's import and the loading of its cached kernels (about 0.4 s) cost
more than such a picture takes to code without them. Both give identical bytes and pixels.
rgbe_reference.py decodes the same in numpy another way: the reference both are tested against.
"""

from __future__ import annotations

import numpy as np

from pyrad.errors import PyradError
from pyrad.image.rgbe_base import (  # noqa: F401  (this module's public names)
    COLXS,
    COMPILED_MIN_PIXELS,
    LENGTH_MISMATCH,
    MAXELEN,
    MINELEN,
    MINRUN,
    OK,
    PLANE_OVERRUN,
    SCAN_OVERRUN,
    TRUNCATED,
    compiled_for,
    mantissa_steps,
)


def kernels(pixels: int):
    """The kernels module for a picture of ``pixels`` pixels: rgbe_jit (imports numba) or
    rgbe_numpy; colrs_to_float has the same arguments in both (decode_scanlines takes a
    numpy array in rgbe_jit, the bytes in rgbe_numpy)."""
    if compiled_for(pixels):
        from pyrad.image import rgbe_jit

        return rgbe_jit
    from pyrad.image import rgbe_numpy

    return rgbe_numpy


# ---------------------------------------------------------------------------------------------
# pixels
def float_to_rgbe(values: np.ndarray) -> np.ndarray:
    """(..., 3) floats -> (..., 4) uint8 exactly as Radiance's setcolr.

    Radiance's colors are floats, so values are taken as float32; scaling by a power of two is
    exact there, giving the same bytes as setcolr's double arithmetic. NaN and negative values
    become 0; values beyond the exponent byte's range (>= 2**127) saturate.
    """
    v = np.asarray(values, dtype=np.float32)
    peak = np.maximum(np.maximum(v[..., 0], v[..., 1]), v[..., 2])
    if not np.isfinite(peak).all() or np.isnan(v).any():
        v = np.nan_to_num(v, nan=0.0, posinf=np.finfo(np.float32).max, neginf=0.0)
        peak = np.maximum(np.maximum(v[..., 0], v[..., 1]), v[..., 2])
    _, exponent = np.frexp(peak)
    np.clip(exponent, -110, 127, out=exponent)  # 2**127 and up saturate; tiny ones are zeroed
    scale = np.ldexp(np.float32(1.0), (8 - exponent).astype(np.int32)).astype(np.float32)
    mantissa = v * scale[..., None]
    np.maximum(mantissa, 0.0, out=mantissa)
    np.minimum(mantissa, 255.0, out=mantissa)
    out = np.empty(v.shape[:-1] + (4,), dtype=np.uint8)
    out[..., :3] = mantissa  # truncation toward zero, as C's float -> unsigned char
    out[..., 3] = exponent + COLXS
    out[peak <= 1e-32] = 0
    return out


def rgbe_to_float(colr: np.ndarray) -> np.ndarray:
    """(..., 4) uint8 -> (..., 3) float32 as Radiance's colr_color ((m + 0.5) * 2**(E-136))."""
    colr = np.asarray(colr, dtype=np.uint8)
    if colr.ndim == 3 and compiled_for(colr.shape[0] * colr.shape[1]):
        # large pictures: compiled (no temporaries), the same float32 arithmetic
        from pyrad.image import rgbe_jit

        out = np.empty(colr.shape[:-1] + (3,), dtype=np.float32)
        rgbe_jit.colrs_to_float(np.ascontiguousarray(colr), mantissa_steps(),
                                np.ones(3, dtype=np.float32), out)
        return out
    exp = colr[..., 3].astype(np.int32)
    scale = np.ldexp(np.float32(1.0), exp - (COLXS + 8)).astype(np.float32)
    scale = np.where(exp == 0, np.float32(0.0), scale)
    rgb = colr[..., :3].astype(np.float32) + np.float32(0.5)
    rgb *= scale[..., None]
    return rgb


# ---------------------------------------------------------------------------------------------
# writing scanlines
def encode_scanlines(colrs: np.ndarray) -> bytes:
    """(nscans, scanlen, 4) uint8 -> the bytes Radiance's fwritecolrs writes for each scanline."""
    nscans, scanlen = colrs.shape[:2]
    if scanlen < MINELEN or scanlen > MAXELEN:
        return np.ascontiguousarray(colrs, dtype=np.uint8).tobytes()
    if not compiled_for(nscans * scanlen):
        from pyrad.image import rgbe_numpy

        return rgbe_numpy.encode_scanlines(colrs)
    from pyrad.image import rgbe_jit

    colrs = np.ascontiguousarray(colrs, dtype=np.uint8)
    out = np.empty(nscans * (4 + 4 * (scanlen + scanlen // 128 + 1)), dtype=np.uint8)
    used = rgbe_jit.encode_scanlines(colrs, out)
    return out[:used].tobytes()


# ---------------------------------------------------------------------------------------------
# reading scanlines
class ScanlineDecoder:
    """Decodes the scanlines of one picture's pixel data, a block of scanlines at a time
    (compiled for a picture of at least COMPILED_MIN_PIXELS pixels)."""

    def __init__(self, data: bytes | memoryview, offset: int, scanlen: int, nscans: int,
                 name: str):
        self.data = data
        self.buf = np.frombuffer(data, dtype=np.uint8)
        self.pos = offset
        self.scanlen = scanlen
        self.nscans = nscans
        self.done = 0
        self.name = name
        self._last = np.zeros(4, dtype=np.uint8)

    def read(self, count: int) -> np.ndarray:
        """The next ``count`` scanlines as (count, scanlen, 4) uint8."""
        count = min(count, self.nscans - self.done)
        out = np.empty((count, self.scanlen, 4), dtype=np.uint8)
        if compiled_for(self.scanlen * self.nscans):
            from pyrad.image import rgbe_jit  # walks a numpy view of the bytes

            result = rgbe_jit.decode_scanlines(self.buf, self.pos, out, self._last)
        else:
            from pyrad.image import rgbe_numpy  # slices the bytes themselves

            result = rgbe_numpy.decode_scanlines(self.data, self.pos, out, self._last)
        self._decoded(*result)
        return out

    def _decoded(self, pos: int, done: int, error: int) -> None:
        self.pos = pos
        self.done += done
        if error == TRUNCATED:
            raise self._truncated()
        if error == LENGTH_MISMATCH:
            raise self._corrupt("scanline length mismatch")
        if error == PLANE_OVERRUN:
            raise self._corrupt("run overruns a byte plane")
        if error == SCAN_OVERRUN:
            raise self._corrupt("run overruns the scanline")

    def _truncated(self) -> PyradError:
        return PyradError(f"{self.name}: picture data ends early (truncated) at scanline "
                          f"{self.done + 1} of {self.nscans}")

    def _corrupt(self, what: str) -> PyradError:
        return PyradError(f"{self.name}: bad picture data ({what}) in scanline "
                          f"{self.done + 1} of {self.nscans}")
