"""What rgbe.py and its two sets of kernels (rgbe_jit.py, rgbe_numpy.py) share: the format's
constants, decode_scanlines' error codes, colr_color's scale table, and the choice between the
kernels by picture size."""

from __future__ import annotations

import os

import numpy as np

MINELEN = 8  # shortest scanline written run-length encoded
MAXELEN = 0x7FFF  # longest
MINRUN = 4  # shortest run written as a run
COLXS = 128  # exponent bias

# decode_scanlines' error codes (rgbe_jit and rgbe_numpy)
OK = 0
TRUNCATED = 1
LENGTH_MISMATCH = 2
PLANE_OVERRUN = 3  # a token runs past the end of one of the first three byte planes
SCAN_OVERRUN = 4  # a token runs past the end of the last plane

# Pictures of at least this many pixels (1448 x 1448) are coded (and filtered, pfilt.py) by
# numba's kernels, smaller ones without importing numba. Measured 2026-12-20 on the 2-core
# machine (CPU seconds of the whole command, best of 3, at load 6.5): the numba path costs
# 0.74-0.95 s at any size up to 2048 x 2048 (numba's import and cached kernels are most of it);
# without numba pflip -h / pfilt -x /2 -y /2 take 0.25 / 0.25 s at 512 x 512, 0.47 / 0.42 s at
# 1024 x 1024, 0.82 / 0.67 s at 1448 x 1448 (a noisy picture, the slow case) and 1.17 / 1.07 s
# at 2048 x 2048, where numba is 0.2 s ahead: the break-even is near 3 million pixels.
# PYRAD_COMPILED_MIN_PIXELS overrides it (0: always compiled).
COMPILED_MIN_PIXELS = 1 << 21


def compiled_for(pixels: int) -> bool:
    """Whether a picture of ``pixels`` pixels is worth numba's start-up."""
    threshold = os.environ.get("PYRAD_COMPILED_MIN_PIXELS")
    try:
        limit = int(threshold) if threshold else COMPILED_MIN_PIXELS
    except ValueError:
        limit = COMPILED_MIN_PIXELS
    return pixels >= limit


def mantissa_steps() -> np.ndarray:
    """float32 2**(e - 136) for each exponent byte e (colr_color's scale), 0 for e = 0."""
    steps = np.ldexp(np.float32(1.0), np.arange(256, dtype=np.int32) - 136).astype(np.float32)
    steps[0] = 0.0
    return steps
