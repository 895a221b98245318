"""Input and output files the way Radiance's programs use them.

Commands read standard input when no file is named and write to standard output; when a command
writes a named file it goes to a temporary file beside it first and is renamed only when complete,
so a failure never leaves a half-written file in place of a good one (SafeOutput: what a link,
a FIFO or a device stands for is written through, never replaced).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import sys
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
    """Yield a binary stream; for a named file, replace it only if the block succeeds
    (see SafeOutput for links, FIFOs and devices)."""
    if path is None or str(path) == "-":
        yield sys.stdout.buffer
        sys.stdout.buffer.flush()
        return
    output = SafeOutput(path)
    try:
        yield output.stream
    except BaseException:
        output.discard()
        raise
    output.commit()


class SafeOutput:
    """A named output that replaces its file only when complete, without replacing what the
    name stands for:

    * a regular file is written to a temporary file beside it and renamed over it; a symbolic
      link is followed first, so the link stays and its target gets the new contents;
    * a regular file with other hard links is written the same way, then copied into the
      file in place, so every name still shares it;
    * a FIFO, a device or anything else that is not a regular file is written directly
      (renaming over /dev/null would replace the device with a file).

    Temporary files are named ``.NAME.PID.XXXXXX.part``; those of processes no longer
    running (killed before they could clean up) are removed when the name is written again.
    """

    def __init__(self, path: str | os.PathLike):
        self.name = str(path)
        self.target = Path(os.path.realpath(path))
        self.tmp: str | None = None
        try:
            info = os.stat(self.target)
        except FileNotFoundError:
            info = None
        except OSError as exc:
            raise _cannot_write(self.name, exc) from None
        self.copy_in_place = info is not None and stat.S_ISREG(info.st_mode) and \
            info.st_nlink > 1
        if info is not None and not stat.S_ISREG(info.st_mode):
            self.stream = _open_or_fail(self.name, lambda: open(self.target, "wb"))
            return
        remove_stale_parts(self.target)
        import tempfile     # here: its import (random, shutil) costs every command ~20 ms
        try:
            fd, self.tmp = tempfile.mkstemp(prefix=f".{self.target.name}.{os.getpid()}.",
                                            suffix=".part", dir=self.target.parent)
            os.fchmod(fd, 0o666 & ~_current_umask())   # mkstemp makes 0600
        except OSError as exc:
            raise _cannot_write(self.name, exc) from None
        self.stream = os.fdopen(fd, "wb")

    def commit(self) -> None:
        """Put the complete output in place."""
        try:
            self.stream.close()
            if self.tmp is None:
                return
            if self.copy_in_place:
                with open(self.tmp, "rb") as source, open(self.target, "r+b") as target:
                    shutil.copyfileobj(source, target)
                    target.truncate()
                os.unlink(self.tmp)
            else:
                os.replace(self.tmp, self.target)
        except OSError as exc:
            self.discard()
            raise _cannot_write(self.name, exc) from None

    def discard(self) -> None:
        """Leave the file as it was (an error happened while writing)."""
        with contextlib.suppress(OSError):
            self.stream.close()
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)


def remove_stale_parts(target: Path) -> None:
    """Remove the temporary files of earlier writers of ``target`` that were killed."""
    prefix = f".{target.name}."
    try:
        names = os.listdir(target.parent)
    except OSError:
        return
    for name in names:
        if not (name.startswith(prefix) and name.endswith(".part")):
            continue
        pid = name[len(prefix):].split(".", 1)[0]
        if pid.isdigit() and not _process_alive(int(pid)):
            with contextlib.suppress(OSError):
                os.unlink(target.parent / name)


def claim_new_file(path: str | os.PathLike) -> BinaryIO:
    """Create ``path`` for writing, failing if anything has that name (Radiance's rpict -o
    opens with O_EXCL): two renders can never both own one output."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise PyradError(f"cannot open output file '{path}': {exc.strerror}") from None
    return os.fdopen(fd, "wb")


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True                     # alive, owned by someone else
    return True


def _open_or_fail(name: str, opener):
    try:
        return opener()
    except OSError as exc:
        raise _cannot_write(name, exc) from None


def _cannot_write(name: str, exc: OSError) -> PyradError:
    return PyradError(f"cannot write '{name}': {exc.strerror or exc}")


def write_bytes(target, data: bytes) -> None:
    """Write ``data`` to a stream, or atomically to a named file (None/'-': stdout)."""
    if hasattr(target, "write"):
        target.write(data)
        return
    try:
        with atomic_output(target) as out:
            out.write(data)
    except BrokenPipeError:
        raise                        # the reader went away (`| head`): the CLI is quiet
    except OSError as exc:
        name = "standard output" if target is None or str(target) == "-" else target
        raise PyradError(f"cannot write '{name}': {exc.strerror}") from None


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
