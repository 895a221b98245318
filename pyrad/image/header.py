"""The information header of a Radiance file, kept the way Radiance keeps it.

A Radiance picture starts with text lines: an identifying ``#?RADIANCE`` line, then one line per
program that made or changed the picture (its command line, as ``printargs`` writes it) and
variables such as ``FORMAT=``, ``EXPOSURE=``, ``VIEW=``, ``PIXASPECT=``, ``PRIMARIES=``,
``COLORCORR=``, ``SOFTWARE=``. An empty line ends the header; the resolution line follows
(``-Y 480 +X 640``), then the pixels.

Several variables accumulate, as in Radiance: each ``EXPOSURE=`` multiplies the previous ones (a
program that scales pixels by 2 appends ``EXPOSURE=2``), so ``Header.exposure`` is the product;
``COLORCORR=`` and ``PIXASPECT=`` multiply likewise. ``VIEW=``, ``PRIMARIES=`` and ``FORMAT=`` take
the last value given.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from pyrad.errors import PyradError

MAGIC = "#?RADIANCE"
RGBE_FORMAT = "32-bit_rle_rgbe"
XYZE_FORMAT = "32-bit_rle_xyze"
PICTURE_FORMATS = (RGBE_FORMAT, XYZE_FORMAT)

# Orientation flags of Radiance's resolution line (resolu.h).
XDECR = 1  # x decreases along a scanline (or from scanline to scanline, X-major)
YDECR = 2  # y decreases (the first scanline is the top of the picture)
YMAJOR = 4  # scanlines run along x ("-Y n +X m"); otherwise they run along y
PIXSTANDARD = YMAJOR | YDECR  # "-Y H +X W": English reading order

ORIENTATIONS = ("-Y +X", "-Y -X", "+Y +X", "+Y -X", "+X +Y", "+X -Y", "-X +Y", "-X -Y")

_LEADING_FLOAT = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def leading_float(text: str) -> float:
    """The number at the start of ``text``, 0 if there is none (C's atof)."""
    match = _LEADING_FLOAT.match(text)
    return float(match.group(0)) if match else 0.0


def leading_floats(text: str, count: int) -> list[float] | None:
    """``count`` numbers separated by blanks at the start of ``text`` (sscanf "%f %f ...")."""
    words = text.split()
    if len(words) < count:
        return None
    try:
        return [float(w) for w in words[:count]]
    except ValueError:
        return None


def format_word(word: str) -> str:
    """One argument the way Radiance's fputword writes it: quoted if it holds blanks or quotes."""
    has_space = any(c.isspace() for c in word)
    quote = ""
    for i, c in enumerate(word):
        if i > 0 and i + 1 < len(word):
            if c == '"':
                quote = "'"
            elif c == "'":
                quote = '"'
    if has_space or quote:
        quote = quote or '"'
        return f"{quote}{word}{quote}"
    return word


def format_command(argv: list[str]) -> str:
    """A command line as Radiance's printargs writes it into a header (without newline)."""
    return " ".join(format_word(str(w)) for w in argv)


@dataclass(frozen=True)
class Resolution:
    """A picture's resolution line: orientation flags and x/y sizes of the true image."""

    flags: int
    xres: int
    yres: int

    @property
    def scanlen(self) -> int:
        return self.xres if self.flags & YMAJOR else self.yres

    @property
    def nscans(self) -> int:
        return self.yres if self.flags & YMAJOR else self.xres

    @property
    def orientation(self) -> str:
        return orientation_from_flags(self.flags)

    def line(self) -> str:
        """The resolution line as Radiance 6 prints it (fields of width 8, with newline)."""
        xs = "-" if self.flags & XDECR else "+"
        ys = "-" if self.flags & YDECR else "+"
        if self.flags & YMAJOR:
            return f"{ys}Y {self.yres:8d} {xs}X {self.xres:8d}\n"
        return f"{xs}X {self.xres:8d} {ys}Y {self.yres:8d}\n"


def orientation_from_flags(flags: int) -> str:
    xs = "-" if flags & XDECR else "+"
    ys = "-" if flags & YDECR else "+"
    return f"{ys}Y {xs}X" if flags & YMAJOR else f"{xs}X {ys}Y"


def flags_from_orientation(orientation: str | int | None) -> int:
    """Radiance's orientation flags from ``"-Y +X"``-style text (or flags, or None = standard)."""
    if orientation is None:
        return PIXSTANDARD
    if isinstance(orientation, int):
        if not 0 <= orientation <= 7:
            raise PyradError(f"bad picture orientation {orientation}")
        return orientation
    words = orientation.split()
    if (len(words) != 2 or sorted(w[1:] for w in words) != ["X", "Y"]
            or any(len(w) != 2 or w[0] not in "+-" for w in words)):
        raise PyradError(f"bad picture orientation '{orientation}' (expected e.g. '-Y +X')")
    flags = YMAJOR if words[0][1] == "Y" else 0
    for w in words:
        if w[0] == "-":
            flags |= XDECR if w[1] == "X" else YDECR
    return flags


def parse_resolution(line: str) -> Resolution | None:
    """Radiance's str2resolu: None when the line is not a valid resolution line."""
    match = re.fullmatch(r"\s*([-+])([XY])\s+(\d+)\s+([-+])([XY])\s+(\d+)\s*", line)
    if match is None or match.group(2) == match.group(5):
        return None
    s1, a1, n1, s2, a2, n2 = match.groups()
    flags = YMAJOR if a1 == "Y" else 0
    sizes = {a1: int(n1), a2: int(n2)}
    signs = {a1: s1, a2: s2}
    if signs["X"] == "-":
        flags |= XDECR
    if signs["Y"] == "-":
        flags |= YDECR
    if sizes["X"] <= 0 or sizes["Y"] <= 0:
        return None
    return Resolution(flags, sizes["X"], sizes["Y"])


class Header:
    """A Radiance information header: its lines in order, and the values they define.

    ``lines`` holds every header line without its newline, the identifying ``#?RADIANCE`` line
    included. ``orientation`` and ``resolution`` remember the resolution line of the file the
    header was read from (None for a new header), so a program writing the picture back keeps
    the file's scanline order.
    """

    def __init__(self, lines: list[str] | None = None):
        self.lines: list[str] = list(lines) if lines else [MAGIC]
        self.orientation: str | None = None
        self.resolution: Resolution | None = None
        self.format_in_place = False  # set_format keeps an existing FORMAT line's position

    # --- building -----------------------------------------------------------------------
    def add_line(self, line: str) -> None:
        """Append one header line (a trailing newline is dropped)."""
        line = line.rstrip("\n")
        if "\n" in line:
            raise PyradError("a header line cannot contain a newline")
        if line == "":
            raise PyradError("a header line cannot be empty (an empty line ends the header)")
        self.lines.append(line)

    def add_command(self, argv: list[str]) -> None:
        """Append a program's command line, quoted the way Radiance's printargs does."""
        self.add_line(format_command(argv))

    def set_format(self, fmt: str) -> None:
        """Drop FORMAT= lines and put ``FORMAT=fmt`` at the end (Radiance's fputformat).

        With ``format_in_place`` set (a filter copying its input's header, as Radiance's pfilt
        does) the first FORMAT line keeps its place and only its value is set.
        """
        first = next((i for i, ln in enumerate(self.lines) if _is_format(ln)), None)
        line = f"FORMAT={fmt}"
        if self.format_in_place and first is not None:
            self.lines = [ln for i, ln in enumerate(self.lines) if i == first or not _is_format(ln)]
            self.lines[first] = line
            return
        self.lines = [ln for ln in self.lines if not _is_format(ln)]
        self.lines.append(line)

    def copy(self) -> "Header":
        other = Header(self.lines)
        other.orientation = self.orientation
        other.resolution = self.resolution
        other.format_in_place = self.format_in_place
        return other

    def to_bytes(self) -> bytes:
        """The header as it is written: its lines, each with a newline, and the empty line."""
        lines = self.lines
        if not lines or not lines[0].startswith("#?"):
            lines = [MAGIC, *lines]
        return ("".join(f"{ln}\n" for ln in lines) + "\n").encode("latin-1", "replace")

    # --- values -------------------------------------------------------------------------
    def _values(self, key: str) -> list[str]:
        return [ln[len(key):] for ln in self.lines if ln.startswith(key)]

    @property
    def format(self) -> str | None:
        values = [v.strip().split()[0] for v in self._values("FORMAT=") if v.strip()]
        return values[-1] if values else None

    @property
    def exposure(self) -> float:
        product = 1.0
        for value in self._values("EXPOSURE="):
            product *= leading_float(value)
        return product

    @property
    def colorcorr(self) -> tuple[float, float, float]:
        product = [1.0, 1.0, 1.0]
        for value in self._values("COLORCORR="):
            numbers = leading_floats(value, 3)
            if numbers is not None:
                product = [p * n for p, n in zip(product, numbers)]
        return tuple(product)  # type: ignore[return-value]

    @property
    def pixaspect(self) -> float:
        product = 1.0
        for value in self._values("PIXASPECT="):
            product *= leading_float(value)
        return product

    @property
    def primaries(self) -> tuple[float, ...] | None:
        found = None
        for value in self._values("PRIMARIES="):
            numbers = leading_floats(value, 8)
            if numbers is not None:
                found = tuple(numbers)
        return found

    @property
    def view(self) -> str | None:
        """The options of the last VIEW= line (e.g. ``-vtv -vp 0 0 0 ...``)."""
        values = self._values("VIEW=")
        return values[-1].strip() if values else None

    @property
    def software(self) -> str | None:
        values = self._values("SOFTWARE=")
        return values[-1].strip() if values else None

    def __repr__(self) -> str:
        return f"Header({self.lines!r}, orientation={self.orientation!r})"


def _is_format(line: str) -> bool:
    return line.startswith("FORMAT=")


def split_header(data: bytes | memoryview, name: str) -> tuple[list[str], int]:
    """The header lines of ``data`` and the offset just after the empty line ending them.

    Raises PyradError naming ``name`` when the data does not start with a header or the
    header never ends.
    """
    if len(data) == 0:
        raise PyradError(f"{name}: empty file, not a Radiance file")
    first = data[0]
    if not (32 <= first < 127):
        raise PyradError(f"{name}: no Radiance header (not a Radiance file)")
    lines: list[str] = []
    pos = 0
    raw = bytes(data[: min(len(data), 1 << 20)]) if not isinstance(data, bytes) else data
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise PyradError(f"{name}: header does not end (truncated or not a Radiance file)")
        line = raw[pos:end]
        pos = end + 1
        if line in (b"", b"\r"):
            return lines, pos
        lines.append(line.decode("latin-1").rstrip("\r"))


def exposure_multiplier(text: str, option: str) -> float:
    """An exposure as Radiance's ra_* and pfilt read it: ``+2``/``-1`` f-stops, else a factor."""
    from pyrad.options import parse_float

    value = parse_float(text, option)
    if text.strip()[:1] in "+-":
        return math.pow(2.0, value)
    if value <= 0:
        from pyrad.errors import UsageError

        raise UsageError(f"option {option} expects a positive multiplier or +/- f-stops")
    return value
