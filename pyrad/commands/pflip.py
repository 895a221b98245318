"""pflip: flip a Radiance picture horizontally and/or vertically (Radiance's pflip).

The pixels are moved; without -c the resolution line's orientation is flipped too, so the
picture keeps its relation to the view it was rendered from (as Radiance records it). With -c
the orientation line is kept: the flip corrects a picture whose pixels were in the wrong order.
"""

from __future__ import annotations

from pyrad.diagnostics import warn
from pyrad.errors import UsageError
from pyrad.image import (
    RGBE_FORMAT,
    XDECR,
    YDECR,
    YMAJOR,
    Resolution,
    colrs_bytes,
    open_picture,
    write_bytes,
)
from pyrad.options import expand_option_files

HELP = """\
usage: pyrad pflip [-h][-v][-c] input [output]

Flip a Radiance picture.
  -h   exchange left and right
  -v   exchange top and bottom
  -c   correct the orientation: move the pixels but keep the recorded scanline order
The input may be the standard input ('-' or no name) in pyrad, also with -v, and an OpenEXR
file (written out as the RGBE picture of its pixels). The header is kept and this command line
is added to it.

Not supported (rejected with a message): none (every pflip option is accepted).
"""


def new_flags(flags: int, horizontal: bool, vertical: bool, correct: bool) -> int:
    """The orientation written after a flip (Radiance's neworder)."""
    if correct:
        return flags
    if flags & YMAJOR:
        return flags ^ (XDECR if horizontal else 0) ^ (YDECR if vertical else 0)
    return flags ^ (YDECR if horizontal else 0) ^ (XDECR if vertical else 0)


def main(argv: list[str]) -> int:
    args = expand_option_files(argv)
    horizontal = vertical = correct = False
    i = 0
    while i < len(args) and args[i] in ("-h", "-v", "-c"):
        horizontal |= args[i] == "-h"
        vertical |= args[i] == "-v"
        correct |= args[i] == "-c"
        i += 1
    files = args[i:]
    if files and files[0].startswith("-") and files[0] != "-":
        raise UsageError(f"unknown option '{files[0]}' (see -help)")
    if len(files) > 2:
        raise UsageError("usage: pflip [-h][-v][-c] infile [outfile]")
    if not horizontal and not vertical:
        warn("pflip: no operation")
    source = files[0] if files else None
    target = files[1] if len(files) > 1 else None
    pic = open_picture(source)
    colrs = pic.read_colrs()
    # Scanlines are the first axis in file order; "horizontal" is along a scanline only when
    # scanlines run along x (YMAJOR); Radiance's pflip flips scan order for -v and the pixels
    # within each scanline for -h, whatever the orientation.
    if vertical:
        colrs = colrs[::-1]
    if horizontal:
        colrs = colrs[:, ::-1]
    header = pic.header.copy()
    if header.format:  # Radiance's pflip rewrites FORMAT (if there was one) before its line
        header.set_format(header.format)
    elif pic.is_exr:  # an OpenEXR input is written as the RGBE picture of its pixels
        header.set_format(RGBE_FORMAT)
    header.add_command(["pflip", *args[:i]])  # Radiance records the options only
    res = pic.resolution
    flags = new_flags(res.flags, horizontal, vertical, correct)
    write_bytes(target, colrs_bytes(colrs, header, Resolution(flags, res.xres, res.yres)))
    return 0
