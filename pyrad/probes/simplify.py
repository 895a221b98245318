"""Simplifying a probe sequence: keep probes only where the light really varies along the path
(the idea of Unger et al. 2013's adaptive 2D/4D structure: store the full data only where it
differs from what its neighbours predict).

A probe between two kept probes A (at position P_a) and B (P_b) is removed when the renderer's
linear interpolation between A and B at its position predicts it within ``tolerance``: with t
the parameter of its position's nearest point on the segment P_a P_b (clamped to [0, 1], what
pyrad.probes.path's nearest gives a point there), the interpolated probe is
A + t (B - A), the same arithmetic as the probeseq kernel, so where A and B agree it is A
exactly.

The error of a removed probe is radcompare's relative measure (Radiance's test rule,
src/util/radcompare.c), taken over all its pixels: per pixel the grey value (R+G+B)/3 and the
channel largest in the removed (reference) probe, each difference |a - b| / max((|a| + |b|)/2,
floor), floor 0.007 as radcompare's -rel (in the probes' radiance units); the probe's error is
the largest of those values. So a tolerance of 0.02 means no pixel of any removed probe is
predicted more than 2% wrong (or 0.02 x 0.007 absolute where it is dark). The first and the
last probe are always kept.

Where the path bends inside a removed run, the kept path is the chord between the run's ends,
so the path point a shaded point or ray is given may move; the probes between identical kept
ends are identical anyway, but a point nearer another part of the path may now pick that part.
On a straight stretch nothing moves, and the render does not change by a bit.

The search is greedy along the path: from the last kept probe a, the farthest b whose every
probe in between passes is found by doubling the step and then bisecting, so a run of L
probes costs O(L log L) probe comparisons instead of O(L^2). Bisection assumes that if b
fails, every later b fails too; where the light comes back (a light switched off and on) a
longer run may be missed, never a bad one taken: every removed probe is checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FLOOR = 0.007


@dataclass
class Simplified:
    kept: np.ndarray          # indices of the probes kept, in path order (first and last)
    error: np.ndarray         # (N,) each probe's error (0 for kept probes)

    @property
    def worst(self) -> int:
        """The probe of the largest error."""
        return int(np.argmax(self.error))


def relative_error(reference: np.ndarray, test: np.ndarray, floor: float = FLOOR) -> float:
    """radcompare's largest relative difference of two pictures (..., 3) (see the module)."""
    ref = np.asarray(reference, np.float64)
    tst = np.asarray(test, np.float64)
    grey_ref, grey_tst = ref.mean(axis=-1), tst.mean(axis=-1)
    # radcompare's color_check: green over red on ties, blue only if strictly larger
    channel = np.where(ref[..., 1] > ref[..., 0], 1, 0)
    channel = np.where(ref[..., 2] > np.take_along_axis(ref, channel[..., None], -1)[..., 0],
                       2, channel)
    peak_ref = np.take_along_axis(ref, channel[..., None], -1)[..., 0]
    peak_tst = np.take_along_axis(tst, channel[..., None], -1)[..., 0]
    worst = 0.0
    for a, b in ((grey_ref, grey_tst), (peak_ref, peak_tst)):
        scale = np.maximum(0.5 * (np.abs(a) + np.abs(b)), floor)
        worst = max(worst, float(np.max(np.abs(a - b) / scale)))
    return worst


def segment_parameter(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    """t in [0, 1] of the point of segment start..end nearest ``point``."""
    axis = end - start
    length2 = float(axis @ axis)
    if length2 == 0:
        return 0.0
    return float(np.clip((point - start) @ axis / length2, 0.0, 1.0))


def run_errors(pixels: np.ndarray, positions: np.ndarray, a: int, b: int,
               floor: float = FLOOR, stop_above: float = np.inf) -> np.ndarray:
    """Errors of the probes strictly between a and b predicted from a and b; stops at the
    first error above ``stop_above`` (the rest are left inf)."""
    errors = np.full(b - a - 1, np.inf)
    first = np.asarray(pixels[a], np.float64)
    last = np.asarray(pixels[b], np.float64)
    step = last - first
    for i in range(a + 1, b):           # one probe at a time: bounded memory, each vectorized
        t = segment_parameter(positions[i], positions[a], positions[b])
        errors[i - a - 1] = relative_error(pixels[i], first + t * step, floor)
        if errors[i - a - 1] > stop_above:
            break
    return errors


def simplify(pixels: np.ndarray, positions: np.ndarray, tolerance: float,
             floor: float = FLOOR) -> Simplified:
    """The probes to keep (see the module text) of a stack (N, rows, cols, 3) at positions
    (N, 3)."""
    count = len(pixels)
    positions = np.asarray(positions, np.float64)
    error = np.zeros(count)
    kept = [0]
    a = 0
    while a < count - 1:
        b, errors = _farthest(pixels, positions, a, tolerance, floor)
        error[a + 1:b] = errors
        kept.append(b)
        a = b
    return Simplified(np.array(kept), error)


def _farthest(pixels, positions, a: int, tolerance: float, floor: float):
    """The farthest b > a whose probes between a and b all pass, with their errors: b tried at
    a+2, a+4, a+8, ... (and the last probe), then bisected between the last pass and fail."""
    count = len(pixels)

    def passes(b):
        errors = run_errors(pixels, positions, a, b, floor, stop_above=tolerance)
        return bool(np.all(errors <= tolerance)), errors

    good, good_errors = a + 1, np.zeros(0)
    step = 1
    bad = None
    while good + step < count:              # doubling
        ok, errors = passes(good + step)
        if not ok:
            bad = good + step
            break
        good, good_errors = good + step, errors
        step *= 2
    if bad is None and good < count - 1:    # the end itself
        ok, errors = passes(count - 1)
        if ok:
            return count - 1, errors
        bad = count - 1
    while bad is not None and bad - good > 1:   # bisection between the last good and bad
        middle = (good + bad) // 2
        ok, errors = passes(middle)
        if ok:
            good, good_errors = middle, errors
        else:
            bad = middle
    return good, good_errors
