"""Comparing two engines' noisy estimates of one quantity (an error or a seed spread).

A statistic measured from a handful of seeded renders is itself a random number: over five
seeds the tutorial IBL scene's error against the converged reference moves by +-5 % for
Radiance alone, as much as the engines differ. "pyrad's is no larger than Radiance's" is
therefore tested as: pyrad's mean exceeds Radiance's mean by no more than Z standard errors of
the difference of the two means (Welch's standard error from the per-seed values). With equal
engines such a test fails about once in a thousand runs; a pyrad that is worse by more than
what the seeds can resolve fails every time. The margin is printed with the result so a
reader sees how tight the test is.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# One-sided: an engine equal to Radiance exceeds 3 standard errors ~0.1 % of the time (more
# with five seeds' uncertain variance, still under ~1 %).
Z = 3.0


@dataclass(frozen=True)
class MeanComparison:
    ours: float
    theirs: float
    standard_error: float
    z: float

    @property
    def limit(self) -> float:
        return self.theirs + self.z * self.standard_error

    @property
    def passes(self) -> bool:
        return self.ours <= self.limit

    def __str__(self) -> str:
        return (f"mean pyrad {self.ours:.5f} vs Radiance {self.theirs:.5f} "
                f"(ratio {self.ours / self.theirs:.3f}; limit {self.limit:.5f} = Radiance + "
                f"{self.z:g} x standard error {self.standard_error:.5f})")


def standard_error_of_mean(values) -> float:
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        raise ValueError("a standard error needs at least two values")
    return float(np.std(values, ddof=1) / np.sqrt(values.size))


def compare_means(ours, theirs, z: float = Z) -> MeanComparison:
    """pyrad's per-seed values against Radiance's: the means and Welch's standard error."""
    error = float(np.hypot(standard_error_of_mean(ours), standard_error_of_mean(theirs)))
    return MeanComparison(float(np.mean(ours)), float(np.mean(theirs)), error, z)


# ---------------------------------------------------------------------------------------------
# spreads: is pyrad's standard deviation over seeds larger than Radiance's?
# One-sided, the normal tail beyond Z (0.135 %), as compare_means.
SPREAD_LEVEL = 0.5 * math.erfc(Z / math.sqrt(2.0))
_BETA_GRID = 200001


@functools.lru_cache(maxsize=None)       # the same few (p, d1, d2) over and over
def f_quantile(p: float, d1: int, d2: int) -> float:
    """The p quantile of Fisher's F distribution with (d1, d2) degrees of freedom, both at
    least 2. By way of the beta distribution (d1 F / (d1 F + d2) is Beta(d1/2, d2/2)), whose
    density, bounded for these shapes, is integrated numerically (trapezoids on a fine grid,
    normalised by its own total, so no gamma function is needed) and inverted."""
    if d1 < 2 or d2 < 2:
        raise ValueError("f_quantile needs at least 2 degrees of freedom (3 seeds) each")
    a, b = 0.5 * d1, 0.5 * d2
    x = np.linspace(0.0, 1.0, _BETA_GRID)
    pdf = np.power(x, a - 1) * np.power(1.0 - x, b - 1)       # 0 ** 0 is 1: d = 2 is uniform
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]))])
    cdf /= cdf[-1]
    q = float(np.interp(p, cdf, x))
    return d2 * q / (d1 * (1.0 - q))


@dataclass(frozen=True)
class SpreadComparison:
    ours: float                 # standard deviations over the seeds
    theirs: float
    seeds: tuple                # (pyrad's, Radiance's)
    limit: float                # the largest ratio equal spreads give but SPREAD_LEVEL

    @property
    def ratio(self) -> float:
        return self.ours / self.theirs if self.theirs > 0 else math.inf

    @property
    def above(self) -> bool:
        """pyrad's spread larger than Radiance's beyond what the seeds' chance explains."""
        return self.ratio > self.limit

    def verdict(self) -> str:
        if self.ratio <= 1:
            return "not above Radiance's"
        if self.above:
            return f"above Radiance's (more than the x{self.limit:.2f} chance allows)"
        return (f"above Radiance's by no more than chance gives with {self.seeds[0]} and "
                f"{self.seeds[1]} seeds (x{self.limit:.2f} at {100 * SPREAD_LEVEL:.3g} %)")


def compare_spreads(ours, theirs, level: float = SPREAD_LEVEL) -> SpreadComparison:
    """pyrad's per-seed values against Radiance's: their standard deviations and the ratio
    two engines with equal spreads exceed with probability ``level`` (the F test of the
    variances, normal values assumed): sqrt(F(1 - level; n1 - 1, n2 - 1)). Five seeds each
    resolve little: equal engines reach x2.5 one time in twenty and x7.3 one in a thousand."""
    ours, theirs = np.asarray(ours, float), np.asarray(theirs, float)
    limit = math.sqrt(f_quantile(1.0 - level, ours.size - 1, theirs.size - 1))
    return SpreadComparison(float(np.std(ours, ddof=1)), float(np.std(theirs, ddof=1)),
                            (ours.size, theirs.size), limit)
