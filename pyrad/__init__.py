"""pyrad: a Radiance-compatible lighting simulation renderer in Python."""

from __future__ import annotations

__version__ = "0.1.0"


def read_picture(path):
    """Read a Radiance picture (or OpenEXR): returns (float32 array HxWx3, Header)."""
    from pyrad.image import read_picture as _read

    return _read(path)


def write_picture(path, rgb, header=None):
    """Write a float HxWx3 array as a Radiance picture (RGBE), or OpenEXR for '.exr' names."""
    from pyrad.image import write_picture as _write

    return _write(path, rgb, header)


__all__ = ["read_picture", "write_picture", "__version__"]
