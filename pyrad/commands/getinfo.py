"""getinfo: print the information header of Radiance files, or add lines to one.

Follows Radiance's getinfo: the header is every line up to the first empty one. An OpenEXR
file has no such header; for one getinfo prints the header pyrad's picture commands read from
it (pyrad/image: the Radiance header its ``radianceHeader`` attribute carries, as pyrad's
ra_exr and write_picture store it, without a FORMAT line; only ``#?RADIANCE`` for an EXR
without one, plus PIXASPECT for non-square pixels), and -d its size as a resolution line.
"""

from __future__ import annotations

import sys

from pyrad.errors import PyradError, UsageError
from pyrad.options import expand_option_files

HELP = """\
usage: pyrad getinfo [-d|+d] [file ...]
       pyrad getinfo [-d] -
       pyrad getinfo -a line ...

Print the header of each Radiance file (picture or octree), or of the standard input.
  -d        print the dimensions instead (for a picture its resolution line, '-Y 480 +X 640')
  +d        print the header, then the dimensions
  -         copy the standard input without its header (with -d, without the resolution
            line too)
  -a line.. copy the picture on the standard input to the standard output with these lines
            added to its header (quote lines that hold blanks)
For an OpenEXR file: the Radiance header it carries (pyrad's ra_exr keeps it in the attribute
'radianceHeader'), as the other commands read it, and with -d its size ('-Y 480 +X 640').
Not supported (rejected with a message): -c command (run a command on the data),
-r line (replace header lines).
"""


def _split(data: bytes) -> tuple[list[bytes], int] | None:
    """Raw header lines (with newlines) and the offset after the empty line; None if bad."""
    if not data or not (32 <= data[0] < 127):
        return None
    lines = []
    pos = 0
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            return None
        line = data[pos:end + 1]
        pos = end + 1
        if line in (b"\n", b"\r\n"):
            return lines, pos
        lines.append(line)


def _dimensions(data: bytes, offset: int) -> bytes:
    """What Radiance's getdim prints for the data after a header."""
    first = data[offset:offset + 1]
    if first in (b"+", b"-"):
        end = data.find(b"\n", offset)
        return data[offset:] + b"\n" if end < 0 else data[offset:end + 1]
    if first == b"\x01":  # octree: the bounding cube as strings ended by NULs
        words = data[offset + 2:].split(b"\0", 4)[:4]
        return b" ".join(words) + b"\n"
    return b"unknown file type\n"


def _read_stdin() -> bytes:
    return sys.stdin.buffer.read()


# pyrad.image.EXR_MAGIC (importing pyrad.image here would import numpy for every getinfo)
_EXR_MAGIC = b"\x76\x2f\x31\x01"


def _exr_header(data: bytes, name: str) -> tuple[list[bytes], bytes] | None:
    """An OpenEXR file's header lines and resolution line as the picture commands read them;
    None for data that is not OpenEXR."""
    if data[:4] != _EXR_MAGIC and not name.lower().endswith(".exr"):
        return None
    from pyrad.image import ExrPicture

    pic = ExrPicture(data, name)
    lines = [line.encode("latin-1", "replace") + b"\n" for line in pic.header.lines]
    return lines, pic.resolution.line().encode()


def _named_files(files: list[str], dim: int, out) -> int:
    for name in files:
        out.write(name.encode())
        try:
            with open(name, "rb") as f:
                data = f.read()
        except OSError:
            out.write(b": cannot open\n")
            continue
        try:
            exr = _exr_header(data, name)
        except PyradError:
            if dim < 0:
                out.write(b": bad header!\n")
                continue
            raise
        if exr is not None:
            lines, resolution = exr
            if dim < 0:
                out.write(b": " + resolution)
                continue
            out.write(b":\n\t" + b"".join(line + b"\t" for line in lines) + b"\n")
            if dim > 0:
                out.write(b"\t" + resolution)
            continue
        parsed = _split(data)
        if dim < 0:
            if parsed is None:
                out.write(b"bad header!\n")
                continue
            out.write(b": " + _dimensions(data, parsed[1]))
            continue
        out.write(b":\n\t")
        if parsed is None:
            raise PyradError(f"{name}: bad header!")
        for line in parsed[0]:
            out.write(line + (b"\t" if line.endswith(b"\n") else b""))
        out.write(b"\n")
        if dim > 0:
            out.write(b"\t" + _dimensions(data, parsed[1]))
    return 0


def _refuse_exr(data: bytes, what: str) -> None:
    if data[:4] == _EXR_MAGIC:
        raise PyradError(f"<stdin>: an OpenEXR file has no Radiance header to copy around "
                         f"({what}; pyrad ra_exr -r makes a Radiance picture of it)")


def _stdin_split(data: bytes) -> tuple[list[bytes], int]:
    parsed = _split(data)
    if parsed is None:
        raise PyradError("<stdin>: bad header (not a Radiance file?)")
    return parsed


def main(argv: list[str]) -> int:
    args = expand_option_files(argv)
    dim = 0
    if args and args[0] in ("-d", "+d"):
        dim = -1 if args[0] == "-d" else 1
        args = args[1:]
    out = sys.stdout.buffer
    if args and args[0] == "-c":
        raise UsageError("option -c (run a command on the data) is not supported")
    if args and args[0] == "-r":
        raise UsageError("option -r (replace header lines) is not supported; -a adds lines")
    if args and args[0] == "-a":
        return _add_lines(args[1:], out)
    if args == ["-"]:
        data = _read_stdin()
        _refuse_exr(data, "getinfo - copies the data after a Radiance header")
        lines, offset = _stdin_split(data)
        if dim < 0:
            end = data.find(b"\n", offset)
            if not data[offset:offset + 1] in (b"+", b"-") or end < 0:
                raise PyradError("<stdin>: no resolution string")
            offset = end + 1
        out.write(data[offset:])
        out.flush()
        return 0
    for word in args:
        if word.startswith("-") and word != "-":
            raise UsageError(f"unknown option '{word}' (see -help)")
    if args:
        status = _named_files(args, dim, out)
        out.flush()
        return status
    data = _read_stdin()
    exr = _exr_header(data, "<stdin>")
    if exr is not None:
        lines, resolution = exr
        out.write(resolution if dim < 0 else b"".join(lines) + b"\n"
                  + (resolution if dim > 0 else b""))
        out.flush()
        return 0
    lines, offset = _stdin_split(data)
    if dim < 0:
        out.write(_dimensions(data, offset))
    else:
        out.write(b"".join(lines) + b"\n")
        if dim > 0:
            out.write(_dimensions(data, offset))
    out.flush()
    return 0


def _add_lines(new_lines: list[str], out) -> int:
    if not new_lines:
        raise UsageError("option -a needs at least one header line")
    data = _read_stdin()
    _refuse_exr(data, "getinfo -a adds lines to a Radiance header")
    lines, offset = _stdin_split(data)
    added = []
    for text in new_lines:
        if not text:
            continue
        added.append(text.encode("latin-1", "replace") + (b"" if text.endswith("\n") else b"\n"))
    # Like Radiance 6's getinfo -a, the FORMAT line moves after the added lines.
    formats = [ln for ln in lines if ln.startswith(b"FORMAT=")]
    kept = [ln for ln in lines if not ln.startswith(b"FORMAT=")]
    out.write(b"".join(kept) + b"".join(added) + b"".join(formats[-1:]) + b"\n" + data[offset:])
    out.flush()
    return 0
