"""Issue 12 items 5 and 9: the ambient calculation with extreme settings and values.

-ad 1e8 asked for 1e8 samples per hemisphere, all in memory at once (24 GB at 16x16 until
the OOM killer came); glow and reflectances near the top of the float range overflowed the
super-sampling budget into negative counts (a traceback). Memory is measured from outside
(the child's peak resident size) under an address-space limit that stops a regression before
it can take the machine down.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import read_picture
from pyrad.render.ambient.sampling import SAMPLE_BATCH, _hemisphere_batches, _runs_within

GIB = 1 << 30
BALL_UNDER_SKY = """void plastic grey
0
0
5 .5 .5 .5 0 0
grey sphere ball
0
0
4 0 0 0 1
void glow sky
0
0
4 1 1 1 0
sky source s
0
0
4 0 1 0 360
"""
VIEW = ["-vp", "0", "-3", "0", "-vd", "0", "1", "0", "-vh", "45", "-vv", "45"]


def compiled(tmp_path, text: str):
    (tmp_path / "s.rad").write_text(text)
    result = run_pyrad("oconv", "s.rad", cwd=tmp_path, check=True)
    (tmp_path / "s.oct").write_bytes(result.stdout)
    return tmp_path / "s.oct"


def peak_memory_of(command, cwd, address_limit=4 * GIB) -> tuple[subprocess.CompletedProcess,
                                                                 int]:
    """Run ``command``; its result and peak resident size in bytes (a fresh process that
    measures only the command, so earlier children of the test process do not count)."""
    probe = ("import resource, subprocess, sys\n"
             f"resource.setrlimit(resource.RLIMIT_AS, ({address_limit}, {address_limit}))\n"
             "r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL)\n"
             "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
    result = subprocess.run([sys.executable, "-c", probe, *map(str, command)], cwd=cwd,
                            capture_output=True, timeout=900)
    status, kilobytes = result.stdout.split()
    result.returncode = int(status)
    return result, int(kilobytes) * 1024


def rpict(scene, *options) -> list:
    return [sys.executable, "-m", "pyrad", "rpict", "-ab", "1", *VIEW, *options, scene]


def test_huge_ad_hemisphere_stays_under_a_gibibyte(tmp_path):
    scene = compiled(tmp_path, BALL_UNDER_SKY)
    result, peak = peak_memory_of(rpict(scene, "-x", "1", "-y", "1", "-ad", "100000000"),
                                  tmp_path)
    assert result.returncode == 0, result.stderr
    assert b"ambient divisions reduced" in result.stderr
    assert peak < GIB, f"peak resident memory {peak / 2**20:.0f} MiB"


@pytest.mark.slow
def test_huge_ad_picture_stays_under_a_gibibyte(tmp_path):
    """The issue's case: 16x16 at -ab 1 -ad 1e8 (about three minutes on two cores)."""
    scene = compiled(tmp_path, BALL_UNDER_SKY)
    result, peak = peak_memory_of(rpict(scene, "-x", "16", "-y", "16", "-ad", "100000000"),
                                  tmp_path)
    assert result.returncode == 0, result.stderr
    assert peak < GIB, f"peak resident memory {peak / 2**20:.0f} MiB"


def test_hemisphere_batches_cover_every_hemisphere_once_within_the_budget():
    rng = np.random.default_rng(5)
    n = rng.choice([0, 7, 23, 300, 1024], size=400)
    batches = _hemisphere_batches(n)
    seen = np.concatenate([rows for batch in batches for _, rows in batch])
    np.testing.assert_array_equal(np.sort(seen), np.flatnonzero(n > 0))
    for batch in batches:
        size = sum(ns * ns * len(rows) for ns, rows in batch)
        assert size <= SAMPLE_BATCH or (len(batch) == 1 and len(batch[0][1]) == 1)
        assert all(np.all(n[rows] == ns) for ns, rows in batch)
    small = np.array([7, 7, 23, 0, 23])
    assert len(_hemisphere_batches(small)) == 1      # usual sizes: one batch, as before


def test_runs_within_a_budget():
    assert _runs_within(np.array([3, 3, 3, 10, 1]), 6) == [(0, 2), (2, 3), (3, 4), (4, 5)]
    assert _runs_within(np.array([], np.int64), 6) == []


@pytest.mark.parametrize("glow, reflectance", [("1e200", ".5"), ("1", "1e300"),
                                               ("1e38", "1e38")])
def test_overflowing_ambient_values_give_a_finite_picture(tmp_path, glow, reflectance):
    text = (f"void glow hot\n0\n0\n4 {glow} {glow} {glow} 0\nhot sphere sun\n0\n0\n4 0 4 0 1\n"
            f"void plastic white\n0\n0\n5 {reflectance} {reflectance} {reflectance} 0 0\n"
            "white sphere ball\n0\n0\n4 0 0 0 1\n"
            "white polygon floor\n0\n0\n12 -5 -5 -1  5 -5 -1  5 5 -1  -5 5 -1\n")
    scene = compiled(tmp_path, text)
    result = run_pyrad(*rpict(scene, "-x", "16", "-y", "16", "-o", "p.hdr")[3:],
                       cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert b"Traceback" not in result.stderr
    picture, _ = read_picture(tmp_path / "p.hdr")
    assert np.isfinite(picture).all()
