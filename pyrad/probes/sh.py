"""Spherical-harmonic irradiance of light probes: 9 coefficients per colour channel (l <= 2).

Khoury 2009, section 3.2.1 (eqs. 3.7-3.15), after Ramamoorthi and Hanrahan 2001 ("An
efficient representation for irradiance environment maps"). The real basis, in this order,
with x y z the unit direction:

    0 Y00  = 0.282095                 3 Y11  = 0.488603 x
    1 Y1-1 = 0.488603 y               4 Y2-2 = 1.092548 xy      7 Y21 = 1.092548 xz
    2 Y10  = 0.488603 z               5 Y2-1 = 1.092548 yz      8 Y22 = 0.546274 (x^2 - y^2)
                                      6 Y20  = 0.315392 (3 z^2 - 1)

(Ramamoorthi and Hanrahan's signs, without the Condon-Shortley phase: eq. 3.15 is written for
them.) Projection (eq. 3.11 with each pixel's own solid angle instead of 4 pi / N, since an
angular map's pixels are not equal: the centre pixel sees 4 pi^2 times its area, the rim
nothing): k_lm = sum over pixels of Y_lm(w) L(w) dw, in radiance times steradians.
Reconstruction (eq. 3.15) gives the irradiance E(n) = integral of L(w) max(n.w, 0) dw over
the sphere for a unit normal n, truncated to l <= 2; Radiance's ambient value for a diffuse
surface of coefficient rho is rho E / pi.

Error of the truncation (tests/test_probe_tools.py): exact for a constant or a linear
environment (bands above 1 of a linear function are zero); within 1% of brute-force cosine
integration for smooth ones; for a sun-like spot (a disc of 0.5 degrees) it is the clamped
cosine's own error, up to 0.09 of the irradiance facing the sun (near the shadow line, where
the true value is 0; 6% over it facing the sun, 1/4 + 1/2 + 5/16 = 1.0625 of it).
"""

from __future__ import annotations

import numpy as np

from pyrad.probes.angular_pixels import PixelGrid

NAMES = ("Y00", "Y1-1", "Y10", "Y11", "Y2-2", "Y2-1", "Y20", "Y21", "Y22")
# eq. 3.14
C1, C2, C3, C4, C5 = 0.429043, 0.511664, 0.743125, 0.886227, 0.247708


def basis(directions: np.ndarray) -> np.ndarray:
    """The 9 basis functions (..., 9) at unit directions (..., 3)."""
    d = np.asarray(directions, np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
                     1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1),
                     1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=-1)


def project_stack(pixels: np.ndarray, grid: PixelGrid) -> np.ndarray:
    """Coefficients (N, 9, 3) of each probe of a stack (N, rows, cols, 3) whose pixels are
    ``grid``'s. One matrix product per probe: a stack of half floats is widened a probe at a
    time, never whole."""
    weighted = basis(grid.flat_directions()) * grid.flat_solid_angle()[:, None]   # (M, 9)
    out = np.empty((len(pixels), 9, 3))
    for k, probe in enumerate(pixels):
        out[k] = weighted.T @ grid.flat_pixels(probe)
    return out


def irradiance(coefficients: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """eq. 3.15: irradiance (..., 3) at unit normals (..., 3) from coefficients (..., 9, 3)
    (one set for all normals, or one per normal)."""
    n = np.asarray(normals, np.float64)
    x, y, z = (n[..., k, None] for k in range(3))
    k = np.asarray(coefficients, np.float64)
    return (C1 * k[..., 8, :] * (x * x - y * y) + C3 * k[..., 6, :] * z * z
            + C4 * k[..., 0, :] - C5 * k[..., 6, :]
            + 2 * C1 * (k[..., 4, :] * x * y + k[..., 7, :] * x * z + k[..., 5, :] * y * z)
            + 2 * C2 * (k[..., 3, :] * x + k[..., 1, :] * y + k[..., 2, :] * z))
