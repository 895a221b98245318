"""RGBE run-length scanlines without numba: the path rgbe.py takes for small pictures.

numba's import and the loading of rgbe_jit's cached kernels cost about 0.4 s, more than a
small picture takes to code without them; rgbe.py uses this module below
``rgbe.COMPILED_MIN_PIXELS`` and rgbe_jit above it. Both give identical bytes and pixels and
the same errors (tests/test_image_rgbe.py, tests/test_startup.py).

* ``decode_scanlines(buf, pos, out, last)``: rgbe_jit.decode_scanlines token by token in plain
  Python. A token is a run of up to 127 equal bytes or up to 128 literal bytes, copied as one
  bytes slice, so a 512 x 512 rendering (a few thousand tokens) decodes in about 10 ms.
  Flat scanlines without old-style repeat markers are copied whole.
* ``encode_scanlines(colrs) -> bytes``: fwritecolrs's token choices computed with numpy over
  blocks of scanlines (runs, gaps and literal tokens found by array operations).
* ``colrs_to_float(colrs, steps, scale, out)``: rgbe_jit.colrs_to_float, the same float32
  arithmetic.
"""

from __future__ import annotations

import numpy as np

from pyrad.image.rgbe_base import (
    LENGTH_MISMATCH,
    MAXELEN,
    MINELEN,
    MINRUN,
    OK,
    PLANE_OVERRUN,
    SCAN_OVERRUN,
    TRUNCATED,
)

_RUNS = [bytes((value,)) * 128 for value in range(256)]


# ---------------------------------------------------------------------------------------------
# reading
def decode_scanlines(buf, pos: int, out: np.ndarray, last: np.ndarray) -> tuple[int, int, int]:
    """Decode ``out.shape[0]`` scanlines from ``buf`` (bytes) at ``pos`` into ``out``
    (n, scanlen, 4) uint8, exactly as rgbe_jit.decode_scanlines: ``last`` is the previous
    scanline's last pixel, updated; returns (position after the data, scanlines done, error).
    On an error the scanlines before the bad one are in ``out``."""
    nscans, width = out.shape[0], out.shape[1]
    size = len(buf)
    rle_ok = MINELEN <= width <= MAXELEN
    need = 4 * width
    planes = bytearray(nscans * need)  # each scanline as its four byte planes
    prev = bytes(last[:4].tolist())
    done, error = nscans, OK
    for s in range(nscans):
        new_style = False
        if rle_ok:
            if pos + 4 > size:
                done, error = s, TRUNCATED
                break
            if buf[pos] == 2 and buf[pos + 1] == 2 and not buf[pos + 2] & 0x80:
                if (buf[pos + 2] << 8 | buf[pos + 3]) != width:
                    done, error = s, LENGTH_MISMATCH
                    break
                new_style = True
        if new_style:
            pos, error = _new_style(buf, pos + 4, size, planes, s * need, width)
        else:
            pos, error, prev = _flat(buf, pos, size, planes, s * need, width, prev)
        if error != OK:
            done = s
            break
        base = s * need + width - 1
        prev = bytes((planes[base], planes[base + width], planes[base + 2 * width],
                      planes[base + 3 * width]))
    if done:
        out[:done] = np.frombuffer(planes, dtype=np.uint8, count=done * need).reshape(
            done, 4, width).transpose(0, 2, 1)
    last[:] = np.frombuffer(prev, dtype=np.uint8)
    return pos, done, error


def _new_style(buf, pos: int, size: int, planes: bytearray, o: int,
               width: int) -> tuple[int, int]:
    """One run-length scanline's four planes into planes[o:o + 4*width]; (pos, error)."""
    for plane in range(4):
        end = o + width
        while o < end:
            if pos >= size:
                return pos, TRUNCATED
            code = buf[pos]
            if code > 128:
                count = code - 128
                if o + count > end:
                    return pos, PLANE_OVERRUN if plane < 3 else SCAN_OVERRUN
                if pos + 1 >= size:
                    return pos, TRUNCATED
                planes[o:o + count] = _RUNS[buf[pos + 1]][:count]
                pos += 2
                o += count
            else:
                if o + code > end:
                    return pos, PLANE_OVERRUN if plane < 3 else SCAN_OVERRUN
                if pos + 1 + code > size:
                    return pos, TRUNCATED
                planes[o:o + code] = buf[pos + 1:pos + 1 + code]
                pos += 1 + code
                o += code
    return pos, OK


def _flat(buf, pos: int, size: int, planes: bytearray, o: int, width: int,
          prev: bytes) -> tuple[int, int, bytes]:
    """A flat scanline (4 bytes a pixel; "1 1 1 n" repeats the previous pixel n << shift
    times, the shift growing by 8 for each marker directly after another); (pos, error, last
    pixel)."""
    need = 4 * width
    records = np.frombuffer(buf, dtype=np.uint8, count=min(need, max(0, size - pos)) // 4 * 4,
                            offset=pos).reshape(-1, 4)
    if records.shape[0] == width and not np.any(
            (records[:, 0] == 1) & (records[:, 1] == 1) & (records[:, 2] == 1)):
        planes[o:o + need] = records.T.tobytes()
        return pos + need, OK, records[-1].tobytes()
    line = bytearray(need)
    j = 0
    shift = 0
    error = OK
    while j < width:
        if pos + 4 > size:
            error = TRUNCATED
            break
        pixel = buf[pos:pos + 4]
        pos += 4
        if pixel[0] == 1 and pixel[1] == 1 and pixel[2] == 1:
            repeat = min(pixel[3] << min(shift, 40), width - j)
            line[4 * j:4 * (j + repeat)] = bytes(prev) * repeat
            j += repeat
            shift += 8
        else:
            line[4 * j:4 * j + 4] = pixel
            prev = bytes(pixel)
            j += 1
            shift = 0
    planes[o:o + need] = np.frombuffer(line, dtype=np.uint8).reshape(width, 4).T.tobytes()
    return pos, error, prev


def colrs_to_float(colrs: np.ndarray, steps: np.ndarray, scale: np.ndarray,
                   out: np.ndarray) -> None:
    """rgbe_jit.colrs_to_float: (m + 0.5) * steps[e] * scale[c] in float32 (0 for e = 0)."""
    e = colrs[..., 3]
    rgb = colrs[..., :3].astype(np.float32)
    rgb += np.float32(0.5)
    rgb *= steps[e][..., None]
    rgb *= np.asarray(scale, dtype=np.float32)
    rgb[e == 0] = 0.0
    out[...] = rgb


# ---------------------------------------------------------------------------------------------
# writing
def encode_scanlines(colrs: np.ndarray) -> bytes:
    """rgbe_jit.encode_scanlines in numpy: (nscans, scanlen, 4) uint8 -> fwritecolrs's bytes."""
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
