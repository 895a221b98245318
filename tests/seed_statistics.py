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
