"""Rewrite a compiled scene's JSON metadata as a hostile user would (tests only).

The arrays' offsets are relative to the start of the data, so the data is copied unchanged
after the new metadata, padded to the next 64-byte boundary as the format wants.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

SCENE_LINE = b"PYRAD_SCENE "      # after oconv's header and cube (format 2)
ALIGN = 64


def read_parts(path: Path) -> tuple[bytes, dict, bytes]:
    """(everything before the scene line, the metadata, the arrays' bytes)."""
    data = Path(path).read_bytes()
    start = data.index(SCENE_LINE, data.index(b"\n\n") + 2)
    line_end = data.index(b"\n", start)
    fields = dict(w.split("=") for w in data[start + len(SCENE_LINE):line_end].decode().split())
    meta_start, length = line_end + 1, int(fields["META_BYTES"])
    meta = json.loads(data[meta_start:meta_start + length])
    data_start = -(-(meta_start + length) // ALIGN) * ALIGN
    return data[:start], meta, data[data_start:]


def write_parts(path: Path, prefix: bytes, meta: dict, payload: bytes, version: int = 2) -> None:
    meta_bytes = json.dumps(meta).encode()
    line = f"FORMAT_VERSION={version} META_BYTES={len(meta_bytes)}\n".encode()
    head = prefix + SCENE_LINE + line + meta_bytes
    Path(path).write_bytes(head + b"\0" * (-len(head) % ALIGN) + payload)


def tamper(source: Path, target: Path, edit) -> None:
    """Copy ``source`` to ``target`` with ``edit(meta)`` applied to the metadata."""
    prefix, meta, payload = read_parts(source)
    edit(meta)
    write_parts(target, prefix, meta, payload)


def tamper_array(source: Path, target: Path, name: str, edit) -> None:
    """Copy with ``edit(array)`` applied in place to the array ``name`` (a writable copy)."""
    prefix, meta, payload = read_parts(source)
    entry = meta["arrays"][name]
    dtype = _dtype_of(name)
    count = int(np.prod(entry["shape"]))
    buffer = bytearray(payload)
    array = np.frombuffer(buffer, dtype=dtype, count=count, offset=entry["offset"])
    array = array.reshape(entry["shape"])
    edit(array)
    write_parts(target, prefix, meta, bytes(buffer))


def _dtype_of(name: str) -> str:
    from pyrad.scene.compiled import ARRAYS
    return ARRAYS[name][0]
