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
