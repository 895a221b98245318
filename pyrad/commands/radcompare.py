"""radcompare: compare two Radiance files for significant differences (Radiance's radcompare).

The file type comes from the header's FORMAT= line, as in radcompare.c: RGBE/XYZE pictures are
compared pixel by pixel with the measure of pyrad.image.compare, 'ascii' data and headerless text
line by line and word by word (numbers within the limits, other words exactly), 'float' and
'double' data value by value, anything else byte for byte. Header variables (NAME=value lines,
but SOFTWARE, CAPDATE, GMT and FRAME) must match in both files unless -h. Reports go to the
standard output in radcompare's words; the exit status is 0 within the limits, 1 beyond them,
2 on an error (a file that cannot be read, bad usage).

pyrad's own additions (long options, after Radiance's): --reduce compares the 128x128 reductions
(pfilt -1 -r 1 -x 128 -y 128 -pa 1, pyrad's pfilt in process) so pictures of different sizes
compare by the rule pyrad's tests use; --diff FILE writes |test - reference| per channel;
--heatmap FILE.png writes a false-colour map of each pixel's larger relative difference;
--stats prints the largest and RMS difference over every value.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np

from pyrad.errors import PyradError, UsageError

HELP = """\
usage: pyrad radcompare [-h][-c#][-s|-w|-v][-rel min_test][-rms epsilon][-max epsilon]
                        [--reduce][--diff FILE][--heatmap FILE.png][--stats] reference test

Compare two Radiance files (pictures, text, float/double data, anything else as bytes).
  -h           toggle ignoring header differences
  -c#          ignore text lines whose first non-blank character is #  (-c alone: no comments)
  -s           silent: report nothing, only the exit status
  -w           report differences but no warnings
  -v           verbose: the data format, the differing values, the RMS difference
  -rel min     relative differences, the mean magnitude floored at min (default 1e-5);
               0 or less compares absolute differences
  -rms eps     limit of the RMS difference over all values (default 0.01)
  -max eps     limit of any single difference (default 0.25; negative: no limit)
A '-' as the first or second file reads the standard input. Exit status: 0 within the limits,
1 beyond them, 2 on an error. Pictures compare two values per pixel: the grey value (R+G+B)/3
and the channel largest in the reference pixel. Radiance's render tests use
-rel 0.007 -rms 0.1 -max 1.5 on 128x128 reductions (--reduce).

pyrad's own options:
  --reduce        compare the pictures' pfilt -1 -r 1 -x 128 -y 128 -pa 1 reductions (pyrad's
                  pfilt), so a render and a reference of different sizes compare
  --diff FILE     write the difference picture |test - reference| (RGBE; OpenEXR for .exr)
  --heatmap FILE  write a PNG heat map: each pixel's larger relative difference in falsecolor's
                  palette, scaled to -max (to the largest difference when -max is negative),
                  with a legend
  --stats         print the largest and the RMS difference over all values, whatever the verdict

Not supported (rejected with a message): none (every radcompare option is accepted; 16-bit
encoded depth and 32-bit encoded normal maps are refused by name, exit status 2).
"""

IGNORED_HEADER_KEYS = ("SOFTWARE", "CAPDATE", "GMT", "FRAME")
RGBE, XYZE = "32-bit_rle_rgbe", "32-bit_rle_xyze"
DEPTH, NORMAL = "16-bit_encoded_depth", "32-bit_encoded_normal"
TEXT, BINARY, UNKNOWN = "TEXT_generic", "BINARY_unknown", "Unrecognized"
EXR = "OpenEXR"
KNOWN_FORMATS = ("ascii", RGBE, XYZE, DEPTH, NORMAL, "float", "double", "BSDF_RBFmesh",
                 "Radiance_octree", "Radiance_tmesh", "8-bit_indexed_name",
                 "16-bit_indexed_name", "24-bit_indexed_name")
SUFFIX = ("th", "st", "nd", "rd", "th", "th", "th", "th", "th", "th")   # radcompare's num_sfx
QUIET, ERRORS, WARNINGS, VERBOSE = 0, 1, 2, 3


class CompareError(PyradError):
    """An input radcompare cannot read: exit status 2, as radcompare's errors."""

    exit_status = 2


@dataclass
class Settings:
    report: int = WARNINGS
    ignore_header: bool = False
    comment: str = ""
    rel_min: float = 1e-5
    rms_lim: float = 0.01
    max_lim: float = 0.25
    reduce: bool = False
    diff_file: str | None = None
    heatmap_file: str | None = None
    stats: bool = False
    files: list[str] = field(default_factory=list)


def _number(args: list[str], i: int, option: str) -> float:
    if i >= len(args):
        raise UsageError(f"{option} needs a value")
    try:
        return float(args[i])
    except ValueError:
        raise UsageError(f"{option}: '{args[i]}' is not a number") from None


def _file_argument(args: list[str], i: int, option: str) -> str:
    if i >= len(args):
        raise UsageError(f"{option} needs a file name")
    return args[i]


def parse_args(argv: list[str]) -> Settings:
    """Radiance's option words (radcompare reads them by their first letters, so -relative is
    -rel; pyrad does the same), pyrad's long options, then exactly two files."""
    s = Settings()
    args = list(argv)
    i = 0
    while i < len(args) and args[i].startswith("-"):
        word = args[i]
        if word == "-":                 # the first file from the standard input
            break
        if word == "--reduce":
            s.reduce = True
        elif word == "--stats":
            s.stats = True
        elif word == "--diff":
            i += 1
            s.diff_file = _file_argument(args, i, word)
        elif word == "--heatmap":
            i += 1
            s.heatmap_file = _file_argument(args, i, word)
        elif word.startswith("--"):
            raise UsageError(f"unknown option '{word}' (see -help)")
        elif word[1] == "h":
            s.ignore_header = not s.ignore_header
        elif word[1] == "c":
            s.comment = word[2:3]
        elif word[1] == "s":
            s.report = QUIET
        elif word[1] == "w":
            s.report = min(s.report, ERRORS)
        elif word[1] == "v":
            s.report = VERBOSE
        elif word[1] == "m":
            i += 1
            s.max_lim = _number(args, i, "-max")
        elif word[1:3] == "re":
            i += 1
            s.rel_min = _number(args, i, "-rel")
        elif word[1:3] == "rm":
            i += 1
            s.rms_lim = _number(args, i, "-rms")
        else:
            raise UsageError(f"unknown option '{word}' (see -help)")
        i += 1
    s.files = args[i:]
    if len(s.files) != 2:
        raise UsageError("usage: radcompare [-h][-c#][-s|-w|-v][-rel min_test][-rms epsilon]"
                         "[-max epsilon] reference test")
    return s


# ---------------------------------------------------------------------------------------------
# reporting and the running sum of squared differences (real_check, good_RMS)
class Tally:
    """radcompare's reports (standard output) and its running RMS of every real compared."""

    def __init__(self, settings: Settings, names: tuple[str, str]):
        self.s = settings
        self.names = names
        self.diff2sum = 0.0
        self.count = 0
        self.largest = 0.0
        self.lines: list[str] = []

    def say(self, level: int, text: str) -> None:
        if self.s.report >= level:
            self.lines.append(text)

    @property
    def relative(self) -> str:
        return "relative " if self.s.rel_min > 0 else ""

    def exceeds(self, r1: float, r2: float) -> None:
        self.say(ERRORS, f"radcompare: {self.relative}difference between {r1:.8g} and {r2:.8g}"
                         f" exceeds epsilon of {self.s.max_lim:.8g}")

    def real_check(self, r1: float, r2: float) -> bool:
        from pyrad.image.compare import value_differences

        diff = float(value_differences(r1, r2, self.s.rel_min))
        if self.s.max_lim >= 0 and diff > self.s.max_lim:
            self.exceeds(r1, r2)
            return False
        self.add(np.array([diff]))
        return True

    def add(self, diffs: np.ndarray) -> None:
        if diffs.size:
            self.diff2sum += float(np.sum(diffs * diffs))
            self.count += int(diffs.size)
            self.largest = max(self.largest, float(diffs.max()))

    def good_rms(self) -> bool:
        if not self.count:
            return True
        rms = math.sqrt(self.diff2sum / self.count)
        a, b = self.names
        if self.diff2sum / self.count > self.s.rms_lim * self.s.rms_lim:
            self.say(ERRORS, f"radcompare: {self.relative}RMS difference between '{a}' and '{b}'"
                             f" of {rms:.5g} exceeds limit of {self.s.rms_lim:.5g}")
            return False
        self.say(VERBOSE, f"radcompare: {self.relative}RMS difference of reals in '{a}' and "
                          f"'{b}' is {rms:.5g}")
        return True


# ---------------------------------------------------------------------------------------------
# inputs and their headers
@dataclass
class Input:
    name: str
    data: bytes
    kind: str = UNKNOWN
    variables: dict[str, str] = field(default_factory=dict)
    header_lines: int = 0
    offset: int = 0               # where the data after the header starts
    swap: bool = False            # BigEndian= differs from this machine's order


def read_input(name: str) -> bytes:
    if name == "-":
        return sys.stdin.buffer.read()
    try:
        with open(name, "rb") as stream:
            return stream.read()
    except OSError as exc:
        raise CompareError(f"{name}: cannot open for reading ({exc.strerror})") from None


def _set_variable(inp: Input, line: str) -> None:
    """setheadvar: NAME=value lines (NAME starting with a letter) but the ignored names;
    EXPOSURE values multiply; BigEndian= decides byte swapping and is not compared."""
    if not line[:1].isalpha():
        return
    key_end = 0
    while key_end < len(line) and not line[key_end].isspace() and line[key_end] != "=":
        key_end += 1
    key, rest = line[:key_end], line[key_end:].lstrip()
    if not rest.startswith("="):
        return
    value = rest[1:].strip()
    if key == "BigEndian":
        inp.swap = value[:1] not in ("", "0") if sys.byteorder == "little" else value[:1] == "0"
        return
    if not value or key in IGNORED_HEADER_KEYS:
        return
    if key == "EXPOSURE" and key in inp.variables:
        from pyrad.image.header import leading_float

        value = f"{leading_float(inp.variables[key]) * leading_float(value):.6e}"
    inp.variables[key] = value


def identify(inp: Input, tally: Tally) -> None:
    """identify_type: a '#?' header's variables and FORMAT, else binary or text by content."""
    data = inp.data
    if not data:
        tally.say(ERRORS, f"{inp.name}: unexpected end-of-file")
        raise _Stop(2)
    if data[:4] == b"\x76\x2f\x31\x01":
        inp.kind = EXR
        return
    if data[:2] != b"#?":
        sample = data[:10240]
        inp.kind = BINARY if any(b == 0 or b > 127 for b in sample) else TEXT
        return
    end = data.find(b"\n")
    if end < 0:
        tally.say(ERRORS, f"{inp.name}: unexpected end-of-file")
        raise _Stop(2)
    ident = data[2:end + 1].decode("latin-1")
    if not ident.startswith("RADIANCE"):
        tally.say(WARNINGS, f"{inp.name}: warning - unexpected header ID: {ident.rstrip()}")
    inp.header_lines = 1
    pos = end + 1
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise CompareError(f"{inp.name}: unknown error reading header")
        line = data[pos:end + 1].decode("latin-1")
        pos = end + 1
        if line.rstrip("\r\n") == "":
            break
        inp.header_lines += 1
        _set_variable(inp, line)
    inp.header_lines += 1
    inp.offset = pos
    fmt = inp.variables.get("FORMAT", "")
    inp.kind = fmt if fmt in KNOWN_FORMATS else UNKNOWN


class _Stop(Exception):
    """The comparison's verdict, raised from deep inside it."""

    def __init__(self, status: int):
        self.status = status


# ---------------------------------------------------------------------------------------------
# words and lines (equiv_string)
def _skip_int(s: str, i: int) -> int | None:
    while i < len(s) and s[i].isspace():
        i += 1
    if i < len(s) and s[i] in "+-":
        i += 1
    if i >= len(s) or not s[i].isdigit():
        return None
    while i < len(s) and s[i].isdigit():
        i += 1
    return i


def _skip_float(s: str, i: int) -> int | None:
    while i < len(s) and s[i].isspace():
        i += 1
    if i < len(s) and s[i] in "+-":
        i += 1
    start, cp = i, i
    while cp < len(s) and s[cp].isdigit():
        cp += 1
    if cp < len(s) and s[cp] == ".":
        cp += 1
        start += 1
        while cp < len(s) and s[cp].isdigit():
            cp += 1
    if cp == start:
        return None
    if cp < len(s) and s[cp] in "eE":
        cp += 1
        if cp < len(s) and s[cp].isspace():
            return None
        return _skip_int(s, cp)
    return cp


def _word_end(s: str, i: int) -> int:
    while i < len(s) and not s[i].isspace():
        i += 1
    return i


def _skip_space(s: str, i: int) -> int:
    while i < len(s) and s[i].isspace():
        i += 1
    return i


def equivalent(s1: str, s2: str, tally: Tally) -> bool:
    """Word by word: quoted text exactly, numbers within the limits (integers exactly unless the
    other is a real), other words exactly."""
    i, j = _skip_space(s1, 0), _skip_space(s2, 0)
    while i < len(s1):
        if j >= len(s2):
            return False
        quote = s1[i] if s1[i] in "'\"" else ""
        if quote:
            close = s1.find(quote, i + 1)
            if close < 0 or s2[j:j + close + 1 - i] != s1[i:close + 1]:
                return False
            i, j = close + 1, j + close + 1 - i
        else:
            e1, e2 = _word_end(s1, i), _word_end(s2, j)
            w1, w2 = s1[i:e1], s2[j:e2]
            kind = "str"
            if _skip_int(s1, i) == e1:
                if _skip_int(s2, j) == e2:
                    kind = "int"
                elif _skip_float(s2, j) == e2:
                    kind = "float"
            elif _skip_float(s1, i) == e1:
                if _skip_float(s2, j) != e2:
                    return False
                kind = "float"
            if kind == "float":
                if not tally.real_check(_atof(w1), _atof(w2)):
                    return False
            elif w1 != w2:
                return False
            i, j = e1, e2
        i, j = _skip_space(s1, i), _skip_space(s2, j)
    return j >= len(s2)


def _atof(word: str) -> float:
    from pyrad.image.header import leading_float

    return leading_float(word)


def _text_lines(inp: Input, comment: str) -> list[str]:
    text = inp.data[inp.offset:].decode("latin-1")
    lines = text.splitlines(keepends=True)
    if comment:
        lines = ["\n" if line.lstrip().startswith(comment) else line for line in lines]
    return lines


def compare_text(a: Input, b: Input, tally: Tally) -> bool:
    tally.say(VERBOSE, "radcompare: comparing inputs as ASCII text" +
              (f", ignoring comments starting with '{tally.s.comment}'" if tally.s.comment
               else ""))
    lines1, lines2 = _text_lines(a, tally.s.comment), _text_lines(b, tally.s.comment)
    n1, n2 = a.header_lines, b.header_lines
    k2 = 0
    for line1 in lines1:
        n1 += 1
        if not line1.strip():
            continue
        line2 = None
        while k2 < len(lines2):
            candidate = lines2[k2]
            k2 += 1
            n2 += 1
            if candidate.strip():
                line2 = candidate
                break
        if line2 is None:
            tally.say(ERRORS, f"{b.name}: unexpected end-of-file")
            return False
        if not equivalent(line1, line2, tally):
            tally.say(ERRORS, f"radcompare: inputs '{a.name}' and '{b.name}' differ at line "
                              f"{n1}|{n2}")
            if len(line1) < 256 and len(line2) < 256:
                tally.say(VERBOSE, "------------- Mismatch -------------")
                tally.say(VERBOSE, f"{a.name}@{n1}:\t{line1.rstrip(chr(10))}")
                tally.say(VERBOSE, f"{b.name}@{n2}:\t{line2.rstrip(chr(10))}")
            return False
    if any(line.strip() for line in lines2[k2:]):
        tally.say(ERRORS, f"{a.name}: unexpected end-of-file")
        return False
    return tally.good_rms()


# ---------------------------------------------------------------------------------------------
# bytes, floats and doubles
def compare_binary(a: Input, b: Input, tally: Tally) -> bool:
    tally.say(VERBOSE, "radcompare: comparing inputs as binary")
    x = np.frombuffer(a.data, np.uint8)[a.offset:]
    y = np.frombuffer(b.data, np.uint8)[b.offset:]
    common = min(x.size, y.size)
    differ = np.flatnonzero(x[:common] != y[:common])
    if differ.size == 0:
        if x.size == y.size:
            return True
        tally.say(ERRORS, f"{(a if x.size < y.size else b).name}: unexpected end-of-file")
        return False
    k = int(differ[0])
    tally.say(ERRORS, f"radcompare: binary files '{a.name}' and '{b.name}' differ at byte "
                      f"offset {a.offset + k + 1}|{b.offset + k + 1}")
    tally.say(VERBOSE, f"radcompare: byte in '{a.name}' is 0x{int(x[k]):X}, byte in "
                       f"'{b.name}' is 0x{int(y[k]):X}")
    return False


def compare_reals(a: Input, b: Input, tally: Tally, dtype: str) -> bool:
    width = 4 if dtype == "float" else 8
    what = "32-bit IEEE floats" if width == 4 else "64-bit IEEE doubles"
    tally.say(VERBOSE, f"radcompare: comparing inputs as {what}")
    x, y = (_reals(inp, width) for inp in (a, b))
    common = min(x.size, y.size)
    from pyrad.image.compare import first_over, value_differences

    diff = value_differences(x[:common], y[:common], tally.s.rel_min)
    bad = first_over(diff, tally.s.max_lim)
    if bad is not None:
        tally.exceeds(float(x[bad]), float(y[bad]))
        tally.say(ERRORS, f"radcompare: {bad + 1}{SUFFIX[(bad + 1) % 10]} {dtype} values differ")
        return False
    if x.size != y.size:
        tally.say(ERRORS, "radcompare: unexpected end-of-file")
        return False
    if tally.s.stats:
        _print_stats(diff, tally)
    tally.add(diff)
    return tally.good_rms()


def _reals(inp: Input, width: int) -> np.ndarray:
    raw = inp.data[inp.offset:]
    raw = raw[:len(raw) - len(raw) % width]
    order = (">" if sys.byteorder == "little" else "<") if inp.swap else "="
    return np.frombuffer(raw, dtype=np.dtype(f"{order}f{width}")).astype(np.float64)


# ---------------------------------------------------------------------------------------------
# pictures
def _picture(inp: Input):
    """(rgb in file scanline order, orientation flags, xres, yres) of an RGBE/XYZE or EXR input."""
    import io

    from pyrad.image import PIXSTANDARD, PictureFile, read_picture_stream

    if inp.kind == EXR:
        rgb, _ = read_picture_stream(io.BytesIO(inp.data), inp.name)
        return rgb, PIXSTANDARD, rgb.shape[1], rgb.shape[0]
    pic = PictureFile(inp.data, inp.name, truncated_ok=True)
    return pic.read_scanlines(), pic.flags, pic.width, pic.height


def compare_pictures(a: Input, b: Input, tally: Tally) -> bool:
    from pyrad.image import PIXSTANDARD, file_to_display
    from pyrad.image.compare import compared_values, first_over, value_differences

    tally.say(VERBOSE, "radcompare: comparing inputs as HDR images")
    try:
        (rgb1, flags1, w1, h1), (rgb2, flags2, w2, h2) = _picture(a), _picture(b)
    except PyradError as exc:
        if "truncated" not in str(exc):
            raise CompareError(str(exc)) from None
        tally.say(ERRORS, "radcompare: unexpected end-of-file")
        return False
    if tally.s.reduce:
        rgb1, rgb2 = (_reduced(rgb, flags, inp) for rgb, flags, inp in
                      ((rgb1, flags1, a), (rgb2, flags2, b)))
        flags1 = flags2 = PIXSTANDARD
        (h1, w1), (h2, w2) = rgb1.shape[:2], rgb2.shape[:2]
    if flags1 != flags2:
        tally.say(ERRORS, f"radcompare: HDR images '{a.name}' and '{b.name}' have different "
                          f"pixel ordering")
        return False
    if (w1, h1) != (w2, h2):
        tally.say(ERRORS, f"radcompare: HDR images '{a.name}' and '{b.name}' are different "
                          f"sizes")
        return False
    values = compared_values(rgb1, rgb2)
    diff = value_differences(values[..., 0], values[..., 1], tally.s.rel_min)
    _write_extras(tally.s, file_to_display(rgb1, flags1), file_to_display(rgb2, flags1),
                  file_to_display(diff.max(axis=2), flags1))
    if tally.s.stats:
        _print_stats(diff, tally)
    bad = first_over(diff, tally.s.max_lim)
    if bad is not None:
        y, x, which = np.unravel_index(bad, diff.shape)
        tally.exceeds(*(float(v) for v in values[y, x, which]))
        tally.say(ERRORS, f"radcompare: pixels at scanline {y} offset {x} differ")
        for inp, rgb in ((a, rgb1), (b, rgb2)):
            r, g, bl = (float(c) for c in rgb[y, x])
            tally.say(VERBOSE, f"{inp.name}: (R,G,B)=({r:g},{g:g},{bl:g})")
        return False
    tally.add(diff)
    return tally.good_rms()


def _reduced(rgb: np.ndarray, flags: int, inp: Input) -> np.ndarray:
    from pyrad.image import file_to_display
    from pyrad.image.compare import reduce_128
    from pyrad.image.header import Header

    header = Header()
    if "EXPOSURE" in inp.variables:
        header.add_line(f"EXPOSURE={inp.variables['EXPOSURE']}")
    if inp.variables.get("FORMAT") == XYZE:
        header.format = XYZE
    return reduce_128(np.ascontiguousarray(file_to_display(rgb, flags)), header)


def _print_stats(diff: np.ndarray, tally: Tally) -> None:
    from pyrad.image.compare import summarize

    result = summarize(diff)
    tally.lines.append(f"radcompare: {tally.relative}difference of {result.count} values: largest "
          f"{result.max:.5g}, RMS {result.rms:.5g}")


def _write_extras(s: Settings, ref: np.ndarray, test: np.ndarray, per_pixel: np.ndarray) -> None:
    if s.diff_file:
        from pyrad.image import write_picture

        write_picture(s.diff_file, np.abs(test.astype(np.float32) - ref.astype(np.float32)))
    if s.heatmap_file:
        from pyrad.image.falsecolor import FalseColorSettings, falsecolor
        from pyrad.image.ldr import ldr_bytes
        from pyrad.streams import write_bytes

        top = s.max_lim if s.max_lim > 0 else max(float(per_pixel.max()), 1e-9)
        settings = FalseColorSettings(scale=top, mult=1.0, label="rel diff" if s.rel_min > 0
                                      else "diff")
        heat = falsecolor(np.repeat(per_pixel[..., None], 3, axis=2).astype(np.float32),
                          settings, luminance=per_pixel)
        write_bytes(s.heatmap_file, ldr_bytes(heat, "png"))


# ---------------------------------------------------------------------------------------------
_TABLE_SIZES = (31, 61, 127, 251, 509, 1021, 2039, 4093, 8191)   # lookup.c's first primes


def _key_hash(key: str) -> int:
    """lookup.c's string hash: each byte, spread as 157 * byte mod 256, shifted by a step of
    11 bits mod 16 and XORed in."""
    h, shift = 0, 0
    for byte in key.encode("latin-1"):
        shift += 11
        h ^= ((157 * byte) & 0xFF) << (shift & 0xF)
    return h


def _table_size(count: int) -> int:
    count += count >> 1
    return next((size for size in _TABLE_SIZES if size > count), count * 2 + 1)


def table_order(keys) -> list[str]:
    """The order radcompare visits header variables in: the slots of its open-addressing hash
    table (quadratic probing, grown when full), last slot first. It names the first variable
    that differs, so pyrad visits them in the same order to name the same one."""
    size = _table_size(1)
    slots: list[str | None] = [None] * size

    def place(table: list, key: str) -> bool:
        h = _key_hash(key)
        index, step = h % len(table), 1
        for _ in range(len(table)):
            if table[index] is None or table[index] == key:
                table[index] = key
                return True
            index += step
            step += 2
            if index >= len(table):
                index %= len(table)
        return False

    for key in keys:
        while not place(slots, key):
            old = slots
            slots = [None] * _table_size(len(old) + 1)
            for held in reversed(old):
                if held is not None:
                    place(slots, held)
    return [key for key in reversed(slots) if key is not None]


def headers_match(a: Input, b: Input, tally: Tally) -> bool:
    for key in table_order(a.variables):
        value = a.variables[key]
        if key not in b.variables:
            tally.say(ERRORS, f"radcompare: variable '{key}' missing in '{b.name}'")
            return False
        if not equivalent(value, b.variables[key], tally):
            tally.say(ERRORS, f"radcompare: header variable '{key}' has different values")
            tally.say(VERBOSE, f"{a.name}: {key}={value}")
            tally.say(VERBOSE, f"{b.name}: {key}={b.variables[key]}")
            return False
    extra = len(b.variables) - len(a.variables)
    if extra:
        tally.say(WARNINGS, f"radcompare: warning - '{b.name}' has {extra} extra header "
                            f"setting(s)")
    return True


def compare(s: Settings, tally: Tally) -> int:
    first, second = s.files
    if first == second:
        tally.say(WARNINGS, "radcompare: warning - identical inputs given")
        return 0
    a = Input("<stdin>" if first == "-" else first, read_input(first))
    b = Input("<stdin>" if second == "-" else second, read_input(second))
    tally.names = (a.name, b.name)
    identify(a, tally)
    identify(b, tally)
    if EXR in (a.kind, b.kind) and {a.kind, b.kind} <= {EXR, RGBE}:
        return int(not compare_pictures(a, b, tally))
    if a.kind != b.kind:
        tally.say(ERRORS, f"radcompare: '{a.name}' format is {a.kind} and '{b.name}' is "
                          f"{b.kind}")
        return 1
    check_header = not s.ignore_header and a.kind not in (TEXT, BINARY)
    if check_header and not headers_match(a, b, tally):
        return 1
    if check_header:
        if a.header_lines != b.header_lines:
            tally.say(WARNINGS, "radcompare: warning - headers are different lengths")
        if a.kind == UNKNOWN:
            tally.say(WARNINGS, "radcompare: warning - unrecognized format")
    tally.say(VERBOSE, f"radcompare: data format is {a.kind}")
    if a.kind in ("float", "double"):
        for inp in (a, b):
            if inp.swap:
                tally.say(VERBOSE, f"radcompare: input '{inp.name}' is byte-swapped")
    if a.kind in (DEPTH, NORMAL):
        raise CompareError(f"{a.kind} maps are not supported by pyrad's radcompare")
    if a.kind in (RGBE, XYZE):
        return int(not compare_pictures(a, b, tally))
    if a.kind in (TEXT, "ascii"):
        return int(not compare_text(a, b, tally))
    if a.kind in ("float", "double"):
        return int(not compare_reals(a, b, tally, a.kind))
    return int(not compare_binary(a, b, tally))


def main(argv: list[str]) -> int:
    try:
        s = parse_args(argv)
    except UsageError as exc:
        raise CompareError(str(exc)) from None
    tally = Tally(s, tuple(s.files) if len(s.files) == 2 else ("", ""))
    try:
        status = compare(s, tally)
    except _Stop as stop:
        status = stop.status
    except PyradError as exc:
        _flush(tally)
        raise CompareError(str(exc)) from None
    _flush(tally)
    return status


def _flush(tally: Tally) -> None:
    if tally.lines:
        sys.stdout.write("\n".join(tally.lines) + "\n")
