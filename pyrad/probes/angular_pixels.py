"""The pixels of an angular-map probe as the renderer sees them: a direction and a solid angle
each, for integrating the probe over the sphere (spherical harmonics, Voronoi down-sampling,
irradiance).

The angular map is what cal/angmap.cal reads: +z at the centre (0.5, 0.5), +y up, the distance
from the centre proportional to the angle from +z (r = theta / pi in units where the rim is at
r = 1), -z all around the rim (pyrad.probes.mappings.angular_to_direction inverts it).

Pixel positions follow colorpict (pyrad.patterns.picture), which is how a probe lights a
render: pixel k of n sits at coordinate k / (n - 1) of its side, and the value between pixels
is interpolated. So each pixel stands for the cell of one pixel spacing centred on it (half
cells on the edges); its solid angle is the integral over that cell of the map's area
element, dw = 4 pi^2 sinc(r) du dv (sin(theta) dtheta dphi with theta = pi r), zero outside
the circle; a pixel whose own position is outside the circle (black in a captured angular
map) stands for nothing. The integral is a midpoint rule on SUBSAMPLES x SUBSAMPLES points per
cell. The exact total over the pixels inside is 4 pi less the slivers at the rim that belong
to pixels outside, and the sum is scaled to 4 pi (before the scaling, measured: 16x16
4 pi (1 - 3e-3), 64x64 (1 - 1.7e-4), 512x512 (1 - 2e-6)): the rim is the single direction -z,
which the renderer sees through the interpolation of rim pixels however many there are.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from pyrad.probes.mappings import angular_to_direction

SUBSAMPLES = 4


def area_element(u, v) -> np.ndarray:
    """Solid angle per unit (u, v) area of the angular map (0 outside its circle)."""
    r = np.hypot(2.0 * np.asarray(u, np.float64) - 1.0, 2.0 * np.asarray(v, np.float64) - 1.0)
    return np.where(r <= 1.0, 4.0 * np.pi ** 2 * np.sinc(r), 0.0)


@dataclass(frozen=True)
class PixelGrid:
    """Per pixel (rows from the bottom, as ProbeStack keeps them): its direction (rows, cols, 3)
    and solid angle (rows, cols); ``used`` flattens to the pixels of non-zero solid angle."""

    directions: np.ndarray
    solid_angle: np.ndarray

    @property
    def used(self) -> np.ndarray:
        return np.flatnonzero(self.solid_angle.ravel() > 0)

    def flat_directions(self) -> np.ndarray:
        return self.directions.reshape(-1, 3)[self.used]

    def flat_solid_angle(self) -> np.ndarray:
        return self.solid_angle.ravel()[self.used]

    def flat_pixels(self, probe: np.ndarray) -> np.ndarray:
        """A probe (rows, cols, 3) as float64 rows (M, 3) of the used pixels."""
        return np.asarray(probe.reshape(-1, 3)[self.used], np.float64)


@functools.lru_cache(maxsize=8)
def angular_pixel_grid(rows: int, columns: int, height: float = 1.0, width: float = 1.0
                       ) -> PixelGrid:
    """The directions and solid angles of an angular map's pixels (see the module text);
    ``height`` and ``width`` are the extents of v and u (ProbeStack's)."""
    v = np.arange(rows) * (height / (rows - 1))
    u = np.arange(columns) * (width / (columns - 1))
    directions, inside = angular_to_direction(u[None, :], v[:, None])
    solid = np.zeros((rows, columns))
    offsets = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES - 0.5
    for dy in offsets:                  # SUBSAMPLES^2 whole-grid passes, not per pixel
        sv, wv = _subsample(v, dy, height / (rows - 1), height)
        for dx in offsets:
            su, wu = _subsample(u, dx, width / (columns - 1), width)
            solid += area_element(su[None, :], sv[:, None]) * (wv[:, None] * wu[None, :])
    # a pixel outside the circle (black in a captured angular map) stands for no direction
    solid[~inside] = 0.0
    total = solid.sum()
    if total > 0:
        solid *= 4.0 * np.pi / total
    return PixelGrid(directions, solid)


def _subsample(centres: np.ndarray, offset: float, spacing: float, extent: float):
    """Subsample positions at ``offset`` (in cells) around each pixel, and their area weights:
    the cell is clipped to [0, extent], so a subsample outside weighs nothing."""
    position = centres + offset * spacing
    inside = (position >= 0) & (position <= extent)
    return np.clip(position, 0, extent), np.where(inside, spacing / SUBSAMPLES, 0.0)
