"""The numpy reference of the compiled RGBE run-length coder (rgbe_jit.py).

rgbe.py codes scanlines with rgbe_jit's kernels; this is the same coding in numpy, which they
are tested against (tests/test_image_rgbe.py: identical bytes, pixels and errors). Decoding is
vectorized within each scanline by pointer doubling (every byte position's "next token"
computed at once, then jumps of 1, 2, 4, ... tokens mark the token chain in log2(tokens) numpy
steps), encoding over whole blocks of scanlines. Nothing in pyrad's commands imports this
module.
"""

from __future__ import annotations

import numpy as np

from pyrad.image.rgbe import MAXELEN, MINELEN, MINRUN, ScanlineDecoder


def encode_scanlines(colrs: np.ndarray) -> bytes:
    """rgbe.encode_scanlines in numpy."""
    nscans, scanlen = colrs.shape[:2]
    if scanlen < MINELEN or scanlen > MAXELEN:
        return np.ascontiguousarray(colrs, dtype=np.uint8).tobytes()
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
