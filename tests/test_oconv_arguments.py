"""oconv's '!command' arguments (issue 14): Radiance's oconv reads an argument starting with
'!' as a command whose output is a scene file (test/renders: `oconv basic.mat gold.mat
'!xform -m gold ./vase.rad'`); pyrad runs pyrad generators in-process there, as in '!' lines.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad

MATERIALS = """void light gold 0 0 3 7 5 1
void plastic grey 0 0 5 .5 .5 .5 0 0
"""
VASE = """grey sphere ball 0 0 4 0 0 0 1
grey polygon base 0 0 12  -1 -1 -1  -1 1 -1  1 1 -1  1 -1 -1
"""
ARGUMENTS = ["m.mat", "!xform -m gold -t -2 0 0.5 ./vase.rad", "!genbox grey box 1 2 3"]
# rays onto the moved vase (gold), onto the box (grey, lit by the vase), and past both
RAYS = b"-2 0 -5 0 0 1\n-5 1.5 2 1 0 0\n4 4 4 1 0 0\n"


def _values(stdout: bytes) -> np.ndarray:
    return np.array(stdout.split(), dtype=float).reshape(-1, 3)


@pytest.mark.oracle
def test_command_arguments_make_radiances_scene(radiance, tmp_path):
    (tmp_path / "m.mat").write_text(MATERIALS)
    (tmp_path / "vase.rad").write_text(VASE)
    (tmp_path / "r.oct").write_bytes(radiance.run("oconv", *ARGUMENTS, cwd=tmp_path).stdout)
    ours = run_pyrad("oconv", *ARGUMENTS, cwd=tmp_path)
    assert ours.returncode == 0, ours.stderr.decode()
    (tmp_path / "p.oct").write_bytes(ours.stdout)
    options = ["-h", "-ov", "-ab", "0", "-ds", "0", "-dj", "0", "-u-"]
    theirs = _values(radiance.run("rtrace", *options, "r.oct", input=RAYS,
                                  cwd=tmp_path).stdout)
    assert theirs[0, 0] == 7 and theirs[1, 0] > 0.01 and theirs[2, 0] == 0
    traced = run_pyrad("rtrace", *options, "p.oct", input=RAYS, cwd=tmp_path, check=True)
    np.testing.assert_allclose(_values(traced.stdout), theirs, rtol=2e-3)


def test_command_argument_errors_name_the_command(tmp_path):
    (tmp_path / "m.mat").write_text(MATERIALS)
    result = run_pyrad("oconv", "m.mat", "!genbox grey box 1 2", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stderr.decode().startswith(
        "pyrad oconv: error: inline command '!genbox grey box 1 2': genbox: usage:")
    result = run_pyrad("oconv", "m.mat", "!cat m.mat", cwd=tmp_path)
    assert "'cat' is not a pyrad generator" in result.stderr.decode()
    allowed = run_pyrad("oconv", "--allow-commands", "!cat m.mat", "!genbox grey b 1 1 1",
                        cwd=tmp_path)
    assert allowed.returncode == 0, allowed.stderr.decode()
