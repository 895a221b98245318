"""Worker processes die with their parent.

A worker notices its parent has gone only when it next reads its pipe, which a busy worker
does only after its chunk: a SIGKILLed rpict left its workers tracing (re-parented, hundreds
of megabytes between them). On Linux the kernel sends the worker SIGKILL when the parent dies
(prctl PR_SET_PDEATHSIG, asked for right after the fork, from a parent whose forking thread is
its main thread, which lives as long as the process); elsewhere a thread polls for the change
of parent.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
POLL_SECONDS = 0.5


def die_with_parent(forked: bool = True) -> None:
    """Call first thing in a worker (``forked``: by fork() from the render's process)."""
    parent = multiprocessing.parent_process()
    if not forked:
        _watch_fresh_parent(parent)
        return
    parent_pid = parent.pid if parent is not None else os.getppid()
    if _parent_death_signal():
        if os.getppid() != parent_pid:      # the parent died before the signal was asked for
            os._exit(1)
        return
    threading.Thread(target=_poll_parent, args=(parent_pid,), name="pyrad-parent-watch",
                     daemon=True).start()


def _watch_fresh_parent(parent) -> None:
    """A worker started by forkserver is the server's child, not the render's: the kernel's
    signal would follow the server (which itself ends when the render does), so a thread
    also waits for the render process itself (multiprocessing's sentinel of the parent)."""
    _parent_death_signal()
    if parent is None:
        return
    threading.Thread(target=_wait_for_parent, args=(parent,), name="pyrad-parent-watch",
                     daemon=True).start()


def _wait_for_parent(parent) -> None:
    parent.join()
    os._exit(1)


def _parent_death_signal() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    # imported here, glibc's name tried first: ctypes.util (shutil, tempfile) and its search
    # for the C library cost every rpict ~30 ms of start-up, though only workers call this
    import ctypes
    try:
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
        except OSError:
            import ctypes.util
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _poll_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(POLL_SECONDS)
    os._exit(1)
