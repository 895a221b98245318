"""pvalue, pflip and getinfo against Radiance's own programs, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import Header, write_picture


@pytest.fixture
def picture(tmp_path):
    rng = np.random.default_rng(5)
    rgb = (rng.random((17, 29, 3)) * 4).astype(np.float32)
    rgb[2:5] = 1.0
    header = Header()
    header.add_line("EXPOSURE=0.5")
    write_picture(tmp_path / "p.hdr", rgb, header)
    return tmp_path / "p.hdr"


PVALUE_OPTIONS = ["", "-h", "-H", "-d", "-h -H -d", "-u", "-b", "-pG", "-R", "-e +1",
                  "+e 3", "-g 2.2", "-df", "-dF", "-di", "+di", "-db", "-dw", "-dW", "-d -H"]


@pytest.mark.oracle
@pytest.mark.parametrize("opts", PVALUE_OPTIONS)
def test_pvalue_matches_radiance(radiance, picture, opts):
    args = opts.split()
    theirs = radiance.run("pvalue", *args, picture).stdout
    ours = run_pyrad("pvalue", *args, picture, check=True).stdout
    assert ours == theirs


@pytest.mark.oracle
@pytest.mark.parametrize("opts", ["-y 17 +x 29", "+y 17 -x 29", "+x 29 -y 17", "-u -y 17 +x 29",
                                  "-e +1 -y 17 +x 29"])
def test_pvalue_reverse_matches_radiance(radiance, picture, opts):
    values = radiance.run("pvalue", "-h", "-H", "-df", picture).stdout
    args = ["-r", "-h", "-df", *opts.split()]
    assert run_pyrad("pvalue", *args, input=values, check=True).stdout == \
        radiance.run("pvalue", *args, input=values).stdout


@pytest.mark.oracle
@pytest.mark.parametrize("opts", [["-h"], ["-v"], ["-h", "-v"], ["-c", "-h"]])
def test_pflip_matches_radiance(radiance, picture, tmp_path, opts):
    radiance.run("pflip", *opts, picture, tmp_path / "r.hdr")
    run_pyrad("pflip", *opts, picture, tmp_path / "o.hdr", check=True)
    assert (tmp_path / "o.hdr").read_bytes() == (tmp_path / "r.hdr").read_bytes()


@pytest.mark.oracle
@pytest.mark.parametrize("args", [[], ["-d"], ["+d"]])
def test_getinfo_matches_radiance(radiance, picture, args):
    assert run_pyrad("getinfo", *args, picture, "missing.hdr", check=True).stdout == \
        radiance.run("getinfo", *args, picture, "missing.hdr").stdout
    data = picture.read_bytes()
    assert run_pyrad("getinfo", *args, input=data, check=True).stdout == \
        radiance.run("getinfo", *args, input=data).stdout


@pytest.mark.oracle
def test_getinfo_add_lines_matches_radiance(radiance, picture):
    data = picture.read_bytes()
    args = ["-a", "VIEW= -vta -vh 180", "EXPOSURE=1.5"]
    assert run_pyrad("getinfo", *args, input=data, check=True).stdout == \
        radiance.run("getinfo", *args, input=data).stdout


def test_unsupported_pvalue_options_are_rejected(picture):
    for opt in (["-n"], ["-s", "10"], ["-pXYZ"], ["-q"]):
        result = run_pyrad("pvalue", *opt, picture)
        assert result.returncode == 2 and opt[0] in result.stderr.decode()
