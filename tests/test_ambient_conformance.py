"""The ambient calculation (-ab) in whole pictures, against Radiance 6 (issue "Ambient bounces").

Measure: Radiance's own picture comparison (tests/picture_compare.py: both pictures reduced by
the oracle's `pfilt -1 -r 1 -x 128 -y 128 -pa 1`, RMS of radcompare's relative differences).
Stochastic renders are compared with converged references and held to Radiance's own error at
the same settings or to Radiance's spread between seeds (DESIGN.md, "Conformance").

1. The tutorial's IBL scene (scenes/scene_ibl.rad) lit by an overcast-sky angular-map probe
   that Radiance makes (tests/ibl_probe.py), at the tutorial's settings and converged.
2. -ab 2 and -ab 3 on the traditional scene (scenes/scene.rad) at fine cache settings.
3. Stability over five -u+ seeds at the tutorial's settings; no NaN or Inf anywhere.

Sizes (the slow pass must stay well under 30 minutes on 2 cores): final pictures -x 128 -y 128
(128x85 with camera.vp's 60x40 view, which is also what the measure reduces to), references
3x supersampled (384x256). Radiance's pictures are rendered once per session (ReferenceStore,
keyed by command line) and shared by the tests. Measured on a loaded 2-core machine: the IBL
tests ~5 min together, -ab 2 ~3 min, -ab 3 ~10 min (2026-12-12; on 2026-12-18 pyrad's -ab 3
render took 15-21 s, Radiance's 5-12 s, and the whole slow pass 16 minutes).
"""

from __future__ import annotations

import itertools
import numpy as np
import pytest

import ibl_probe as ibl
import picture_compare as pc
import seed_statistics as stats
from conftest import SCENES

# Statistical comparisons with Radiance's seed spread (also selectable by `pytest -m conformance`)
pytestmark = [pytest.mark.oracle, pytest.mark.conformance]

SIZE = 128


# ---------------------------------------------------------------------------------------------
# fixtures: the session's store of Radiance pictures, the two staged scenes
@pytest.fixture(scope="session")
def store(radiance, tmp_path_factory):
    return ibl.ReferenceStore(radiance, tmp_path_factory.mktemp("radiance_references"))


class Staged:
    """A scene staged in a scratch directory, compiled by both engines."""

    def __init__(self, radiance, work, scene_name, depends):
        self.work = work
        self.radiance_octree = pc.radiance_oconv(radiance, work, scene_name)
        self.pyrad_octree = pc.pyrad_oconv(work, scene_name)
        self.digest = ibl.scene_digest(work, depends)
        self.reduced_cache: dict = {}

    def reduced(self, radiance, picture):
        """The measure's 128 reduction of a picture (decoded by Radiance), computed once."""
        if picture not in self.reduced_cache:
            values = pc.reduce_picture(radiance, picture, self.work)
            assert np.all(np.isfinite(values)), f"{picture.name}: NaN or Inf after pfilt"
            self.reduced_cache[picture] = values
        return self.reduced_cache[picture]

    def compare(self, radiance, reference, test) -> pc.Comparison:
        return pc.compare_arrays(self.reduced(radiance, reference), self.reduced(radiance, test))


@pytest.fixture(scope="module")
def ibl_scene(radiance, tmp_path_factory):
    work = tmp_path_factory.mktemp("ambient_ibl")
    scene = ibl.stage_ibl_scene(radiance, work)
    return Staged(radiance, work, scene.name, [scene.name, ibl.PROBE_NAME, "camera.vp"])


@pytest.fixture(scope="module")
def traditional_scene(radiance, tmp_path_factory):
    work = pc.stage_scene([SCENES / "scene.rad", SCENES / "camera.vp"],
                          tmp_path_factory.mktemp("ambient_traditional"))
    return Staged(radiance, work, "scene.rad", ["scene.rad", "camera.vp"])


def pyrad_picture(staged: Staged, args, name: str):
    return pc.pyrad_rpict(staged.pyrad_octree, args, staged.work / f"{name}.hdr")


def pyrad_converged(staged: Staged, settings, name: str):
    big = pyrad_picture(staged, [*settings, *ibl.converged_view(SIZE)], f"{name}_big")
    return pc.pyrad_pfilt(big, ibl.CONVERGED_FILTER, staged.work / f"{name}.hdr")


def assert_finite_picture(radiance, picture):
    """Every pixel of the picture itself (not only its reduction) decodes to finite values."""
    values = pc.picture_values(radiance, picture)
    assert values.size and np.all(np.isfinite(values)), f"{picture.name}: NaN or Inf"


IBL_CONVERGED = ["-ab", "1", *ibl.CONVERGED_AMBIENT]
TUTORIAL_FINAL = [*ibl.TUTORIAL, *ibl.final_view(SIZE)]


# ---------------------------------------------------------------------------------------------
# the probe itself: both engines read Radiance's probe the same way (fast, deterministic)
def test_overcast_probe_is_what_angmap_expects(radiance, ibl_scene):
    """The probe's centre is the tutorial's +z horizon, its top the zenith (brightest), its
    bottom the ground; the corners outside the 360-degree circle are black."""
    probe = pc.picture_values(radiance, ibl_scene.work / ibl.PROBE_NAME)
    n = probe.shape[0]
    grey = probe.mean(axis=2)
    def at_altitude(degrees):            # on the vertical through the centre (south)
        return grey[int(round(n / 2 - 0.5 - degrees / 360.0 * n)), n // 2]
    # CIE overcast: (1 + 2 sin(altitude)) / 3 of the zenith; gensky's ground is uniform,
    # 0.8 * 7/9 / pi ~ 0.1556 of the zenith (its "ground ambient level" line)
    for altitude in (10.0, 30.0, 60.0, 88.0):
        expected = (1.0 + 2.0 * np.sin(np.radians(altitude))) / 3.0
        assert at_altitude(altitude) == pytest.approx(expected, rel=0.03), altitude
    assert at_altitude(-10.0) == pytest.approx(0.1556, rel=0.03)
    assert at_altitude(-60.0) == pytest.approx(0.1556, rel=0.03)
    assert grey[0, 0] == 0.0 and grey[-1, -1] == 0.0


def test_ibl_scene_deterministic_settings_agree(radiance, ibl_scene):
    """-ab 0 (no ambient) through the probe: mirrors and the crystal show the same probe.
    Catches a probe or scene mix-up before the expensive tests."""
    args = ["-ab", "0", "-x", 64, "-y", 64, "-vf", "camera.vp", "-ps", 1, "-pj", 0, "-ss", 0,
            "-st", 0, "-lr", 8, "-lw", 0]
    theirs = pc.radiance_rpict(radiance, ibl_scene.radiance_octree, args,
                               ibl_scene.work / "ab0_radiance.hdr")
    ours = pyrad_picture(ibl_scene, args, "ab0_pyrad")
    result = pc.compare_pictures(radiance, theirs, ours, ibl_scene.work)
    print(f"\nIBL -ab 0 deterministic: {result}")
    assert result.passes(rms_limit=0.02)


# ---------------------------------------------------------------------------------------------
# 1. the tutorial's IBL scene
SEEDS = 5


@pytest.fixture(scope="module")
def ibl_seed_runs(radiance, store, ibl_scene):
    """Five -u+ renders at the tutorial's settings by each engine (shared by two tests)."""
    s = ibl_scene
    args = [*TUTORIAL_FINAL, "-u+"]
    theirs = [store.rpict(s.radiance_octree, s.digest, args, tag=f"seed {i}")
              for i in range(SEEDS)]
    ours = [pyrad_picture(s, args, f"ibl_seed{i}_pyrad") for i in range(SEEDS)]
    return theirs, ours


@pytest.mark.slow
def test_ibl_tutorial_settings_error_no_worse_than_radiances(radiance, store, ibl_scene,
                                                            ibl_seed_runs):
    """At the tutorial's settings pyrad's distance to the converged reference is no larger
    than Radiance's own tutorial-settings renders'. One render's error varies by several
    percent from seed to seed (measured over five seeds: Radiance 0.105-0.122, pyrad
    0.112-0.116), as much as the engines differ, so the errors of the five -u+ renders of each
    engine are compared as means, within the standard error five seeds leave (seed_statistics:
    the mean ratio has come out 0.965, 1.002 and 1.008 in three runs)."""
    s = ibl_scene
    reference = store.converged(s.radiance_octree, s.digest, [*IBL_CONVERGED, "-u-"], SIZE)
    theirs, ours = ibl_seed_runs
    radiance_errors = [s.compare(radiance, reference, p) for p in theirs]
    pyrad_errors = [s.compare(radiance, reference, p) for p in ours]
    result = stats.compare_means([c.rms for c in pyrad_errors],
                                 [c.rms for c in radiance_errors])
    print(f"\nIBL tutorial settings {SIZE}px vs converged, {SEEDS} seeds: RMS Radiance "
          f"{[round(c.rms, 4) for c in radiance_errors]} pyrad "
          f"{[round(c.rms, 4) for c in pyrad_errors]}; {result}"
          f"; max Radiance {max(c.max for c in radiance_errors):.3f} "
          f"pyrad {max(c.max for c in pyrad_errors):.3f}")
    assert result.passes, str(result)


# Radiance's converged renders compared: -u- and CONVERGED_SEEDS - 1 -u+ seeds. With one pair
# the test was a coin toss: its ratio came out 0.868, 1.176 and 1.305 in three runs of the
# same pyrad picture (2026-12-18; pyrad -u- against Radiance -u- 0.0275 every time, Radiance
# -u- against its -u+ 0.0211 to 0.0294), so the spread is the mean over the renders' pairs
# and pyrad's difference the mean over the renders, as in the -ab 2 and -ab 3 tests.
# Measured with 21 Radiance -u+ renders and 13 pyrad -u+ renders besides the -u- ones, over
# random reference sets (10/50/90 %, share over 1.2): Radiance standing in 0.93/0.99/1.08
# (0.4 %), pyrad's -u+ renders 0.94/0.99/1.05 (none), so no bias; pyrad's -u- render, the
# test's, 1.03/1.06/1.11 with four -u+ references (over 1.2 for 1.8 % of sets) and
# 1.03/1.07/1.11 with five (0.4 %).
CONVERGED_SEEDS = 6


@pytest.mark.slow
def test_ibl_converged_matches_radiances_seed_spread(radiance, store, ibl_scene):
    """pyrad converged against Radiance converged: no more than 1.2x the difference between
    Radiance converged renders with different seeds (-u- and -u+: the mean over pairs)."""
    s = ibl_scene
    refs = [store.converged(s.radiance_octree, s.digest, [*IBL_CONVERGED, "-u-"], SIZE)]
    refs += [store.converged(s.radiance_octree, s.digest, [*IBL_CONVERGED, "-u+"], SIZE,
                             tag=f"seed {i}") for i in range(1, CONVERGED_SEEDS)]
    assert len({p.read_bytes() for p in refs}) == len(refs), "Radiance's seeds repeated"
    ours = pyrad_converged(s, [*IBL_CONVERGED, "-u-"], "ibl_converged_pyrad")
    assert_finite_picture(radiance, ours)
    spreads = [s.compare(radiance, a, b) for a, b in itertools.combinations(refs, 2)]
    against = [s.compare(radiance, ref, ours) for ref in refs]
    spread_rms = float(np.mean([c.rms for c in spreads]))
    ours_rms = float(np.mean([c.rms for c in against]))
    print(f"\nIBL converged {SIZE}px: Radiance seeds {[str(c) for c in spreads]}; pyrad vs "
          f"Radiance {[str(c) for c in against]}; ratio {ours_rms / spread_rms:.3f}")
    assert ours_rms <= 1.2 * spread_rms


# ---------------------------------------------------------------------------------------------
# 2. more bounces on the traditional scene
# "Converged" here is the cache at finer settings than the tutorial's, rendered at the final
# size with one stratified sample per pixel (-ps 1 -pj 0: see tests/test_tutorial_conformance.py
# for the sun seen through specular chains). No cache (-aa 0) costs ~ad^ab rays a pixel, and
# even -aa 0.1 -ad 512 -as 256 -ar 64 took Radiance 134 s at -ab 3 (pyrad ~10x that): beyond the
# slow pass's budget. The tolerance is Radiance's own spread at these settings.
MULTIBOUNCE = ["-aa", "0.2", "-ad", "256", "-as", "128", "-ar", "16", "-lw", "1e-4",
               "-ss", "8", "-ps", "1", "-pj", "0", *ibl.final_view(SIZE)]


# Radiance renders compared: -u- and RADIANCE_SEEDS - 1 -u+ seeds, the -u+ ones frozen in
# tests/radiance_frozen (tests/frozen_references.py), so the test is deterministic. The statistic
# is pyrad's -u- render's mean RMS against them over their own mean pairwise RMS; its limit is
# the larger of 1.2 and the 90th percentile of the same ratio for each Radiance render standing in
# against the others (leave-one-out), because at these settings a render now and then has a
# bright patch (an ambient record made by a light ray, -ss 8's specular samples: weight ~0.1,
# 7 x 7 divisions, the largest radius, with an outlying value), Radiance's as well as pyrad's.
RADIANCE_SEEDS = 17


def leave_one_out_ratios(staged, radiance, refs) -> list[float]:
    """Each Radiance render's mean RMS against the others, over the others' mean pairwise RMS."""
    ratios = []
    for k, standing_in in enumerate(refs):
        others = [r for j, r in enumerate(refs) if j != k]
        against = np.mean([staged.compare(radiance, r, standing_in).rms for r in others])
        spread = np.mean([staged.compare(radiance, a, b).rms
                          for a, b in itertools.combinations(others, 2)])
        ratios.append(float(against / spread))
    return ratios


@pytest.mark.slow
@pytest.mark.parametrize("bounces", [2, 3])
def test_traditional_scene_more_bounces_converged(radiance, store, traditional_scene, bounces):
    s = traditional_scene
    settings = ["-ab", bounces, *MULTIBOUNCE]
    # the differences sit in a few dark pixels by the crystal ball (values ~0.005, where
    # radcompare's 0.007 floor makes every difference large): few renders are too few
    refs = [store.rpict(s.radiance_octree, s.digest, [*settings, "-u-"])]
    refs += [store.rpict(s.radiance_octree, s.digest, [*settings, "-u+"], tag=f"seed {i}")
             for i in range(1, RADIANCE_SEEDS)]
    assert len({p.read_bytes() for p in refs}) == len(refs), "Radiance's seeds repeated"
    ours = pyrad_picture(s, [*settings, "-u-"], f"ab{bounces}_pyrad")
    assert_finite_picture(radiance, ours)
    spreads = [s.compare(radiance, a, b) for a, b in itertools.combinations(refs, 2)]
    against = [s.compare(radiance, ref, ours) for ref in refs]
    spread_rms = float(np.mean([c.rms for c in spreads]))
    ours_rms = float(np.mean([c.rms for c in against]))
    null = leave_one_out_ratios(s, radiance, refs)
    limit = max(1.2, float(np.quantile(null, 0.9)))
    print(f"\n-ab {bounces} fine cache {SIZE}px: pyrad vs Radiance "
          f"{[str(c) for c in against]}; ratio {ours_rms / spread_rms:.3f} (limit {limit:.3f}); "
          f"Radiance leave-one-out {sorted(round(r, 3) for r in null)}")
    # radcompare's absolute max rule (1.5) fails Radiance against itself here (a few dark
    # pixels by the crystal ball), so the max is held to Radiance's own largest seed difference
    assert max(c.max for c in against) <= max(1.5, 1.2 * max(c.max for c in spreads))
    assert ours_rms <= limit * spread_rms


# ---------------------------------------------------------------------------------------------
# 3. stability over seeds
def seed_spreads(reduced: list[np.ndarray]) -> list[float]:
    """Each run's RMS relative difference from the mean of the runs (all reduced pictures)."""
    mean = np.mean(reduced, axis=0)
    return [pc.compare_arrays(mean, r).rms for r in reduced]


@pytest.mark.slow
def test_ibl_tutorial_settings_stable_over_seeds(radiance, ibl_scene, ibl_seed_runs):
    """Five -u+ runs each: pyrad's per-run spread (RMS from the runs' mean) is no larger than
    Radiance's, as means within the standard error five seeds leave (seed_statistics; Radiance's
    own per-run spreads range over +-5 %); no pyrad run is an outlier (a broken seed: farther
    from the mean than 1.25x Radiance's worst run); every pyrad picture is finite."""
    s = ibl_scene
    theirs, ours = ibl_seed_runs
    for picture in ours:
        assert_finite_picture(radiance, picture)
    radiance_spread = seed_spreads([s.reduced(radiance, p) for p in theirs])
    pyrad_spread = seed_spreads([s.reduced(radiance, p) for p in ours])
    assert len({p.read_bytes() for p in ours}) == SEEDS, "-u+ runs gave identical pictures"
    result = stats.compare_means(pyrad_spread, radiance_spread)
    print(f"\nIBL tutorial settings, {SEEDS} seeds: Radiance spreads "
          f"{np.round(radiance_spread, 4).tolist()} pyrad {np.round(pyrad_spread, 4).tolist()}"
          f"; {result}")
    assert result.passes, str(result)
    assert max(pyrad_spread) <= 1.25 * max(radiance_spread)
