"""Issue 12 item 27: pfilt reads options by their first letter, as Radiance's pfilt does,
and pyrad says when the rest of the word was ignored."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import write_picture


@pytest.fixture
def picture(tmp_path):
    rng = np.random.default_rng(3)
    write_picture(tmp_path / "p.hdr", rng.random((12, 12, 3)).astype(np.float32))
    return tmp_path / "p.hdr"


def pixels(data: bytes) -> bytes:
    return data.split(b"\n\n", 1)[1]


@pytest.mark.parametrize("odd, plain", [
    (["-xfoo", "4", "-y", "4"], ["-x", "4", "-y", "4"]),
    (["-1x", "-x", "4", "-y", "4"], ["-1", "-x", "4", "-y", "4"]),
    (["-bfoo", "-x", "6", "-y", "6"], ["-b", "-x", "6", "-y", "6"]),
])
def test_first_letter_options_work_and_warn(tmp_path, picture, radiance, odd, plain):
    ours = run_pyrad("pfilt", *odd, picture, cwd=tmp_path)
    assert ours.returncode == 0, ours.stderr
    reference = run_pyrad("pfilt", *plain, picture, cwd=tmp_path, check=True)
    assert pixels(ours.stdout) == pixels(reference.stdout)
    suffix = [w for w in odd if len(w) > 2][0]
    assert f"option '{suffix}' read as '{suffix[:2]}'".encode() in ours.stderr
    assert radiance.run("pfilt", *odd, picture, cwd=tmp_path, check=False).returncode == 0


def test_proper_options_do_not_warn(tmp_path, picture):
    result = run_pyrad("pfilt", "-x", "4", "-y", "4", "-er", "1", "-1", picture, cwd=tmp_path)
    assert result.returncode == 0 and b"warning" not in result.stderr


def test_closed_standard_output_is_quiet(tmp_path, picture):
    import subprocess
    import sys
    process = subprocess.run(f"'{sys.executable}' -m pyrad pfilt -x 4 -y 4 '{picture}' | "
                             "head -c 0", shell=True, capture_output=True, cwd=tmp_path)
    assert b"None" not in process.stderr and b"Traceback" not in process.stderr


def test_large_output_is_streamed(tmp_path, picture):
    """Issue 12 item 10: a 4000 x 4000 output from a 12 x 12 picture. Holding the output
    took ~890 MB of resident memory (float pixels, RGBE pixels, the encoded bytes); streamed
    by bands, ~190 MB, most of it the interpreter and numba. The pixels are the same as
    for the whole-picture path (pyrad.image.pfilt.pfilt, the numpy reference)."""
    import subprocess
    import sys
    probe = ("import resource, subprocess, sys\n"
             "r = subprocess.run(sys.argv[1:], stdout=open('big.hdr', 'wb'))\n"
             "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
    result = subprocess.run([sys.executable, "-c", probe, sys.executable, "-m", "pyrad",
                             "pfilt", "-x", "4000", "-y", "4000", str(picture)],
                            cwd=tmp_path, capture_output=True, check=True)
    status, kilobytes = map(int, result.stdout.split())
    assert status == 0
    assert kilobytes < 400 * 1024, f"{kilobytes // 1024} MiB"
    from pyrad.image import read_picture
    big, _ = read_picture(tmp_path / "big.hdr")
    assert big.shape == (4000, 4000, 3) and np.isfinite(big).all()
