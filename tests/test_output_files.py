"""Issue 12 items 2, 3, 4 and 23: how named outputs are written.

Radiance's programs open their output and write into it; pyrad writes a complete file beside
the name and renames it, so a failure never leaves half a file. That must not replace what the
name stands for (a symbolic link, a FIFO, a device, a hard link), two renders must not both own
one name (Radiance's rpict opens -o with O_EXCL), a killed render must leave what -ro recovers,
and files get the usual 0666 & ~umask mode.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import read_picture, write_picture
from pyrad.streams import atomic_output

SCENE = """void plastic red
0
0
5 .7 .1 .1 0 0
red sphere ball
0
0
4 0 0 0 1
"""
VIEW = ["-vp", "0", "-3", "0", "-vd", "0", "1", "0", "-vh", "30", "-vv", "30"]  # all ball


@pytest.fixture(scope="module")
def ball(tmp_path_factory) -> Path:
    where = tmp_path_factory.mktemp("ball")
    (where / "k.rad").write_text(SCENE)
    result = run_pyrad("oconv", "k.rad", cwd=where, check=True)
    (where / "k.oct").write_bytes(result.stdout)
    return where / "k.oct"


def rpict_command(scene: Path, *options) -> list[str]:
    return [sys.executable, "-m", "pyrad", "rpict", "-w", "-av", "1", "1", "1", *VIEW,
            *map(str, options), str(scene)]


# Item 2: links, FIFOs and devices are written through --------------------------------------------


def test_symbolic_link_stays_and_its_target_gets_the_output(tmp_path):
    target = tmp_path / "real.dat"
    target.write_bytes(b"old")
    link = tmp_path / "link.dat"
    link.symlink_to(target.name)
    with atomic_output(link) as out:
        out.write(b"new")
    assert link.is_symlink() and target.read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.dat", "real.dat"]


def test_hard_link_keeps_sharing_the_file(tmp_path):
    first = tmp_path / "a.dat"
    first.write_bytes(b"old contents")
    second = tmp_path / "b.dat"
    os.link(first, second)
    with atomic_output(first) as out:
        out.write(b"new")
    assert second.read_bytes() == b"new" and os.path.samefile(first, second)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.dat", "b.dat"]


def test_failed_write_through_a_hard_link_changes_nothing(tmp_path):
    first = tmp_path / "a.dat"
    first.write_bytes(b"precious")
    os.link(first, tmp_path / "b.dat")
    with pytest.raises(RuntimeError), atomic_output(first) as out:
        out.write(b"half")
        raise RuntimeError
    assert (tmp_path / "b.dat").read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.dat", "b.dat"]


def test_fifo_is_written_through_not_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    with atomic_output(fifo) as out:
        out.write(b"through the pipe")
    reader.join(timeout=30)
    assert received == [b"through the pipe"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_device_is_written_through_not_replaced(tmp_path):
    """A character device stays one (as root, renaming over /dev/null replaced it). As root
    the test makes its own null device, so a regression can never damage /dev/null; as
    another user renaming over /dev/null fails, which the test catches as well."""
    write_picture(tmp_path / "p.hdr", np.ones((1, 2, 3), np.float32))
    device = Path("/dev/null")
    if os.geteuid() == 0:
        device = tmp_path / "null"
        os.mknod(device, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    result = run_pyrad("ra_exr", "p.hdr", device, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert stat.S_ISCHR(os.stat(device).st_mode)


def test_directory_as_output_is_one_error_line(tmp_path):
    write_picture(tmp_path / "p.hdr", np.ones((1, 1, 3), np.float32))
    (tmp_path / "d.exr").mkdir()
    result = run_pyrad("ra_exr", "p.hdr", "d.exr", cwd=tmp_path)
    assert result.returncode == 1 and b"Traceback" not in result.stderr
    assert result.stderr.count(b"\n") == 1 and b"d.exr" in result.stderr


def test_stale_temporary_files_of_killed_writers_are_removed(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.dat.{dead.pid}.abcdef.part"
    stale.write_bytes(b"left by a killed run")
    live = tmp_path / f".out.dat.{os.getppid()}.ghijkl.part"
    live.write_bytes(b"being written")
    with atomic_output(tmp_path / "out.dat") as out:
        out.write(b"x")
    assert not stale.exists() and live.exists()


# Item 23: modes -----------------------------------------------------------------------------------


def test_outputs_get_the_umask_mode(tmp_path, ball):
    picture = tmp_path / "m.hdr"
    subprocess.run(rpict_command(ball, "-x", "4", "-y", "4", "-o", picture, "-z",
                                 tmp_path / "m.z"), check=True, capture_output=True,
                   preexec_fn=lambda: os.umask(0o022))
    assert stat.S_IMODE(os.stat(picture).st_mode) == 0o644
    assert stat.S_IMODE(os.stat(tmp_path / "m.z").st_mode) == 0o644


# Item 3: one output, one owner -------------------------------------------------------------------


def _wait_for(predicate, process, seconds=60.0) -> bool:
    deadline = time.time() + seconds
    while time.time() < deadline:
        if predicate():
            return True
        if process.poll() is not None:
            return False
        time.sleep(0.02)
    return False


def test_second_render_to_the_same_name_is_refused(tmp_path, ball):
    out = tmp_path / "same.hdr"
    first = subprocess.Popen(rpict_command(ball, "-x", "600", "-y", "600", "-o", out),
                             stderr=subprocess.PIPE, env={**os.environ, "PYRAD_PROCESSES": "1"})
    try:
        # the name is claimed before the first scanline, not when the picture is done
        assert _wait_for(lambda: out.exists() or list(tmp_path.glob("*.part")), first)
        second = subprocess.run(rpict_command(ball, "-x", "8", "-y", "8", "-o", out),
                                capture_output=True)
        if first.poll() is None:
            assert second.returncode == 1
            assert b"cannot open output file" in second.stderr
    finally:
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    picture, _ = read_picture(out)
    assert picture.shape == (600, 600, 3)


# Item 4: a killed render leaves what -ro recovers ------------------------------------------------


def test_killed_render_is_recovered_by_ro_and_leaves_no_temporary_files(tmp_path, ball):
    out = tmp_path / "kill.hdr"
    size = ["-x", "1500", "-y", "1500", "-ps", "1"]
    first = subprocess.Popen(rpict_command(ball, *size, "-o", out),
                             stderr=subprocess.PIPE, env={**os.environ, "PYRAD_PROCESSES": "1"})
    written = [out, *tmp_path.glob(".kill.hdr.*")]

    def some_rows():
        written[1:] = tmp_path.glob(".kill.hdr.*")
        return any(p.exists() and p.stat().st_size > 3000 for p in written)

    reached = _wait_for(some_rows, first)
    first.send_signal(signal.SIGKILL)
    first.communicate(timeout=60)
    if not reached:
        pytest.skip("the render finished before it could be killed")
    # the recovering run renders black (-av 0): recovered scanlines are the only red ones
    result = subprocess.run([*rpict_command(ball, *size, "-ro", out)[:-1], "-av", "0", "0",
                             "0", str(ball)], capture_output=True)
    assert result.returncode == 0, result.stderr
    picture, _ = read_picture(out)
    red_rows = np.flatnonzero(picture[:, :, 0].max(axis=1) > 0)
    assert 0 < len(red_rows) < 1500
    np.testing.assert_array_equal(red_rows, np.arange(len(red_rows)))
    assert list(tmp_path.iterdir()) == [out]
