"""The tutorial's traditional scene (scenes/scene.rad, camera.vp, -ab 0) rendered by pyrad and by
Radiance, compared with Radiance's own picture measure (tests/picture_compare.py).

Converged references are 3x supersampled (-x 1200 -y 1200 -ps 1 -ss 32, then
pfilt -1 -x /3 -y /3 -r 0.6) with the sub-pixel positions STRATIFIED (-pj 0: a fixed 3x3 grid
per final pixel). Why not jittered (-pj 0.67, the default): the distant source is 2 degrees wide
and is seen through specular chains (floor mirror -> crystal ball, ball -> floor) in spots a
few percent of one 1200-pixel wide. A jittered render finds such a spot with a single sample
(a firefly of ~250 in one pixel) or misses it, so two jittered "converged" renders differ by
rare events, not by convergence: Radiance against itself over five seeds spans RMS 0.035 to
0.088 and pyrad's one picture lands at 0.091 to 0.098 because its draw happens to include one
such firefly (an ~11 % event per render; every Radiance render and pyrad agree on the spot when
the pixel is sampled densely). With -pj 0 the remaining randomness is rough specular
sampling (the gold ball), which -ss 32 converges: Radiance's seeds then differ by RMS ~0.001.
"""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

import picture_compare as pc
import seed_statistics as stats
from conftest import SCENES

# Statistical comparisons with Radiance's seed spread (also selectable by `pytest -m conformance`)
pytestmark = pytest.mark.conformance

SIZE = 400                    # final picture: -x 400 -y 400 (400x267 with the 60x40 view)
CONVERGED = ["-vf", "camera.vp", "-x", 3 * SIZE, "-y", 3 * SIZE, "-ps", 1, "-pj", 0, "-ss", 32]
REDUCE3 = ["-1", "-x", "/3", "-y", "/3", "-r", "0.6"]
DEFAULTS = ["-vf", "camera.vp", "-x", SIZE, "-y", SIZE]


# ---------------------------------------------------------------------------------------------
# the measure itself: analytic cases (checked once against radcompare built from Radiance 6's
# src/util/radcompare.c: RMS equal to its 5 printed digits, max to 1e-6, on random pictures;
# set PYRAD_RADCOMPARE to such a binary to repeat that check here)
def test_relative_difference_is_radcompares_rule():
    ref = np.array([[[1.0, 2.0, 3.0], [0.001, 0.001, 0.001], [2.0, 2.0, 1.0]]])
    tst = np.array([[[1.0, 2.0, 6.0], [0.002, 0.002, 0.002], [1.0, 3.0, 1.0]]])
    diff = pc.relative_differences(ref, tst)
    # grey 2 vs 3 -> 1/2.5; blue is the reference's largest channel: 3 vs 6 -> 3/4.5
    assert diff[0, 0] == pytest.approx([1 / 2.5, 3 / 4.5])
    # tiny values: the denominator is floored at 0.007
    assert diff[0, 1] == pytest.approx([0.001 / 0.007, 0.001 / 0.007])
    # red and green tie in the reference: red is taken (green only if strictly larger)
    assert diff[0, 2, 1] == pytest.approx(1.0 / 1.5)
    result = pc.compare_arrays(ref, tst)
    assert result.count == 6
    assert result.max == pytest.approx(3 / 4.5)
    assert result.rms == pytest.approx(np.sqrt(np.mean(diff ** 2)))
    assert not result.passes() and result.passes(rms_limit=0.5)


def test_identical_and_opposite_pictures():
    rng = np.random.default_rng(3)
    a = rng.random((5, 7, 3))
    assert pc.compare_arrays(a, a).max == 0.0
    # one value zero, the other large: the relative difference is 2, radcompare's worst
    assert pc.compare_arrays(a, np.zeros_like(a)).max == pytest.approx(2.0)
    with pytest.raises(ValueError):
        pc.compare_arrays(a, a[:, :6])


@pytest.mark.oracle
@pytest.mark.skipif(not os.environ.get("PYRAD_RADCOMPARE"),
                    reason="PYRAD_RADCOMPARE (a radcompare binary) not set")
def test_measure_agrees_with_radcompare(radiance, tmp_path):
    import subprocess
    from pyrad.image import write_picture

    rng = np.random.default_rng(7)
    for trial in range(8):
        h, w = rng.integers(2, 30, 2)
        a = rng.random((h, w, 3)) ** 3 * 10.0 ** rng.uniform(-3, 1)
        b = a * rng.lognormal(0, 0.5, a.shape)
        write_picture(tmp_path / "a.hdr", a.astype(np.float32))
        write_picture(tmp_path / "b.hdr", b.astype(np.float32))
        mine = pc.compare_arrays(pc.picture_values(radiance, tmp_path / "a.hdr"),
                                 pc.picture_values(radiance, tmp_path / "b.hdr"))
        out = subprocess.run([os.environ["PYRAD_RADCOMPARE"], "-h", "-v", "-rel", "0.007",
                              "-rms", "1e9", "-max", "1e9", tmp_path / "a.hdr",
                              tmp_path / "b.hdr"], capture_output=True, text=True).stdout
        assert mine.rms == pytest.approx(float(out.split()[-1]), rel=1e-4)


# ---------------------------------------------------------------------------------------------
# the tutorial scene
@pytest.fixture(scope="module")
def tutorial(radiance, tmp_path_factory):
    """Scratch directory with the scene, both octrees and the converged pictures."""
    work = pc.stage_scene([SCENES / "scene.rad", SCENES / "camera.vp"],
                          tmp_path_factory.mktemp("tutorial"))
    r_oct = pc.radiance_oconv(radiance, work, "scene.rad")
    p_oct = pc.pyrad_oconv(work, "scene.rad")
    return work, r_oct, p_oct


def radiance_converged(radiance, work, octree, name, extra=()):
    big = pc.radiance_rpict(radiance, octree, [*extra, *CONVERGED], work / f"{name}_big.hdr")
    return pc.radiance_pfilt(radiance, big, REDUCE3, work / f"{name}.hdr")


@pytest.mark.slow
@pytest.mark.oracle
def test_converged_picture_matches_radiances_converged_pictures(radiance, tutorial):
    """pyrad's distance to Radiance's converged pictures is held to Radiance's own spread.

    Five Radiance renders (-u- and four -u+ seeds; the mean over their ten pairs) against two
    pyrad renders (-u- and -u+; the mean over the ten pyrad-Radiance pairs): with only three
    Radiance renders and one pyrad render the ratio of the means moved between 1.08 and 1.23
    from run to run by seed luck alone."""
    work, r_oct, p_oct = tutorial
    refs = [radiance_converged(radiance, work, r_oct, "ref0")]
    refs += [radiance_converged(radiance, work, r_oct, f"ref{i}", ["-u+"]) for i in (1, 2, 3, 4)]
    mine = []
    for name, extra in (("pyrad_converged", []), ("pyrad_converged_u", ["-u+"])):
        big = pc.pyrad_rpict(p_oct, [*extra, *CONVERGED], work / f"{name}_big.hdr")
        mine.append(pc.pyrad_pfilt(big, REDUCE3, work / f"{name}.hdr"))
    reduced = {p: pc.reduce_picture(radiance, p, work) for p in [*refs, *mine]}
    spread = [pc.compare_arrays(reduced[a], reduced[b]) for a, b in itertools.combinations(refs, 2)]
    ours = [pc.compare_arrays(reduced[r], reduced[m]) for r in refs for m in mine]
    spread_rms = float(np.mean([c.rms for c in spread]))
    ours_rms = float(np.mean([c.rms for c in ours]))
    print(f"\nconverged {SIZE}px: Radiance seeds {[str(c) for c in spread]}"
          f"\n  pyrad vs Radiance {[str(c) for c in ours]}"
          f"\n  mean RMS pyrad {ours_rms:.5f} / Radiance {spread_rms:.5f} = "
          f"{ours_rms / spread_rms:.3f}")
    assert all(c.passes() for c in ours)
    assert ours_rms <= 1.2 * spread_rms


DEFAULT_SEEDS = 5


@pytest.mark.slow
@pytest.mark.oracle
def test_default_settings_error_no_worse_than_radiances(radiance, tutorial):
    """pyrad at rpict's defaults against the converged reference: no more than 1.1x the error
    of Radiance's own default-settings renders. One render's error is one draw (pixel jitter,
    the sun's spots in specular chains), so each engine renders five seeds (-u- and four -u+)
    and the means are compared within the standard error they leave (seed_statistics)."""
    work, r_oct, p_oct = tutorial
    reference = work / "ref0.hdr"
    if not reference.exists():
        radiance_converged(radiance, work, r_oct, "ref0")
    seeds = [["-u-"]] + [["-u+"]] * (DEFAULT_SEEDS - 1)
    theirs = [pc.compare_pictures(radiance, reference, pc.radiance_rpict(
        radiance, r_oct, [*DEFAULTS, *seed], work / f"radiance_default{i}.hdr"), work)
        for i, seed in enumerate(seeds)]
    ours = [pc.compare_pictures(radiance, reference, pc.pyrad_rpict(
        p_oct, [*DEFAULTS, *seed], work / f"pyrad_default{i}.hdr"), work)
        for i, seed in enumerate(seeds)]
    result = stats.compare_means([c.rms for c in ours], [1.1 * c.rms for c in theirs])
    print(f"\ndefaults {SIZE}px vs converged: Radiance {[str(c) for c in theirs]}"
          f"\n  pyrad {[str(c) for c in ours]}\n  against 1.1x Radiance: {result}")
    assert result.passes, str(result)
    assert max(c.max for c in ours) <= max(max(c.max for c in theirs), pc.MAX_LIMIT) + 1e-9


# ---------------------------------------------------------------------------------------------
# every view type on the tutorial scene (test_rpict covers the view geometry on a glow scene;
# this adds the shading). Deterministic settings: no jitter, every pixel, no specular sampling.
VIEW_TYPES = {
    "v": ["-vtv", "-vh", "60", "-vv", "40"],
    "l": ["-vtl", "-vh", "9", "-vv", "6"],
    "h": ["-vth", "-vh", "150", "-vv", "120"],
    "a": ["-vta", "-vh", "180", "-vv", "180"],
    "c": ["-vtc", "-vh", "200", "-vv", "90"],
    "s": ["-vts", "-vh", "150", "-vv", "100"],
}
DETERMINISTIC = ["-x", "96", "-y", "96", "-ps", "1", "-pj", "0", "-ss", "0"]


@pytest.mark.oracle
@pytest.mark.parametrize("vtype", list(VIEW_TYPES))
def test_each_view_type_of_the_tutorial_scene(radiance, tutorial, vtype):
    work, r_oct, p_oct = tutorial
    args = ["-vf", "camera.vp", *VIEW_TYPES[vtype], *DETERMINISTIC]
    theirs = pc.radiance_rpict(radiance, r_oct, args, work / f"view_{vtype}_radiance.hdr")
    ours = pc.pyrad_rpict(p_oct, args, work / f"view_{vtype}_pyrad.hdr")
    result = pc.compare_pictures(radiance, theirs, ours, work)
    print(f"\n-vt{vtype}: {result}")
    assert result.passes(rms_limit=0.02)
