"""Input and output files the way Radiance's programs use them.

Commands read standard input when no file is named and write to standard output; when a command
writes a named file it goes to a temporary file beside it first and is renamed only when complete,
so a failure never leaves a half-written file in place of a good one.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from pathlib import Path
from typing import BinaryIO, Iterator

from pyrad.errors import PyradError


def open_input(path: str | os.PathLike | None) -> BinaryIO:
    """A binary stream for ``path``, or standard input for None or '-'."""
    if path is None or str(path) == "-":
        return sys.stdin.buffer
    try:
        return open(path, "rb")
    except OSError as exc:
        raise PyradError(f"cannot open '{path}': {exc.strerror}") from None


def read_input_bytes(path: str | os.PathLike | None) -> bytes:
    """All bytes of ``path`` (or standard input)."""
    stream = open_input(path)
    try:
        return stream.read()
    finally:
        if stream is not sys.stdin.buffer:
            stream.close()


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike | None) -> Iterator[BinaryIO]:
    """Yield a binary stream; for a named file, replace it only if the block succeeds."""
    if path is None or str(path) == "-":
        yield sys.stdout.buffer
        sys.stdout.buffer.flush()
        return
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=directory)
    except OSError as exc:
        raise PyradError(f"cannot write '{target}': {exc.strerror}") from None
    try:
        os.fchmod(fd, 0o666 & ~_current_umask())   # mkstemp makes 0600; outputs are ordinary files
        with os.fdopen(fd, "wb") as stream:
            yield stream
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
        raise


def write_bytes(target, data: bytes) -> None:
    """Write ``data`` to a stream, or atomically to a named file (None/'-': stdout)."""
    if hasattr(target, "write"):
        target.write(data)
        return
    try:
        with atomic_output(target) as out:
            out.write(data)
    except OSError as exc:
        raise PyradError(f"cannot write '{target}': {exc.strerror}") from None


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
