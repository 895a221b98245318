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
The fast path is compiled: rgbe_jit.py's numba kernels walk the bytes as Radiance does (numba
is imported, and the kernels loaded from its cache, on the first picture read or written).
rgbe_reference.py codes the same in numpy: the reference the kernels are tested against.
"""

from __future__ import annotations

import numpy as np

from pyrad.errors import PyradError

MINELEN = 8  # shortest scanline written run-length encoded
MAXELEN = 0x7FFF  # longest
MINRUN = 4  # shortest run written as a run
COLXS = 128  # exponent bias

def _jit():
    """The compiled kernels module."""
    from pyrad.image import rgbe_jit  # imports numba: only when a picture is first coded

    return rgbe_jit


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
    kernels = _jit() if colr.ndim == 3 and colr.size >= (1 << 18) else None
    if kernels is not None:  # large pictures: compiled, the same float32 arithmetic
        out = np.empty(colr.shape[:-1] + (3,), dtype=np.float32)
        kernels.colrs_to_float(np.ascontiguousarray(colr), kernels.mantissa_steps(),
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
    kernels = _jit()
    colrs = np.ascontiguousarray(colrs, dtype=np.uint8)
    out = np.empty(nscans * (4 + 4 * (scanlen + scanlen // 128 + 1)), dtype=np.uint8)
    used = kernels.encode_scanlines(colrs, out)
    return out[:used].tobytes()


# ---------------------------------------------------------------------------------------------
# reading scanlines
class ScanlineDecoder:
    """Decodes the scanlines of one picture's pixel data, a block of scanlines at a time."""

    def __init__(self, data: bytes | memoryview, offset: int, scanlen: int, nscans: int,
                 name: str):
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
        self._read_compiled(_jit(), out)
        return out

    def _read_compiled(self, kernels, out: np.ndarray) -> None:
        last = np.array(self._last, dtype=np.uint8)
        pos, done, error = kernels.decode_scanlines(self.buf, self.pos, out, last)
        self.pos = pos
        self.done += done
        self._last = last
        if error == kernels.TRUNCATED:
            raise self._truncated()
        if error == kernels.LENGTH_MISMATCH:
            raise self._corrupt("scanline length mismatch")
        if error == kernels.PLANE_OVERRUN:
            raise self._corrupt("run overruns a byte plane")
        if error == kernels.SCAN_OVERRUN:
            raise self._corrupt("run overruns the scanline")

    def _truncated(self) -> PyradError:
        return PyradError(f"{self.name}: picture data ends early (truncated) at scanline "
                          f"{self.done + 1} of {self.nscans}")

    def _corrupt(self, what: str) -> PyradError:
        return PyradError(f"{self.name}: bad picture data ({what}) in scanline "
                          f"{self.done + 1} of {self.nscans}")
