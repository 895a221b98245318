"""What pfilt's passes share: the input and output sizes, and Radiance's pixel brightness.

pfilt.py runs the passes; the filters (pfilt_filters.py, pfilt_thresh.py) compute from these
same definitions, so they live here, below all three.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FTINY = 1e-6


def _rgb_bright_coefficients() -> tuple[float, float, float]:
    """Y of Radiance's RGB primaries (color.h CIE_rf/gf/bf: nominal CRT primaries, white at
    exactly (1/3, 1/3); the often quoted .265074126 belongs to a white of .3333)."""
    xr, yr, xg, yg, xb, yb = 0.640, 0.330, 0.290, 0.600, 0.150, 0.060
    xw = yw = 1.0 / 3.0
    d = xr * (yg - yb) + xg * (yb - yr) + xb * (yr - yg)
    cr = (xw * (yg - yb) - yw * (xg - xb) + xg * yb - xb * yg) / yw
    cg = (xw * (yb - yr) - yw * (xb - xr) - xr * yb + xb * yr) / yw
    cb = (xw * (yr - yg) - yw * (xr - xg) + xr * yg - xg * yr) / yw
    return yr * cr / d, yg * cg / d, yb * cb / d


# Radiance's brightness of an RGB colour.
CIE_RGB_BRIGHT = _rgb_bright_coefficients()


@dataclass
class Geometry:
    """Input/output sizes and the ratios between them, as pfilt computes them."""

    xres: int
    yres: int
    ncols: int
    nrows: int
    wrap: bool = False

    @property
    def x_c(self) -> float:
        return self.ncols / self.xres

    @property
    def y_r(self) -> float:
        return self.nrows / self.yres

    def xcent(self) -> np.ndarray:
        """Input column under each output column's centre: (int)((c+.5)*xres/ncols)."""
        return ((np.arange(self.ncols) + 0.5) * self.xres / self.ncols).astype(np.int64)

    def ycent(self) -> np.ndarray:
        return ((np.arange(self.nrows) + 0.5) * self.yres / self.nrows).astype(np.int64)

    @property
    def xbrad(self) -> int:
        return self.xres // self.ncols // 2 + 1

    @property
    def ybrad(self) -> int:
        return self.yres // self.nrows // 2 + 1


def brightness(pixels: np.ndarray, xyz: bool) -> np.ndarray:
    """pfilt's brightness of each pixel (float64): CIE Y of RGB, or the Y of XYZ."""
    if xyz:
        return pixels[..., 1].astype(np.float64)
    rf, gf, bf = CIE_RGB_BRIGHT
    return rf * pixels[..., 0].astype(np.float64) + gf * pixels[..., 1] + bf * pixels[..., 2]


def rgb_bright(color) -> float:
    rf, gf, bf = CIE_RGB_BRIGHT
    return rf * float(color[0]) + gf * float(color[1]) + bf * float(color[2])
