"""pyrad pfilt: filter, resize and expose a Radiance picture (Radiance's pfilt)."""

from __future__ import annotations

import math
import sys

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import PyradError, UsageError
from pyrad.image import XYZE_FORMAT, YMAJOR, open_picture
from pyrad.image.header import RGBE_FORMAT, Resolution
from pyrad.image.rgbe import encode_scanlines, float_to_rgbe
from pyrad.image.pfilt import PfiltSettings, PictureInfo, pfilt_colrs, view_wraps
from pyrad.options import expand_option_files, parse_float, parse_int

HELP = """\
usage: pyrad pfilt [options] [picture]

Filter a Radiance picture: anti-alias, resize and set its exposure, as Radiance's pfilt.
Reads the picture named (or standard input; an OpenEXR file is read as the RGBE picture of its
pixels) and writes the result to standard output.

  -x res      output x resolution; /N divides the input resolution by N
  -y res      output y resolution; /N divides the input resolution by N
  -p rat      pixel aspect ratio of the output (0: keep -x and -y as given; default)
  -c          pixel aspect is being corrected: write no PIXASPECT line (toggles)
  -e exp      exposure multiplier, or +N/-N f-stops; -er -eg -eb for one primary (cumulative)
  -1          one pass: the exposure is exactly -e
  -2          two passes (default): expose the picture's mean brightness to 0.5
  -b          box filter (default)
  -r rad      Gaussian filter of radius rad (in output pixels)
  -m frac     limit any input pixel's influence to frac of an output pixel (implies -r 0.6)
  -h lvl      brightness considered hot (default 100): left out of the average, star source
  -a          average hot spots too (toggles)
  -n N        number of points on star patterns (0: none, the default; needs two passes)
  -s val      spread of star patterns at the image edge (default 0.0001)

Not supported (rejected with a message): -t lamp, -f lampdat (colour balance for a lamp
type from a lamp table).
"""

_VALUE_OPTIONS = set("xypefthnsrm")


def _resolution(text: str, option: str) -> tuple[int, float | None]:
    """-x/-y value: (absolute size, None) or (0, 1/N) for '/N'."""
    if text.startswith("/"):
        divisor = parse_float(text[1:], option)
        if divisor <= 0:
            raise UsageError(f"option {option} expects /N with N > 0, got '{text}'")
        return 0, 1.0 / divisor
    size = parse_int(text, option)
    if size < 0:
        raise UsageError(f"option {option} expects a resolution >= 0 or /N, got '{text}'")
    return size, None


_KNOWN_LETTERS = "xycpe12nsahrmb"


def _exposure(text: str, option: str) -> float:
    value = parse_float(text, option)
    factor = math.pow(2.0, value) if text[:1] in "+-" else value
    if not 1e-20 <= factor <= 1e20:
        raise UsageError(f"option {option}: exposure out of range ({text})")
    return factor


def _warn_suffix(word: str) -> None:
    """Radiance's pfilt looks only at an option's first letter (-xfoo is -x, -1x is -1),
    and so does pyrad; the rest is probably a typing error, so it is named."""
    if len(word) > 2 and not (word[1] == "e" and word[2:] in ("r", "g", "b")) and \
            word[1] in _KNOWN_LETTERS:
        warn(f"option '{word}' read as '-{word[1]}' (pfilt looks only at the first letter; "
             f"'{word[2:]}' ignored)")


def parse_args(argv: list[str]) -> tuple[PfiltSettings, list[str], str | None]:
    """Radiance's pfilt option loop: (settings, the words of the command line, input file)."""
    words = expand_option_files(argv)
    s = PfiltSettings()
    i = 0
    while i < len(words) and words[i].startswith("-") and words[i] != "-":
        word = words[i]
        letter = word[1]
        _warn_suffix(word)
        if letter in _VALUE_OPTIONS:
            if i + 1 >= len(words):
                raise UsageError(f"option {word} needs a value")
            value = words[i + 1]
            i += 1
        if letter == "x":
            s.ncols, ratio = _resolution(value, word)
            if ratio is not None:
                s.x_ratio = ratio
        elif letter == "y":
            s.nrows, ratio = _resolution(value, word)
            if ratio is not None:
                s.y_ratio = ratio
        elif letter == "c":
            s.correct_aspect = not s.correct_aspect
        elif letter == "p":
            s.out_aspect = parse_float(value, word)
            if s.out_aspect < 0:
                raise UsageError(f"option {word} expects a pixel aspect ratio >= 0")
        elif letter == "e":
            channel = {"": None, "r": 0, "g": 1, "b": 2}.get(word[2:], -1)
            if channel == -1:
                raise UsageError(f"unknown option '{word}' (see -help)")
            s.scale_exposure(_exposure(value, word), channel)
        elif letter in "tf":
            raise UsageError(f"option {word} (lamp colour balance from a lamp table) is not "
                             "supported by pyrad pfilt; use -er/-eg/-eb to balance colours")
        elif letter == "1":
            s.single_pass = True
        elif letter == "2":
            s.single_pass = False
        elif letter == "n":
            points = parse_int(value, word)
            if points < 0:
                raise UsageError(f"option {word} expects a number of star points >= 0")
            s.star_points = points // 2
        elif letter == "s":
            s.spread = parse_float(value, word)
        elif letter == "a":
            s.average_hot = not s.average_hot
        elif letter == "h":
            s.hot_level = parse_float(value, word)
        elif letter == "r":
            s.radius = parse_float(value, word)
        elif letter == "m":
            s.threshold = parse_float(value, word)
            if s.threshold < 0:
                raise UsageError(f"option {word} expects a fraction >= 0")
            if s.radius <= 1e-6:
                s.radius = 0.6
        elif letter == "b":
            s.radius = s.threshold = 0.0
        else:
            raise UsageError(f"unknown option '{word}' (see -help)")
        i += 1
    command = ["pfilt", *words[:i]]
    files = words[i:]
    if len(files) > 1:
        raise UsageError(f"expected at most one input picture, got {len(files)}: "
                         + " ".join(files))
    return s, command, (files[0] if files else None)


class _StreamingWriter:
    """Writes pfilt's output to standard output band by band as the filter finishes them
    (rows in file order), so the output picture is never held whole."""

    def __init__(self, header, command: list[str], flags: int):
        self.header, self.command, self.flags = header, command, flags
        self.stream = sys.stdout.buffer

    def begin(self, lines: list[str], ncols: int, nrows: int) -> None:
        out_header = self.header.copy()
        out_header.format_in_place = True  # pfilt copies its input's header lines as they are
        out_header.add_command(self.command)
        for line in lines:
            out_header.add_line(line)
        out_header.set_format(XYZE_FORMAT if self.header.format == XYZE_FORMAT else RGBE_FORMAT)
        ymajor = bool(self.flags & YMAJOR)
        resolution = Resolution(self.flags, ncols if ymajor else nrows,
                                nrows if ymajor else ncols)
        self.stream.write(out_header.to_bytes() + resolution.line().encode())

    def band(self, first_row: int, pixels) -> None:
        if not np.all(np.isfinite(pixels)):
            raise PyradError("filtering produced non-finite values (picture values overflow)")
        self.stream.write(encode_scanlines(float_to_rgbe(pixels)))


def main(argv: list[str]) -> int:
    settings, command, source = parse_args(argv)
    pic = open_picture(source)
    header = pic.header
    flags = pic.flags
    ymajor = bool(flags & YMAJOR)
    info = PictureInfo(
        xres=pic.scanlen, yres=pic.nscans, ymajor=ymajor, pixaspect=header.pixaspect,
        exposure=header.exposure, xyz=header.format == XYZE_FORMAT,
        wrap=view_wraps(header.view, ymajor))
    writer = _StreamingWriter(header, command, flags)
    pfilt_colrs(pic.read_colrs(), settings, info, writer)
    sys.stdout.flush()
    return 0
