"""Radiance's picture comparison (radcompare's arithmetic), shared by `pyrad radcompare`, the
test suite's conformance measure (tests/picture_compare.py) and the Python API.

Per pixel radcompare checks two values (src/util/radcompare.c, color_check and real_check):

- the grey value (R+G+B)/3 (in double precision: Radiance adds its float channels in single
  precision, which for pixels decoded from RGBE, 9-bit mantissas of one exponent, is exact);
- the channel that is largest in the REFERENCE pixel (green over red when greater, then blue
  only when strictly greater than that), the same channel of the test pixel.

Each difference is relative, |a-b| / ((|a|+|b|)/2) with the denominator floored at ``rel_min``,
or absolute when ``rel_min`` is 0 or less. radcompare fails at the first value over ``max_lim``
(scan order, grey before peak; a negative ``max_lim`` checks none), otherwise when the RMS over
all values (two per pixel) exceeds ``rms_lim``. Here every value is computed at once, so the
numbers (largest and RMS difference over the whole picture) are there even when a value fails.

``reduce_128`` is the reduction the test suite and Radiance's render tests apply before
comparing pictures of different sizes: ``pfilt -1 -r 1 -x 128 -y 128 -pa 1``, by pyrad's pfilt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# radcompare's defaults (radcompare.c) and the limits Radiance's render tests use.
DEFAULT_REL_MIN = 1e-5
DEFAULT_RMS_LIMIT = 0.01
DEFAULT_MAX_LIMIT = 0.25
TEST_REL_MIN = 0.007
TEST_RMS_LIMIT = 0.1
TEST_MAX_LIMIT = 1.5
REDUCE_WORDS = ("-1", "-r", "1", "-x", "128", "-y", "128", "-pa", "1")


@dataclass(frozen=True)
class Comparison:
    """radcompare's numbers for two pictures: largest and RMS relative difference."""

    max: float
    rms: float
    count: int           # values compared (two per pixel)

    def passes(self, rms_limit: float = TEST_RMS_LIMIT, max_limit: float = TEST_MAX_LIMIT) -> bool:
        return (max_limit < 0 or self.max <= max_limit) and self.rms <= rms_limit

    def __str__(self) -> str:
        return f"max {self.max:.4f} rms {self.rms:.4f} ({self.count} values)"


def compared_values(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """The values radcompare compares for two (H, W, 3) pictures, shape (H, W, 2, 2):
    [..., 0, :] the grey values (reference, test), [..., 1, :] the reference pixel's largest
    channel in both pictures."""
    ref = np.asarray(reference)
    tst = np.asarray(test)
    if ref.shape != tst.shape or ref.ndim != 3 or ref.shape[2] != 3:
        raise ValueError(f"pictures differ in size: {ref.shape} and {tst.shape}")
    ref64 = ref.astype(np.float64, copy=False)
    tst64 = tst.astype(np.float64, copy=False)
    grey_ref = ref64.sum(axis=2) * (1.0 / 3.0)
    grey_tst = tst64.sum(axis=2) * (1.0 / 3.0)
    # color_check: green if G > R else red; then blue if B > that (strict comparisons)
    channel = np.where(ref64[..., 1] > ref64[..., 0], 1, 0)
    channel = np.where(ref64[..., 2] > np.take_along_axis(ref64, channel[..., None], 2)[..., 0],
                       2, channel)
    peak_ref = np.take_along_axis(ref64, channel[..., None], 2)[..., 0]
    peak_tst = np.take_along_axis(tst64, channel[..., None], 2)[..., 0]
    return np.stack([np.stack([grey_ref, grey_tst], -1), np.stack([peak_ref, peak_tst], -1)], 2)


def value_differences(a: np.ndarray, b: np.ndarray, rel_min: float) -> np.ndarray:
    """real_check's difference of value arrays: relative (floored at rel_min) when rel_min > 0,
    else absolute."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    diff = np.abs(a - b)
    if rel_min > 0:
        diff = diff / np.maximum(0.5 * (np.abs(a) + np.abs(b)), rel_min)
    return diff


def relative_differences(reference: np.ndarray, test: np.ndarray,
                         rel_min: float = TEST_REL_MIN) -> np.ndarray:
    """radcompare's per-value differences of two (H, W, 3) pictures, shape (H, W, 2):
    [..., 0] grey value, [..., 1] the reference pixel's largest channel."""
    values = compared_values(reference, test)
    return value_differences(values[..., 0], values[..., 1], rel_min)


def summarize(diff: np.ndarray) -> Comparison:
    """Largest and RMS of an array of per-value differences."""
    if diff.size == 0:
        return Comparison(0.0, 0.0, 0)
    flat = diff.reshape(-1)
    return Comparison(float(flat.max()), float(math.sqrt(np.mean(flat * flat))), int(flat.size))


def compare_arrays(reference: np.ndarray, test: np.ndarray,
                   rel_min: float = TEST_REL_MIN) -> Comparison:
    """The measure on two pictures of one size (already reduced where sizes differ)."""
    return summarize(relative_differences(reference, test, rel_min))


def first_over(diff: np.ndarray, max_lim: float) -> int | None:
    """Flat index (scan order, grey before peak) of the first difference over max_lim, the one
    radcompare stops at; None when none is (or max_lim < 0: no limit)."""
    if max_lim < 0 or diff.size == 0:
        return None
    over = np.flatnonzero(diff.reshape(-1) > max_lim)
    return int(over[0]) if over.size else None


def pixel_differences(reference: np.ndarray, test: np.ndarray,
                      rel_min: float = TEST_REL_MIN) -> np.ndarray:
    """Per pixel the larger of the two compared differences, (H, W): what a heat map shows."""
    return relative_differences(reference, test, rel_min).max(axis=2)


def reduce_128(rgb: np.ndarray, header=None) -> np.ndarray:
    """``pfilt -1 -r 1 -x 128 -y 128 -pa 1`` of a picture (pyrad's pfilt, in process)."""
    from pyrad.image.header import XYZE_FORMAT, Header
    from pyrad.image.pfilt import PictureInfo, PfiltSettings, pfilt, view_wraps
    from pyrad.image.rgbe import float_to_rgbe, rgbe_to_float

    pixels = np.asarray(rgb, dtype=np.float32)
    header = header if header is not None else Header()
    settings = PfiltSettings(ncols=128, nrows=128, out_aspect=1.0, single_pass=True, radius=1.0)
    info = PictureInfo(xres=pixels.shape[1], yres=pixels.shape[0], ymajor=True,
                       pixaspect=header.pixaspect, exposure=header.exposure,
                       xyz=header.format == XYZE_FORMAT, wrap=view_wraps(header.view, True))
    reduced = pfilt(pixels, settings, info).pixels
    # as written to an RGBE file and read back: the values Radiance's pfilt | radcompare see
    return rgbe_to_float(float_to_rgbe(reduced))
