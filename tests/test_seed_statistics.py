"""The conformance tests' comparison of two engines' per-seed estimates (tests/seed_statistics.py):
its standard error is Welch's, equal engines pass nearly always, a clearly worse one fails."""

import numpy as np
import pytest

import seed_statistics as stats


def test_standard_error_is_sample_deviation_over_root_n():
    values = [1.0, 2.0, 3.0, 4.0]
    assert stats.standard_error_of_mean(values) == pytest.approx(np.sqrt(5.0 / 3.0) / 2.0)
    with pytest.raises(ValueError):
        stats.standard_error_of_mean([1.0])


def test_limit_is_their_mean_plus_z_welch_errors():
    result = stats.compare_means([2.0, 4.0], [1.0, 1.0, 1.0], z=2.0)
    assert result.theirs == 1.0 and result.ours == 3.0
    assert result.standard_error == pytest.approx(1.0)       # sqrt(2) / sqrt(2), and 0
    assert result.limit == pytest.approx(3.0) and result.passes
    assert "ratio 3.000" in str(result)


def five_seed_trials(rng, ours_mean, trials=4000, sd=0.005, mean=0.114):
    """Simulated five-seed experiments with the IBL scene's measured noise (sd ~0.005)."""
    theirs = rng.normal(mean, sd, (trials, 5))
    ours = rng.normal(ours_mean, sd, (trials, 5))
    return [stats.compare_means(o, t).passes for o, t in zip(ours, theirs)]


def test_equal_engines_rarely_fail():
    passes = five_seed_trials(np.random.default_rng(1), ours_mean=0.114)
    assert np.mean(passes) > 0.98


def test_an_engine_twenty_percent_worse_fails():
    # the resolution five seeds give at this noise (simulated): 10 % worse passes ~30 % of
    # the time, 15 % worse ~3 %, 20 % worse practically never
    passes = five_seed_trials(np.random.default_rng(2), ours_mean=0.114 * 1.2)
    assert np.mean(passes) < 0.005


@pytest.mark.parametrize("p", [0.5, 0.9, 0.99, 1 - stats.SPREAD_LEVEL])
def test_f_quantile_matches_the_closed_forms(p):
    # F(2, 2) = X / (1 - X) with X uniform: P(F <= f) = f / (1 + f)
    assert stats.f_quantile(p, 2, 2) == pytest.approx(p / (1 - p), rel=1e-6)
    # F(4, 4): x = f / (1 + f) is Beta(2, 2), whose distribution function is x^2 (3 - 2x)
    x = stats.f_quantile(p, 4, 4) / (1 + stats.f_quantile(p, 4, 4))
    assert x * x * (3 - 2 * x) == pytest.approx(p, rel=1e-6)


def test_f_quantile_matches_the_tables():
    assert stats.f_quantile(0.99, 9, 9) == pytest.approx(5.351, abs=1e-3)
    assert stats.f_quantile(0.95, 4, 10) == pytest.approx(3.478, abs=1e-3)
    with pytest.raises(ValueError):
        stats.f_quantile(0.9, 1, 4)


def spread_trials(rng, ratio, seeds, trials=20000):
    """Fractions of simulated experiments (``seeds`` values an engine, pyrad's spread
    ``ratio`` times Radiance's) that compare_spreads calls above."""
    ours = rng.normal(0.85, 0.005 * ratio, (trials, seeds))
    theirs = rng.normal(0.85, 0.005, (trials, seeds))
    return np.mean([stats.compare_spreads(o, t).above for o, t in zip(ours, theirs)])


def test_equal_spreads_are_rarely_called_above():
    # the level is 0.135 %: 27 of 20000 expected
    assert spread_trials(np.random.default_rng(3), 1.0, 5) < 0.003


def test_a_spread_three_times_radiances_is_found_with_thirty_seeds():
    # the limit is x1.78 at 29 and 29 degrees of freedom: x3 passes it with probability
    # P(F(29, 29) < 9 / 1.78^2) = 0.997
    assert spread_trials(np.random.default_rng(4), 3.0, 30, trials=2000) > 0.99


def test_five_seeds_cannot_tell_the_sunny_scenes_ratio_from_chance():
    # speed_accuracy.md's no-cache row of the sunny scene: x4.63 over five seeds each, which
    # equal engines give about one time in two hundred (30 seeds each measured x1.04)
    ours = [0.8419, 0.8564, 0.8610, 0.8489, 0.8560]
    theirs = [0.8534, 0.8535, 0.8504, 0.8547, 0.8538]
    result = stats.compare_spreads(ours, theirs)
    assert result.ratio == pytest.approx(4.6, abs=0.05)       # (the values rounded)
    assert not result.above and result.limit == pytest.approx(6.77, abs=0.01)
