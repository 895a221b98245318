"""Numerically careful quadratic roots for batches of rays.

Ray-quadric intersection reduces to ``a t^2 + 2 h t + c = 0`` (h is half the linear coefficient).
The textbook ``(-b +- sqrt(b^2 - 4ac)) / 2a`` loses every digit of the small root when
``b^2 >> 4ac`` (a distant origin looking at a small sphere); the form below computes the larger
magnitude root first and gets the other from the product of the roots, ``t0 t1 = c / a``.
"""

from __future__ import annotations

import numpy as np

FTINY = 1e-6
"""Radiance's FTINY (double build): hits at t <= FTINY are rejected as self-intersections."""


def dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (N, 3) arrays, summed in the fixed order (x + y) + z.

    np.einsum's summation order depends on numpy's SIMD paths (numpy 2.4 adds x + z first);
    the numba kernels must reproduce the reference bit for bit, so both spell it out."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def norm3(a: np.ndarray) -> np.ndarray:
    """Row-wise length of an (N, 3) array (same order as dot3)."""
    return np.sqrt(dot3(a, a))


def half_quadratic_roots(a: np.ndarray, h: np.ndarray, c: np.ndarray,
                         discriminant: np.ndarray | None = None):
    """Roots of ``a t^2 + 2 h t + c = 0``, as (near, far, real) with near <= far.

    ``real`` is False where there is no real root (near/far are NaN there).  Where ``a`` vanishes
    (the ray runs parallel to a cylinder's axis or to a cone's side line) the equation is linear
    and both roots are its single root.  ``discriminant`` (h^2 - a c) may be passed when the
    caller can compute it more accurately than this function could.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        disc = h * h - a * c if discriminant is None else discriminant
        sq = np.sqrt(np.maximum(disc, 0.0))
        q = -(h + np.copysign(sq, h))
        r0 = q / a
        r1 = c / q
        linear = np.abs(a) <= 1e-14 * (np.abs(h) + np.abs(c))
        r_lin = -c / (2.0 * h)
        r0 = np.where(linear, r_lin, r0)
        r1 = np.where(linear, r_lin, r1)
        real = np.where(linear, np.isfinite(r_lin), disc >= 0.0) & np.isfinite(r0) & np.isfinite(r1)
        near = np.where(real, np.minimum(r0, r1), np.nan)
        far = np.where(real, np.maximum(r0, r1), np.nan)
    return near, far, real
