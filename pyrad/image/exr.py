"""OpenEXR pictures through the OpenEXR package: read (half, float or uint channels), write
half or float RGB.

The Radiance header travels along: on writing, its lines are stored in a string attribute
``radianceHeader`` (and PIXASPECT as the pixel aspect ratio); on reading, those lines come back
into the Header, so EXPOSURE, VIEW and the history survive a round trip through EXR.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile

import numpy as np

from pyrad.errors import PyradError
from pyrad.image.header import MAGIC, Header
from pyrad.streams import write_bytes

HEADER_ATTRIBUTE = "radianceHeader"


def _load(source, name: str):
    import OpenEXR

    said: list[str] = []
    try:
        with _library_output(said), OpenEXR.File(source, separate_channels=True) as exr:
            # copy out: the binding's header and pixel buffers do not outlive the file
            header = dict(exr.header())
            channels = {k: np.array(v.pixels) for k, v in exr.channels().items()}
            return header, channels
    except PyradError:
        raise
    except Exception as exc:  # the OpenEXR binding raises plain exceptions for bad files
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if said and "0 parts" in reason:     # the library's own words say what is wrong
            reason = said[0]
        raise PyradError(f"{name}: cannot read OpenEXR file ({reason})") from None


@contextlib.contextmanager
def _library_output(said: list[str]):
    """Catch what the OpenEXR library prints on standard output and error (a truncated
    file printed a warning into ra_exr's output) and put its lines into ``said``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 1)
        os.dup2(capture.fileno(), 2)
        try:
            with contextlib.redirect_stdout(io.StringIO()) as python_out:
                yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            capture.seek(0)
            text = capture.read().decode("utf-8", "replace") + python_out.getvalue()
            said.extend(_library_reason(line) for line in text.splitlines() if line.strip())


def _library_reason(line: str) -> str:
    """'<python_buffer>: (EXR_ERR_...) what' -> 'what' (the buffer name means nothing)."""
    line = line.strip()
    if line.startswith("<python_buffer>:"):
        line = line[len("<python_buffer>:"):].strip()
    return line


def _rgb_from_channels(channels: dict, name: str) -> np.ndarray:
    def find(*keys):
        for key in keys:
            for ch in channels:
                if ch == key or ch.endswith("." + key):
                    return channels[ch]
        return None

    r, g, b = find("R", "r"), find("G", "g"), find("B", "b")
    if r is not None and g is not None and b is not None:
        planes = [r, g, b]
    else:
        y = find("Y", "y")
        if y is None:
            raise PyradError(f"{name}: OpenEXR file has no R, G, B or Y channels "
                             f"(has {', '.join(sorted(channels)) or 'none'})")
        planes = [y, y, y]
    rgb = np.stack([np.asarray(p, dtype=np.float32) for p in planes], axis=-1)
    if not np.isfinite(rgb).all():
        rgb = np.nan_to_num(rgb, nan=0.0, posinf=np.finfo(np.float32).max, neginf=0.0)
    return rgb


def _header_from_exr(exr_header: dict) -> Header:
    text = exr_header.get(HEADER_ATTRIBUTE)
    if isinstance(text, bytes):
        text = text.decode("latin-1")
    header = Header()
    if isinstance(text, str) and text.strip():
        lines = [ln for ln in text.split("\n") if ln.strip()]
        if lines and not lines[0].startswith("#?"):
            lines.insert(0, MAGIC)
        header = Header(lines)
        header.lines = [ln for ln in header.lines if not ln.startswith("FORMAT=")]
    aspect = exr_header.get("pixelAspectRatio")
    if aspect and abs(float(aspect) - 1.0) > 1e-6 and abs(header.pixaspect - 1.0) < 1e-6:
        header.add_line(f"PIXASPECT={float(aspect):g}")
    return header


def read_exr(path) -> tuple[np.ndarray, Header]:
    """(float32 (H, W, 3), Header) from an OpenEXR file."""
    name = str(path)
    if not os.path.exists(path):
        raise PyradError(f"cannot open '{name}': No such file or directory")
    exr_header, channels = _load(str(path), name)
    return _rgb_from_channels(channels, name), _header_from_exr(exr_header)


def read_exr_bytes(data: bytes, name: str) -> tuple[np.ndarray, Header]:
    exr_header, channels = _load(io.BytesIO(data), name)
    return _rgb_from_channels(channels, name), _header_from_exr(exr_header)


def exr_bytes(rgb, header: Header | None = None, half: bool = False) -> bytes:
    """An OpenEXR file (ZIP compressed scanlines) holding ``rgb`` (H, W, 3, display order)."""
    import OpenEXR

    rgb = np.asarray(rgb, dtype=np.float32)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise PyradError(f"a picture must be an (H, W, 3) array, got shape {rgb.shape}")
    rgb = np.nan_to_num(rgb, nan=0.0, posinf=np.finfo(np.float32).max, neginf=0.0)
    if half:
        rgb = np.clip(rgb, -65504.0, 65504.0).astype(np.float16)
    attrs = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if header is not None:
        lines = [ln for ln in header.lines if not ln.startswith("FORMAT=")]
        attrs[HEADER_ATTRIBUTE] = "\n".join(lines)
        if abs(header.pixaspect - 1.0) > 1e-6 and header.pixaspect > 0:
            attrs["pixelAspectRatio"] = float(header.pixaspect)
    channels = {"R": np.ascontiguousarray(rgb[..., 0]), "G": np.ascontiguousarray(rgb[..., 1]),
                "B": np.ascontiguousarray(rgb[..., 2])}
    buffer = io.BytesIO()
    try:
        OpenEXR.File(attrs, channels).write(buffer)
    except Exception as exc:
        raise PyradError(f"cannot write OpenEXR data ({exc})") from None
    return buffer.getvalue()


def write_exr(target, rgb, header: Header | None = None, half: bool = False) -> None:
    """Write an OpenEXR file (atomically for a named file)."""
    write_bytes(target, exr_bytes(rgb, header, half))
