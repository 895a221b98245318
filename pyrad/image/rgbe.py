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
is imported, and the kernels loaded from its cache, on the first picture read or written). The
pure-numpy code here is the reference the kernels are tested against (``use_jit(False)``
selects it): decoding is vectorized within each scanline by pointer doubling (every byte
position's "next token" computed at once, then jumps of 1, 2, 4, ... tokens mark the token
chain in log2(tokens) numpy steps), encoding over whole blocks of scanlines.
"""

from __future__ import annotations

import numpy as np

from pyrad.errors import PyradError

MINELEN = 8  # shortest scanline written run-length encoded
MAXELEN = 0x7FFF  # longest
MINRUN = 4  # shortest run written as a run
COLXS = 128  # exponent bias

_USE_JIT = True


def use_jit(enabled: bool) -> bool:
    """Select the compiled kernels (default) or the numpy reference; returns the old setting."""
    global _USE_JIT
    previous, _USE_JIT = _USE_JIT, bool(enabled)
    return previous


def _jit():
    """The compiled kernels module, or None when the numpy reference is selected."""
    if not _USE_JIT:
        return None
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
    if kernels is not None:
        colrs = np.ascontiguousarray(colrs, dtype=np.uint8)
        out = np.empty(nscans * (4 + 4 * (scanlen + scanlen // 128 + 1)), dtype=np.uint8)
        used = kernels.encode_scanlines(colrs, out)
        return out[:used].tobytes()
    block = max(1, (1 << 22) // (4 * scanlen))  # bound the temporary index arrays
    parts = [_encode_block(colrs[i:i + block]) for i in range(0, nscans, block)]
    return b"".join(parts)


def _encode_block(colrs: np.ndarray) -> bytes:
    nscans, width = colrs.shape[:2]
    # One "segment" per (scanline, byte plane), in file order.
    planes = np.ascontiguousarray(colrs.transpose(0, 2, 1)).reshape(-1)
    total = planes.size

    # Maximal runs of equal bytes within a segment, then split into chunks of at most 127
    # (Radiance's run counter stops at 127 and starts again).
    starts_run = np.ones(total, dtype=bool)
    starts_run[1:] = planes[1:] != planes[:-1]
    starts_run[::width] = True
    run_start = np.flatnonzero(starts_run)
    run_len = np.diff(np.append(run_start, total))
    nchunks = (run_len + 126) // 127
    chunk_run = np.repeat(np.arange(run_start.size), nchunks)
    chunk_k = np.arange(chunk_run.size) - np.repeat(np.cumsum(nchunks) - nchunks, nchunks)
    chunk_start = run_start[chunk_run] + 127 * chunk_k
    chunk_len = np.minimum(127, run_len[chunk_run] - 127 * chunk_k)
    is_run = chunk_len >= MINRUN

    # Consecutive short chunks in a segment form one literal gap.
    seg = chunk_start // width
    gap_begins = ~is_run & np.concatenate(([True], is_run[:-1] | (seg[1:] != seg[:-1])))
    gap_id = np.cumsum(gap_begins) - 1
    short = ~is_run
    gap_start = chunk_start[gap_begins]
    gap_len = np.bincount(gap_id[short], weights=chunk_len[short],
                          minlength=gap_start.size).astype(np.int64)
    gap_chunks = np.bincount(gap_id[short], minlength=gap_start.size)
    # A gap of 2 or 3 equal bytes (necessarily one chunk) is written as a short run.
    gap_as_run = (gap_chunks == 1) & (gap_len >= 2) & (gap_len < MINRUN)

    # Literal gaps are split into tokens of at most 128 bytes.
    lit_gap = ~gap_as_run
    lg_start, lg_len = gap_start[lit_gap], gap_len[lit_gap]
    ntok = (lg_len + 127) // 128
    tok_gap = np.repeat(np.arange(lg_start.size), ntok)
    tok_k = np.arange(tok_gap.size) - np.repeat(np.cumsum(ntok) - ntok, ntok)
    lit_start = lg_start[tok_gap] + 128 * tok_k
    lit_len = np.minimum(128, lg_len[tok_gap] - 128 * tok_k)

    run_tok_start = np.concatenate((chunk_start[is_run], gap_start[gap_as_run]))
    run_tok_len = np.concatenate((chunk_len[is_run], gap_len[gap_as_run]))

    tok_start = np.concatenate((run_tok_start, lit_start))
    tok_len = np.concatenate((run_tok_len, lit_len))
    tok_is_run = np.concatenate((np.ones(run_tok_start.size, bool), np.zeros(lit_start.size, bool)))
    order = np.argsort(tok_start, kind="stable")
    tok_start, tok_len, tok_is_run = tok_start[order], tok_len[order], tok_is_run[order]

    tok_size = np.where(tok_is_run, 2, 1 + tok_len)
    scan_of_tok = tok_start // (4 * width)
    tok_offset = np.cumsum(tok_size) - tok_size + 4 * (scan_of_tok + 1)
    out_size = int(tok_size.sum()) + 4 * nscans
    out = np.empty(out_size, dtype=np.uint8)

    # Scanline headers: 2 2 hi lo, just before the scanline's first token.
    first_tok = np.searchsorted(tok_start, np.arange(nscans) * 4 * width)
    head = tok_offset[first_tok] - 4
    out[head] = 2
    out[head + 1] = 2
    out[head + 2] = width >> 8
    out[head + 3] = width & 0xFF

    out[tok_offset] = np.where(tok_is_run, 128 + tok_len, tok_len).astype(np.uint8)
    run_off = tok_offset[tok_is_run]
    out[run_off + 1] = planes[tok_start[tok_is_run]]
    # Literal bytes: each position of a literal token goes to token offset + 1 + its index.
    lit = ~tok_is_run
    l_start, l_len, l_off = tok_start[lit], tok_len[lit], tok_offset[lit]
    which = np.repeat(np.arange(l_start.size), l_len)
    inner = np.arange(which.size) - np.repeat(np.cumsum(l_len) - l_len, l_len)
    out[l_off[which] + 1 + inner] = planes[l_start[which] + inner]
    return out.tobytes()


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
        kernels = _jit()
        if kernels is not None:
            self._read_compiled(kernels, out)
            return out
        flat_ok = self.scanlen < MINELEN or self.scanlen > MAXELEN
        for i in range(count):
            if flat_ok or not self._starts_new_style():
                self._read_old_style(out[i])
            else:
                self._read_new_style(out[i])
            self._last = out[i, -1]
            self.done += 1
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

    def _starts_new_style(self) -> bool:
        b = self.buf
        p = self.pos
        if p + 4 > b.size:
            raise self._truncated()
        if b[p] != 2 or b[p + 1] != 2 or b[p + 2] & 0x80:
            return False
        if (int(b[p + 2]) << 8 | int(b[p + 3])) != self.scanlen:
            raise self._corrupt("scanline length mismatch")
        return True

    def _read_new_style(self, out: np.ndarray) -> None:
        width = self.scanlen
        start = self.pos + 4
        # A valid scanline is at most 2 bytes per pixel per plane (runs and literals of 1).
        window = self.buf[start:start + 8 * width + 8]
        values, used = _decode_planes(window, width, self)
        out[:] = values.reshape(4, width).T
        self.pos = start + used

    def _read_old_style(self, out: np.ndarray) -> None:
        width = self.scanlen
        filled = 0
        prev = self._last
        while filled < width:
            need = width - filled
            chunk = self.buf[self.pos:self.pos + 4 * need]
            chunk = chunk[: chunk.size - chunk.size % 4]
            if chunk.size == 0:
                raise self._truncated()
            records = chunk.reshape(-1, 4)
            marker = (records[:, 0] == 1) & (records[:, 1] == 1) & (records[:, 2] == 1)
            if not marker.any():
                if records.shape[0] < need:
                    raise self._truncated()
                out[filled:] = records
                self.pos += 4 * need
                return
            # Counts: 1 per ordinary record; a marker repeats the previous pixel n << shift
            # times, the shift growing by 8 for each marker directly after another.
            idx = np.arange(records.shape[0])
            streak_start = np.maximum.accumulate(np.where(~marker, idx + 1, 0))
            shift = np.where(marker, 8 * (idx - streak_start), 0)
            counts = np.where(marker, records[:, 3].astype(np.int64) << np.minimum(shift, 40), 1)
            total = np.cumsum(counts)
            nrec = int(np.searchsorted(total, need)) + 1  # records consumed for this scanline
            nrec = min(nrec, records.shape[0])
            counts = counts[:nrec].copy()
            counts[-1] -= max(0, int(total[nrec - 1]) - need)
            source = np.maximum.accumulate(np.where(~marker[:nrec], idx[:nrec], -1))
            values = np.where((source >= 0)[:, None], records[np.maximum(source, 0)], prev)
            expanded = np.repeat(values, counts, axis=0)
            out[filled:filled + expanded.shape[0]] = expanded
            filled += expanded.shape[0]
            self.pos += 4 * nrec
            prev = out[filled - 1] if filled else prev


def _decode_planes(window: np.ndarray, width: int, dec: ScanlineDecoder) -> tuple[np.ndarray, int]:
    """Decode four run-length planes of ``width`` bytes from ``window``; (bytes, bytes used)."""
    n = window.size
    code = window.astype(np.int64)
    is_run = code > 128
    count = np.where(is_run, code - 128, code)
    # next token position for a token starting at each byte; n is the sink "past the end"
    nxt = np.empty(n + 1, dtype=np.int64)
    nxt[:n] = np.where(is_run, np.arange(n) + 2, np.arange(n) + 1 + code)
    np.minimum(nxt, n, out=nxt)
    nxt[n] = n
    count_ext = np.append(count, 0)
    need = 4 * width

    # Pointer doubling: `chain` holds the first 2**k tokens of the chain from position 0.
    chain = np.zeros(1, dtype=np.int64)
    jump = nxt
    while True:
        if count_ext[chain].sum() >= need or chain[-1] == n:
            break
        mark = np.zeros(n + 1, dtype=bool)
        mark[chain] = True
        mark[jump[chain]] = True
        chain = np.flatnonzero(mark)
        jump = jump[jump]
    chain = chain[chain < n]
    tok_count = count[chain]
    produced = np.cumsum(tok_count)
    ntok = int(np.searchsorted(produced, need)) + 1
    if ntok > chain.size or produced[ntok - 1] != need:
        if produced.size == 0 or produced[-1] < need:
            raise dec._truncated()
        raise dec._corrupt("run overruns the scanline")
    chain, tok_count, produced = chain[:ntok], tok_count[:ntok], produced[:ntok]
    # Each plane must end exactly at a token boundary (Radiance rejects overruns).
    if not np.all(np.isin(np.arange(1, 4) * width, produced)):
        raise dec._corrupt("run overruns a byte plane")
    tok_run = is_run[chain]
    last = int(chain[-1])
    used = last + (2 if tok_run[-1] else 1 + int(tok_count[-1]))
    if used > n:
        raise dec._truncated()
    which = np.repeat(np.arange(ntok), tok_count)
    inner = np.arange(need) - np.repeat(produced - tok_count, tok_count)
    src = chain[which] + 1 + np.where(tok_run[which], 0, inner)
    return window[src], used
