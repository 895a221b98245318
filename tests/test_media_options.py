"""Media options without a medium: accepted, and the values are Radiance's (issue 14).

Radiance's rad writes -ms into every rpict command it makes, with no medium in the scene;
-ma, -mg and -ms act only through an extinction (-me, or mist), so they change nothing there.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad

SCENE = """void light lamp 0 0 3 100 100 100
lamp sphere bulb 0 0 4 0 0 3 0.2
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon floor 0 0 12  -3 -3 0  3 -3 0  3 3 0  -3 3 0
"""
RAYS = b"0 0 1 0 0 -1\n1 0.5 1 0 0 -1\n-1 -1 1 0.3 0.2 -1\n"
NOISE_FREE = ["-h", "-ov", "-ab", "0", "-ds", "0", "-dj", "0", "-u-"]
MEDIA = ["-ma", "0.5", "0.5", "0.5", "-mg", "0.3", "-ms", "0.5"]


def _values(stdout: bytes) -> np.ndarray:
    return np.array(stdout.split(), dtype=float).reshape(-1, 3)


@pytest.mark.oracle
def test_media_options_without_medium_give_radiances_values(radiance, tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    (tmp_path / "r.oct").write_bytes(radiance.run("oconv", "s.rad", cwd=tmp_path).stdout)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    theirs = _values(radiance.run("rtrace", *NOISE_FREE, *MEDIA, "r.oct", input=RAYS,
                                  cwd=tmp_path).stdout)
    ours = run_pyrad("rtrace", *NOISE_FREE, *MEDIA, "p.oct", input=RAYS, cwd=tmp_path)
    assert ours.returncode == 0, ours.stderr.decode()
    assert theirs.min() > 0.1
    np.testing.assert_allclose(_values(ours.stdout), theirs, rtol=2e-3)


def test_rpict_accepts_ms_as_rad_writes_it(tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    result = run_pyrad("rpict", "-vp", "0", "0", "2", "-vd", "0", "0", "-1", "-vu", "0", "1",
                       "0", "-x", "8", "-y", "8", "-ms", "0.2", "p.oct", cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode()


def test_a_medium_is_refused_by_name(tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    result = run_pyrad("rtrace", *NOISE_FREE, "-me", "0.1", "0.1", "0.1", "-ms", "0.5",
                       "p.oct", input=RAYS, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.decode().strip() == (
        "pyrad rtrace: error: -me 0.1 0.1 0.1: a participating medium is not supported yet "
        "(-ma, -mg and -ms are accepted: without one they change nothing)")
