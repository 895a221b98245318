"""The numpy reference of the RGBE run-length decoders (rgbe_jit.py and rgbe_numpy.py).

rgbe.py decodes with rgbe_jit's kernels (large pictures) or rgbe_numpy's token loop (small
ones); this decodes another way, vectorized within each scanline by pointer doubling (every
byte position's "next token" computed at once, then jumps of 1, 2, 4, ... tokens mark the token
chain in log2(tokens) numpy steps), and both are tested against it (tests/test_image_rgbe.py:
identical pixels and errors). The encoder's numpy form is rgbe_numpy.encode_scanlines, the
path small pictures take, tested byte for byte against rgbe_jit's. Nothing in pyrad's commands
imports this module.
"""

from __future__ import annotations

import numpy as np

from pyrad.image.rgbe import MAXELEN, MINELEN, ScanlineDecoder
from pyrad.image.rgbe_numpy import encode_scanlines  # noqa: F401  (the numpy encoder)


class NumpyScanlineDecoder(ScanlineDecoder):
    """ScanlineDecoder reading in numpy: new-style scanlines by pointer doubling, flat ones
    (with old-style "1 1 1 n" repeats) a record array at a time."""

    def read(self, count: int) -> np.ndarray:
        count = min(count, self.nscans - self.done)
        out = np.empty((count, self.scanlen, 4), dtype=np.uint8)
        flat_ok = self.scanlen < MINELEN or self.scanlen > MAXELEN
        for i in range(count):
            if flat_ok or not self._starts_new_style():
                self._read_old_style(out[i])
            else:
                self._read_new_style(out[i])
            self._last = out[i, -1]
            self.done += 1
        return out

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


def _decode_planes(window: np.ndarray, width: int,
                   dec: NumpyScanlineDecoder) -> tuple[np.ndarray, int]:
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
