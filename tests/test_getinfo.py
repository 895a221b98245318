"""pyrad getinfo on pyrad's own compiled scene, and commands writing into a closed pipe.

A compiled scene starts with the information header Radiance's oconv writes for an octree
(with pyrad's format name) and the bounding cube where an octree keeps it, so Radiance's own
getinfo reads it, and pyrad's getinfo prints what Radiance's prints for it.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import run_pyrad

SCENE = """void plastic grey 0 0 5 .5 .5 .5 0 0
grey sphere ball 0 0 4 0.25 -1 2 1.5
grey polygon floor 0 0 12  -3 -3 0.1  3 -3 0.1  3 3 0.1  -3 3 0.1
"""


@pytest.fixture
def compiled(tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    scene = run_pyrad("oconv", "s.rad", cwd=tmp_path, check=True).stdout
    (tmp_path / "p.oct").write_bytes(scene)
    return tmp_path


@pytest.mark.oracle
@pytest.mark.parametrize("option", [[], ["-d"], ["+d"]])
def test_getinfo_prints_compiled_scene_header_as_radiance_does(radiance, compiled, option):
    theirs = radiance.run("getinfo", *option, "p.oct", cwd=compiled).stdout
    ours = run_pyrad("getinfo", *option, "p.oct", cwd=compiled, check=True).stdout
    assert ours == theirs
    assert b"bad header" not in ours


@pytest.mark.oracle
def test_compiled_scene_header_and_cube_match_radiance_octree(radiance, compiled):
    """The header is oconv's but for the format name; the cube is oconv's, to the digit
    (the polygon's 0.1 too, which pyrad stores as float32 for Embree)."""
    (compiled / "r.oct").write_bytes(radiance.run("oconv", "s.rad", cwd=compiled).stdout)
    octree = radiance.run("getinfo", "+d", "r.oct", cwd=compiled).stdout.decode()
    ours = run_pyrad("getinfo", "+d", "p.oct", cwd=compiled, check=True).stdout.decode()
    assert ours.replace("p.oct", "r.oct").replace("FORMAT=pyrad_scene",
                                                  "FORMAT=Radiance_octree") == octree


def _write_into_closed_pipe(command: list[str], env=None) -> subprocess.CompletedProcess:
    """Run ``command`` with its standard output a pipe whose reader is already gone (what
    `| head` leaves once head has its lines), deterministically."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run(command, stdout=write_end, stderr=subprocess.PIPE, timeout=120,
                              env=env)
    finally:
        os.close(write_end)


@pytest.mark.oracle
@pytest.mark.parametrize("args", [["rpict", "-help"], ["rtrace", "-help"], ["--help"],
                                  ["rpict", "-defaults"], ["gensky", "3", "21", "12"]])
def test_closed_pipe_is_silent_like_radiance(radiance, args):
    """Radiance's programs die quietly of SIGPIPE; pyrad's must not print a traceback."""
    program = args[0] if args[0] != "--help" else "rpict"
    options = ["-defaults"] if args[1:] in ([], ["-help"]) else args[1:]  # no -help there
    theirs = _write_into_closed_pipe([str(radiance.bindir / program), *options],
                                     env=radiance.env())
    assert theirs.stderr == b"" and theirs.returncode == -13     # SIGPIPE, no message
    ours = _write_into_closed_pipe([sys.executable, "-m", "pyrad", *args])
    assert ours.stderr == b"", ours.stderr.decode()
