"""Radiance pictures: reading and writing RGBE/XYZE files (and OpenEXR), with their headers.

Public API (other modules code against this):

``read_picture(path_or_stream) -> (rgb, header)``
    ``rgb`` is float32 (H, W, 3) in DISPLAY order: row 0 is the top of the true image, column 0
    its left, whatever scanline order the file uses. ``header`` is a :class:`Header`;
    ``header.orientation`` (e.g. ``"-Y +X"``) and ``header.resolution`` (a :class:`Resolution`)
    remember the file's resolution line. XYZE pictures are returned as stored (X, Y, Z);
    ``header.format`` tells which. Names ending in ``.exr`` (or data starting with the OpenEXR
    magic number) are read as OpenEXR. A path of None or ``"-"`` reads standard input.

``write_picture(path_or_stream, rgb, header=None)``
    Writes ``rgb`` (H, W, 3, display order) as a run-length RGBE picture, or OpenEXR when the
    name ends in ``.exr``. The header's lines are written as they are, with its FORMAT line
    replaced by the picture's format (``header.format`` if it is XYZE, else RGBE); add your
    command line first with ``header.add_command(argv)``. Scanline order comes from
    ``header.orientation`` when set, else the standard ``-Y H +X W``. Named files are written
    atomically; None or ``"-"`` writes standard output.

Large pictures without extra copies (what pfilt uses):

``open_picture(path_or_stream) -> PictureFile``
    Reads the header and resolution line only. ``pic.header``, ``pic.resolution``,
    ``pic.width``/``pic.height`` (true image), ``pic.scanlen``/``pic.nscans`` (file order),
    ``pic.read_scanlines(count)`` -> float32 (count, scanlen, 3) next scanlines in FILE order,
    ``pic.read_colrs(count)`` -> the raw uint8 (count, scanlen, 4) pixels, ``pic.read_all()`` ->
    the whole picture in display order. For a standard picture the file order is the display
    order, so a block of scanlines is a block of display rows, top first.
    Every picture command reads through it (or read_picture), so all of them read OpenEXR the
    same way: an :class:`ExrPicture` is a standard-orientation picture whose header is the one
    the EXR carries (exr.py), whose floats are its pixels as stored and whose raw pixels are
    their RGBE encoding (what pflip and pfilt, which write RGBE, work on).
``read_picture_stream(stream, name)``: ``read_picture`` for an open binary stream.
``PictureWriter(stream, header, width, height)``: ``write_scanlines(rgb_block)`` writes
    display rows top first (standard orientation) as they are produced.
``file_to_display(array, flags)`` / ``display_to_file(array, flags)``: reorder an array between
    file scanline order and display order (views, no copy).
``float_to_rgbe`` / ``rgbe_to_float``: Radiance's exact pixel encoding.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import BinaryIO

import numpy as np

from pyrad.errors import PyradError
from pyrad.image.header import (
    MAGIC,
    ORIENTATIONS,
    PICTURE_FORMATS,
    PIXSTANDARD,
    RGBE_FORMAT,
    XDECR,
    XYZE_FORMAT,
    YDECR,
    YMAJOR,
    Header,
    Resolution,
    flags_from_orientation,
    format_command,
    parse_resolution,
    split_header,
)
from pyrad.image.rgbe import ScanlineDecoder, encode_scanlines, float_to_rgbe, rgbe_to_float
from pyrad.streams import open_input, write_bytes

EXR_MAGIC = b"\x76\x2f\x31\x01"

__all__ = [
    "Header", "Resolution", "PictureFile", "PictureWriter", "read_picture", "write_picture",
    "read_picture_stream", "open_picture", "ExrPicture", "is_exr", "file_to_display",
    "display_to_file",
    "float_to_rgbe", "rgbe_to_float", "read_header", "RGBE_FORMAT", "XYZE_FORMAT",
    "ORIENTATIONS", "PIXSTANDARD", "XDECR", "YDECR", "YMAJOR", "MAGIC", "format_command",
]


# ---------------------------------------------------------------------------------------------
# orientation
def file_to_display(array: np.ndarray, flags: int) -> np.ndarray:
    """(nscans, scanlen, ...) in file order -> (H, W, ...) display order (a view)."""
    if not flags & YMAJOR:
        array = array.swapaxes(0, 1)  # scanlines are columns
    if not flags & YDECR:
        array = array[::-1]  # first scanline/pixel is the bottom
    if flags & XDECR:
        array = array[:, ::-1]
    return array


def display_to_file(array: np.ndarray, flags: int) -> np.ndarray:
    """(H, W, ...) display order -> (nscans, scanlen, ...) file order (a view)."""
    if flags & XDECR:
        array = array[:, ::-1]
    if not flags & YDECR:
        array = array[::-1]
    if not flags & YMAJOR:
        array = array.swapaxes(0, 1)
    return array


# ---------------------------------------------------------------------------------------------
# reading
def _source_name(source) -> str:
    if source is None or str(source) == "-":
        return "<stdin>"
    return str(getattr(source, "name", source))


def _read_all(source) -> tuple[bytes, str]:
    name = _source_name(source)
    if hasattr(source, "read"):
        return source.read(), name
    stream = open_input(source)
    try:
        return stream.read(), name
    except OSError as exc:
        raise PyradError(f"cannot read '{name}': {exc.strerror}") from None
    finally:
        if stream is not sys.stdin.buffer:
            stream.close()


def read_header(data: bytes, name: str) -> tuple[Header, int]:
    """Parse the header of a picture held in ``data``; (Header, offset of resolution line)."""
    lines, offset = split_header(data, name)
    header = Header(lines)
    if not lines[0].startswith("#?") and header.format is None:
        raise PyradError(f"{name}: no Radiance header (not a Radiance picture)")
    fmt = header.format
    if fmt is not None and fmt not in PICTURE_FORMATS:
        raise PyradError(f"{name}: not a Radiance picture (FORMAT={fmt}, expected "
                         f"{RGBE_FORMAT} or {XYZE_FORMAT})")
    return header, offset


class _Picture:
    """What a picture file offers whatever its format: sizes in display and file order."""

    is_exr = False
    resolution: Resolution

    width = property(lambda self: self.resolution.xres)
    height = property(lambda self: self.resolution.yres)
    scanlen = property(lambda self: self.resolution.scanlen)
    nscans = property(lambda self: self.resolution.nscans)
    flags = property(lambda self: self.resolution.flags)


class PictureFile(_Picture):
    """A Radiance picture whose header is read and whose scanlines are read on demand."""

    def __init__(self, data: bytes, name: str, truncated_ok: bool = False):
        self.name = name
        self.header, offset = read_header(data, name)
        end = data.find(b"\n", offset, offset + 256)
        if end < 0:
            raise PyradError(f"{name}: missing resolution line (truncated picture)")
        resolution = parse_resolution(data[offset:end].decode("latin-1"))
        if resolution is None:
            text = data[offset:end].decode("latin-1", "replace")[:40]
            raise PyradError(f"{name}: bad resolution line '{text}'")
        if not truncated_ok:     # a picture to recover is truncated: its rows are read one by one
            _check_plausible_size(resolution, len(data) - (end + 1), name)
        self.resolution = resolution
        self.header.resolution = resolution
        self.header.orientation = resolution.orientation
        self._decoder = ScanlineDecoder(data, end + 1, resolution.scanlen, resolution.nscans,
                                        name)

    @property
    def scanlines_left(self) -> int:
        return self.nscans - self._decoder.done

    def read_colrs(self, count: int | None = None) -> np.ndarray:
        """The next scanlines' raw pixels, (count, scanlen, 4) uint8 in file order."""
        return self._decoder.read(self.scanlines_left if count is None else count)

    def read_scanlines(self, count: int | None = None) -> np.ndarray:
        """The next scanlines as float32 (count, scanlen, 3) in file order."""
        return rgbe_to_float(self.read_colrs(count))

    def read_all(self) -> np.ndarray:
        """All remaining scanlines as float32 (H, W, 3) in display order."""
        rgb = rgbe_to_float(self.read_colrs())
        if self.flags != PIXSTANDARD:
            rgb = np.ascontiguousarray(file_to_display(rgb, self.flags))
        return rgb


class ExrPicture(_Picture):
    """An OpenEXR file read as a Radiance picture: standard orientation (its top row first),
    the header its ``radianceHeader`` attribute carries (without a FORMAT line: the file has
    none), ``read_scanlines``/``read_all`` its pixels as stored (half or float, as float32),
    ``read_colrs`` their RGBE encoding."""

    is_exr = True

    def __init__(self, data: bytes, name: str):
        from pyrad.image.exr import read_exr_bytes

        self.name = name
        self._rgb, self.header = read_exr_bytes(data, name)
        self.resolution = Resolution(PIXSTANDARD, self._rgb.shape[1], self._rgb.shape[0])
        self.header.resolution = self.resolution
        self.header.orientation = self.resolution.orientation
        self._done = 0

    @property
    def scanlines_left(self) -> int:
        return self.nscans - self._done

    def read_scanlines(self, count: int | None = None) -> np.ndarray:
        count = self.scanlines_left if count is None else min(count, self.scanlines_left)
        rows = self._rgb[self._done:self._done + count]
        self._done += count
        return rows

    def read_colrs(self, count: int | None = None) -> np.ndarray:
        return float_to_rgbe(self.read_scanlines(count))

    def read_all(self) -> np.ndarray:
        return self.read_scanlines()


def is_exr(data: bytes, name: str | None = None) -> bool:
    """OpenEXR data: its magic number, or a name ending in .exr (so a damaged one is reported
    by the OpenEXR reader)."""
    return bytes(data[:4]) == EXR_MAGIC or (name is not None and is_exr_name(name))


def least_scanline_bytes(scanlen: int) -> int:
    """The fewest bytes any encoding Radiance reads can give a scanline of ``scanlen``
    pixels: old-style run lengths, each 4-byte record multiplying the reach of the previous
    one by 256, repeating the last pixel of the scanline before."""
    records, reach = 1, 255
    while reach < scanlen:
        records += 1
        reach = reach * 256 + 255
    return 4 * records


def _check_plausible_size(resolution, available: int, name: str) -> None:
    """Refuse a resolution the pixel data cannot hold before anything is allocated for it
    (a 100-byte file declaring -Y 999999 +X 999999 asked for 3.6 TiB)."""
    needed = resolution.nscans * least_scanline_bytes(resolution.scanlen)
    if needed > available:
        raise PyradError(f"{name}: truncated or damaged picture: {resolution.xres} x "
                         f"{resolution.yres} pixels need at least {needed} bytes of data, "
                         f"the file has {max(available, 0)}")


def open_picture(source, truncated_ok: bool = False) -> PictureFile | ExrPicture:
    """Open a Radiance picture or an OpenEXR file (path, stream, or None/'-' for stdin);
    reads the header. ``truncated_ok``: the pixel data may end early (rpict -r reads what an
    interrupted render wrote, scanline by scanline); otherwise a resolution the data cannot
    hold is refused before anything is allocated."""
    data, name = _read_all(source)
    return _open_bytes(data, name, truncated_ok)


def _open_bytes(data: bytes, name: str, truncated_ok: bool = False) -> PictureFile | ExrPicture:
    if is_exr(data, name):
        return ExrPicture(data, name)
    return PictureFile(data, name, truncated_ok)


def read_picture_stream(stream: BinaryIO, name: str = "<stdin>") -> tuple[np.ndarray, Header]:
    """read_picture for an open binary stream."""
    data = stream.read()
    return _picture_from_bytes(data, name)


def _picture_from_bytes(data: bytes, name: str) -> tuple[np.ndarray, Header]:
    pic = _open_bytes(data, name)
    return pic.read_all(), pic.header


def read_picture(source) -> tuple[np.ndarray, Header]:
    """Read a Radiance picture or OpenEXR file: (float32 (H, W, 3) display order, Header)."""
    data, name = _read_all(source)
    return _picture_from_bytes(data, name)


# ---------------------------------------------------------------------------------------------
# writing
def _checked_rgb(rgb) -> np.ndarray:
    array = np.asarray(rgb)
    if array.ndim != 3 or array.shape[2] != 3 or array.shape[0] < 1 or array.shape[1] < 1:
        raise PyradError(f"a picture must be an (H, W, 3) array, got shape {array.shape}")
    return array


def picture_bytes(rgb, header: Header | None = None, orientation=None) -> bytes:
    """The complete RGBE/XYZE file for ``rgb`` (display order) and ``header``."""
    rgb = _checked_rgb(rgb)
    header = header.copy() if header is not None else Header()
    flags = flags_from_orientation(orientation if orientation is not None else header.orientation)
    fmt = XYZE_FORMAT if header.format == XYZE_FORMAT else RGBE_FORMAT
    header.set_format(fmt)
    height, width = rgb.shape[:2]
    resolution = Resolution(flags, width, height)
    colrs = float_to_rgbe(display_to_file(rgb, flags))
    return header.to_bytes() + resolution.line().encode() + encode_scanlines(colrs)


def colrs_bytes(colrs: np.ndarray, header: Header, resolution: Resolution) -> bytes:
    """A picture file from raw pixels already in file order (pflip, getinfo -a)."""
    return (header.to_bytes() + resolution.line().encode()
            + encode_scanlines(np.asarray(colrs, dtype=np.uint8)))


def write_picture(target, rgb, header: Header | None = None) -> None:
    """Write (H, W, 3) ``rgb`` as a Radiance picture, or OpenEXR for names ending in .exr."""
    if isinstance(target, (str, os.PathLike)) and str(target).lower().endswith(".exr"):
        from pyrad.image.exr import write_exr

        write_exr(target, rgb, header)
        return
    write_bytes(target, picture_bytes(rgb, header))


class PictureWriter:
    """Write a standard-orientation picture a block of display rows at a time (top first)."""

    def __init__(self, stream: BinaryIO, header: Header | None, width: int, height: int):
        header = header.copy() if header is not None else Header()
        fmt = XYZE_FORMAT if header.format == XYZE_FORMAT else RGBE_FORMAT
        header.set_format(fmt)
        self.stream = stream
        self.width, self.height = width, height
        self.rows_written = 0
        stream.write(header.to_bytes() + Resolution(PIXSTANDARD, width, height).line().encode())

    def write_scanlines(self, rgb: np.ndarray) -> None:
        rgb = _checked_rgb(rgb)
        if rgb.shape[1] != self.width or self.rows_written + rgb.shape[0] > self.height:
            raise PyradError("PictureWriter: block does not fit the picture")
        self.stream.write(encode_scanlines(float_to_rgbe(rgb)))
        self.rows_written += rgb.shape[0]


def is_exr_name(path) -> bool:
    return path is not None and Path(str(path)).suffix.lower() == ".exr"
