"""Exposure for showing a picture: Radiance's conventions, in one place.

An exposure is given as Radiance's picture converters take it (ra_png, ra_tiff, pfilt -e):
``"+2"`` / ``"-1"`` (a leading sign) are f-stops, an unsigned number is a multiplier, and
``"auto"`` is ximage's ``-e auto``: the multiplier that brings the mean brightness to 0.5,
as pfilt's two passes expose a picture (Radiance's ximage also compresses the range, as
pcond does; pyrad only scales).
"""

from __future__ import annotations

import numpy as np

from pyrad.errors import UsageError
from pyrad.image.header import exposure_multiplier
from pyrad.image.pfilt import AVERAGE_LEVEL
from pyrad.image.pfilt_base import brightness

AUTO = "auto"


def auto_exposure(rgb: np.ndarray) -> float:
    """The multiplier that brings the mean brightness to 0.5 (pfilt's two-pass exposure);
    non-finite pixels are left out; a black picture gets 1."""
    rgb = np.asarray(rgb, dtype=np.float64)
    finite = rgb[np.isfinite(rgb).all(axis=-1)]
    mean = float(brightness(finite.reshape(-1, 3), False).mean()) if finite.size else 0.0
    return AVERAGE_LEVEL / mean if mean > 1e-20 else 1.0


def exposure_factor(exposure, rgb: np.ndarray | None = None, option: str = "exposure"
                    ) -> float:
    """The multiplier an exposure stands for: "auto" (measured on ``rgb``), "+N"/"-N"
    f-stops, or a positive number (a multiplier), as ra_png's -e reads them."""
    if exposure is None:
        return 1.0
    if isinstance(exposure, str) and exposure.strip().lower() == AUTO:
        if rgb is None:
            raise UsageError(f"{option} auto needs a picture to measure")
        return auto_exposure(rgb)
    if isinstance(exposure, (bool, np.bool_)):
        raise UsageError(f"{option} expects 'auto', '+N'/'-N' f-stops or a multiplier, "
                         f"got {exposure!r}")
    if isinstance(exposure, (int, float, np.integer, np.floating)):
        value = float(exposure)
        if not np.isfinite(value) or value <= 0:
            raise UsageError(f"{option} expects a positive multiplier (or '+N'/'-N' "
                             f"f-stops, 'auto'), got {exposure!r}")
        return value
    if isinstance(exposure, str):
        return exposure_multiplier(exposure, option)
    raise UsageError(f"{option} expects 'auto', '+N'/'-N' f-stops or a multiplier, got "
                     f"{exposure!r}")
