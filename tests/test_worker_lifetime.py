"""Issue 12 item 6: worker processes die with their parent.

A SIGKILLed rpict (or one the OOM killer took) left its busy workers tracing, re-parented,
until their chunk was done. The test kills a rendering rpict that has workers and requires
them gone well before a chunk of this render could finish.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import run_pyrad

SCENE = """void plastic grey
0
0
5 .5 .5 .5 0 0
grey sphere ball
0
0
4 0 0 0 1
"""


def children_of(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_workers_die_when_their_parent_is_killed(tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    (tmp_path / "s.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    # a chunk of this render (65536 samples, each with a 100000-sample hemisphere when
    # it needs a record) takes minutes; the workers must be gone in seconds
    parent = subprocess.Popen(
        [sys.executable, "-m", "pyrad", "rpict", "-x", "400", "-y", "400", "-ab", "1",
         "-ad", "100000", "-aa", "0", "-av", "1", "1", "1", "-vp", "0", "-3", "0",
         "-vd", "0", "1", "0", "-o", "p.hdr", "s.oct"],
        cwd=tmp_path, stderr=subprocess.DEVNULL, env={**os.environ, "PYRAD_PROCESSES": "2"})
    try:
        deadline = time.time() + 120
        workers = []
        while time.time() < deadline and parent.poll() is None and len(workers) < 2:
            workers = children_of(parent.pid)
            time.sleep(0.1)
        assert len(workers) >= 2, "rpict did not start its workers"
        time.sleep(1.0)                          # let them take their first chunks
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=60)
    deadline = time.time() + 10
    while time.time() < deadline and any(alive(w) for w in workers):
        time.sleep(0.1)
    survivors = [w for w in workers if alive(w)]
    for pid in survivors:                        # never leave them running
        os.kill(pid, signal.SIGKILL)
    assert not survivors, "workers outlived their parent"
