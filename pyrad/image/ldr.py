"""8/16-bit pictures (PNG, TIFF): exposure, then sRGB or gamma encoding; written by Pillow,
read back (-r) through imageio's pillow plugin.

As Radiance's ra_* converters do, a picture is multiplied by the exposure (``-e +1`` is one
f-stop up, ``-e 2`` a factor), then encoded with the sRGB curve (default) or a plain gamma
(``-g 2.2``), clipped to [0, 1] and quantized. Reading back (-r) undoes the encoding.
"""

from __future__ import annotations

import io

import numpy as np

from pyrad.errors import PyradError


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    c = np.clip(encoded, 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, np.power((c + 0.055) / 1.055, 2.4))


def display_values(rgb: np.ndarray, exposure: float, gamma: float | None) -> np.ndarray:
    """Linear float (H, W, 3) -> display values in [0, 1] (float64): times the exposure,
    then the sRGB curve or the power 1/gamma, clipped."""
    linear = np.asarray(rgb, dtype=np.float64) * exposure
    linear = np.nan_to_num(linear, nan=0.0, posinf=1.0, neginf=0.0)
    if gamma is None:
        return srgb_encode(linear)
    return np.power(np.clip(linear, 0.0, 1.0), 1.0 / gamma)


def encode(rgb: np.ndarray, exposure: float, gamma: float | None, bits: int) -> np.ndarray:
    """Linear float (H, W, 3) -> uint8/uint16 display values."""
    coded = display_values(rgb, exposure, gamma)
    top = (1 << bits) - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    return np.round(coded * top).astype(dtype)


def decode(pixels: np.ndarray, exposure: float, gamma: float | None) -> np.ndarray:
    """uint8/uint16 display values -> linear float32 (H, W, 3) (exposure divided out)."""
    array = np.asarray(pixels)
    if array.ndim == 2:
        array = np.repeat(array[..., None], 3, axis=2)
    if array.ndim != 3 or array.shape[2] < 3:
        raise PyradError(f"picture has an unsupported shape {array.shape}")
    array = array[..., :3]
    if array.dtype == np.uint8:
        top = 255.0
    elif array.dtype == np.uint16:
        top = 65535.0
    elif np.issubdtype(array.dtype, np.floating):
        return (np.asarray(array, dtype=np.float64) / exposure).astype(np.float32)
    else:
        raise PyradError(f"unsupported pixel type {array.dtype}")
    coded = array.astype(np.float64) / top
    linear = srgb_decode(coded) if gamma is None else np.power(coded, gamma)
    return (linear / exposure).astype(np.float32)


def ldr_bytes(rgb, kind: str, exposure: float = 1.0, gamma: float | None = None,
              bits: int = 8) -> bytes:
    """A PNG or TIFF file (kind 'png' / 'tiff') of ``rgb``.

    Written by Pillow directly, with the arguments imageio's pillow plugin passes it (none but
    the format), so the bytes are the ones ``imageio.v3.imwrite(..., plugin="pillow")`` gave;
    importing only the one format's plugin saves imageio's registry of every Pillow format."""
    from PIL import Image

    if kind == "png":
        from PIL import PngImagePlugin  # noqa: F401  (registers the format)
    else:
        from PIL import TiffImagePlugin  # noqa: F401

    pixels = np.ascontiguousarray(encode(rgb, exposure, gamma, bits))
    buffer = io.BytesIO()
    try:
        Image.fromarray(pixels).save(buffer, format={"png": "PNG", "tiff": "TIFF"}[kind])
    except Exception as exc:
        raise PyradError(f"cannot encode {kind.upper()} ({exc})") from None
    return buffer.getvalue()


def read_ldr(data: bytes, name: str, exposure: float = 1.0,
             gamma: float | None = None) -> np.ndarray:
    import imageio.v3 as iio

    try:
        pixels = iio.imread(io.BytesIO(data), plugin="pillow")
    except Exception as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PyradError(f"{name}: cannot read picture ({reason})") from None
    return decode(pixels, exposure, gamma)
