"""What the scene reader is in the middle of: the chain of files being read (each one
included by the one before, through ``!xform file`` lines) and whether --allow-commands is on.

Kept in context variables so a generator several files down (xform reading a file whose own
``!`` lines run more generators) sees the same permission and the same chain without every
generator passing them on. A file already in the chain is an include cycle (a.rad includes
b.rad includes a.rad; ``!xform self.rad``): one error naming the chain, where it used to be a
3000-line RecursionError. Files are told apart by identity (device and inode), so a cycle
through another spelling of a path or a symbolic link is still found.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import sys
from typing import Iterator

from pyrad.errors import PyradError

# Radiance has no limit; this one is far beyond real scenes and keeps Python's stack safe.
MAX_DEPTH = 500
_FRAMES_PER_LEVEL = 40          # Python frames one level of inclusion may take, generously

_chain: contextvars.ContextVar[tuple[tuple[str, tuple[int, int]], ...]] = \
    contextvars.ContextVar("pyrad_include_chain", default=())
_allow_commands: contextvars.ContextVar[bool] = \
    contextvars.ContextVar("pyrad_allow_commands", default=False)


def commands_allowed() -> bool:
    """Whether a reader further up was given --allow-commands."""
    return _allow_commands.get()


@contextlib.contextmanager
def allowing_commands(allow: bool) -> Iterator[None]:
    """Within the block, nested readers allow commands if ``allow`` or an outer one did."""
    token = _allow_commands.set(allow or _allow_commands.get())
    try:
        yield
    finally:
        _allow_commands.reset(token)


@contextlib.contextmanager
def reading_file(path: str) -> Iterator[None]:
    """Mark ``path`` as being read for the block; a file already being read is a cycle."""
    try:
        info = os.stat(path)
        identity = (info.st_dev, info.st_ino)
    except OSError:
        identity = (-1, hash(os.path.abspath(path)))
    chain = _chain.get()
    names = [name for name, _ in chain]
    if any(identity == known for _, known in chain):
        cycle = " -> ".join([*names[[i for _, i in chain].index(identity):], path])
        raise PyradError(f"scene file \"{path}\" includes itself ({cycle})")
    if len(chain) >= MAX_DEPTH:
        raise PyradError(f"scene files nested more than {MAX_DEPTH} deep (at \"{path}\")")
    wanted = 1000 + _FRAMES_PER_LEVEL * (len(chain) + 2)
    if sys.getrecursionlimit() < wanted:
        sys.setrecursionlimit(wanted)
    token = _chain.set((*chain, (path, identity)))
    try:
        yield
    finally:
        _chain.reset(token)
