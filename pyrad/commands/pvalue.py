"""pvalue: convert a Radiance picture to pixel values, or values back to a picture (-r).

Follows Radiance's pvalue (src/px/pvalue.c): pixels in file scanline order, each printed as
``x y r g b`` with x, y the pixel's position in the true image (y = 0 at the bottom), values
after the exposure change (-e) and, with -o, with the picture's EXPOSURE/COLORCORR undone.
"""

from __future__ import annotations

import contextlib
import math
import sys

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.image import (
    XDECR,
    XYZE_FORMAT,
    YDECR,
    YMAJOR,
    Header,
    Resolution,
    colrs_bytes,
    format_command,
    open_picture,
    write_bytes,
)
from pyrad.image.header import leading_float, leading_floats, parse_resolution, split_header
from pyrad.image.rgbe import float_to_rgbe
from pyrad.options import expand_option_files
from pyrad.streams import read_input_bytes

HELP = """\
usage: pyrad pvalue [options] [picture]
       pyrad pvalue -r [options] [valuefile]

Print the pixels of a Radiance picture (or an OpenEXR file: its values as stored), one per
line 'x y red green blue' (x, y: position in the picture, y = 0 at the bottom), or with -r make
a picture from such values.
  -h / +h     no header / header (default)
  -H / +H     no resolution line / resolution line (default)
  -o / +o     original values: undo the picture's EXPOSURE and COLORCORR
  -u / +u     print only pixels that differ from the previous one; with -r write flat
              (uncompressed) scanlines
  -e exp      exposure: a multiplier, or f-stops when it starts with + or - ('-e +1' doubles);
              '+e exp' does the same without recording EXPOSURE in the header
  -g gamma    gamma correction (inverse applied on output, applied on -r input); +g 1/gamma
  -b          brightness (luminance weighted) instead of RGB (Y for XYZE pictures)
  -pR -pG -pB only the red, green or blue primary
  -R          blue green red order instead of red green blue
  -d, -da     data only, no pixel positions (+d, +da: with positions), ascii
  -di         ascii integers (value*256); +di with positions
  -db         binary bytes        -dw, -dW  binary 16-bit words (native, byte-swapped)
  -df, -dF    binary floats       -dd, -dD  binary doubles (native, byte-swapped)
  -r          reverse: read values, write a picture
  -y res / +y res   (with -r) number of scanlines; -y: top to bottom, +y: bottom to top
  +x res / -x res   (with -r) scanline length; +x: left to right, -x: right to left; the
              order of -y and +x gives the scanline direction ('-y 480 +x 640' is standard)
Not supported (rejected with a message): -s nbytes (skip header bytes), -n (non-interleaved
values), -p xr yr xg yg xb yb xw yw (input primaries), -pXYZ (XYZ input), -O (watts/sr/m2
for XYZE pictures), -r file1 file2 file3 (one file per primary).
"""



def _luminance_weights() -> tuple[float, float, float]:
    """Radiance 6's CIE_rf, CIE_gf, CIE_bf: Y of its nominal primaries, equal-energy white."""
    xr, yr, xg, yg, xb, yb, xw, yw = 0.640, 0.330, 0.290, 0.600, 0.150, 0.060, 1 / 3, 1 / 3
    d = xr * (yg - yb) + xg * (yb - yr) + xb * (yr - yg)
    cr = (1 / yw) * (xw * (yg - yb) - yw * (xg - xb) + xg * yb - xb * yg)
    cg = (1 / yw) * (xw * (yb - yr) - yw * (xb - xr) - xr * yb + xb * yr)
    cb = (1 / yw) * (xw * (yr - yg) - yw * (xr - xg) + xr * yg - xg * yr)
    return yr * cr / d, yg * cg / d, yb * cb / d


BRIGHT_WEIGHTS = _luminance_weights()
BINARY = {"f": "f4", "d": "f8", "w": "u2", "b": "u1"}


class Settings:
    def __init__(self):
        self.header = True
        self.resolution = True
        self.uniq = False
        self.original = False
        self.gamma = 1.0
        self.exposure = 1.0  # every -e/+e
        self.expval = 1.0  # -e only: recorded as EXPOSURE
        self.reverse = False
        self.dataonly = False
        self.format = "a"
        self.fmtid = "ascii"
        self.swap = False
        self.prim = "all"  # or 0, 1, 2 or "bright"
        self.bgr = False
        self.res_flags = 0
        self.xres = 0
        self.yres = 0
        self.options: list[str] = []


def _exposure_value(text: str, option: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"option {option} expects a number, got '{text}'") from None
    if text[:1] in "+-":
        value = 2.0 ** value
    if not np.isfinite(value) or value <= 0:
        raise UsageError(f"option {option} expects a positive exposure, got '{text}'")
    return value


def parse_args(argv: list[str]) -> tuple[Settings, list[str]]:
    s = Settings()
    i = 0
    while i < len(argv) and argv[i][:1] in ("-", "+") and len(argv[i]) > 1:
        word = argv[i]
        sign, letter, rest = word[0], word[1], word[2:]

        def value() -> str:
            nonlocal i
            if i + 1 >= len(argv):
                raise UsageError(f"option {word} needs a value")
            i += 1
            return argv[i]

        if letter in "hHuorbR" and rest == "":
            on = sign == "-"
            if letter == "h":
                s.header = not on
            elif letter == "H":
                s.resolution = not on
            elif letter == "u":
                s.uniq = on
            elif letter == "o":
                s.original = on
            elif letter == "r":
                s.reverse = on
            elif letter == "b":
                s.prim = "bright" if on else "all"
            else:
                s.bgr = on
        elif letter == "e" and rest == "":
            d = _exposure_value(value(), word)
            s.exposure *= d
            if sign == "-":
                s.expval *= d
        elif letter == "g" and rest == "":
            g = leading_float(value())
            if g <= 0:
                raise UsageError(f"option {word} expects a positive gamma")
            s.gamma = 1.0 / g if sign == "+" else g
        elif letter == "p" and rest in ("r", "R", "g", "G", "b", "B"):
            s.prim = "rgb".index(rest.lower())
        elif letter == "p":
            raise UsageError(f"option {word} (output primaries / XYZ input) is not supported")
        elif letter == "d" and rest in ("", "a", "i", "b", "w", "W", "f", "F", "d", "D"):
            s.dataonly = sign == "-"
            fmt = rest.lower() or "a"
            s.format = fmt
            s.fmtid = {"a": "ascii", "i": "ascii", "b": "byte", "w": "16-bit", "f": "float",
                       "d": "double"}[fmt]
            if fmt in BINARY:
                s.dataonly = True
            if rest in ("W", "F", "D"):
                s.swap = True
        elif letter in "xX" and rest == "":
            s.resolution = False
            if sign == "-":
                s.res_flags |= XDECR
            s.xres = _positive_int(value(), word)
        elif letter in "yY" and rest == "":
            s.resolution = False
            if sign == "-":
                s.res_flags |= YDECR
            if s.xres == 0:
                s.res_flags |= YMAJOR
            s.yres = _positive_int(value(), word)
        elif letter == "s" and rest == "":
            raise UsageError("option -s (skip header bytes) is not supported")
        elif letter == "n" and rest == "":
            raise UsageError("option -n (non-interleaved values) is not supported")
        elif letter == "O" and rest == "":
            raise UsageError("option -O (original values in watts/sr/m2 for XYZE pictures) "
                             "is not supported; -o gives original values")
        else:
            raise UsageError(f"unknown option '{word}' (see -help)")
        i += 1
    s.options = argv[:i]
    if s.dataonly and s.format == "b":
        s.fmtid = "24-bit_rgb" if s.prim == "all" else "8-bit_grey"
    if s.dataonly and s.format == "w":
        s.fmtid = "48-bit_rgb" if s.prim == "all" else "16-bit_grey"
    files = argv[i:]
    if len(files) > 1:
        raise UsageError("only one input file is supported (-r with three separate primary "
                         "files is not)")
    return s, files


def _positive_int(text: str, option: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"option {option} expects an integer, got '{text}'") from None
    if value <= 0:
        raise UsageError(f"option {option} expects a positive resolution")
    return value


def _native_big_endian() -> bool:
    return sys.byteorder == "big"


def _endian_dtype(code: str, swap: bool) -> str:
    native = ">" if _native_big_endian() else "<"
    other = "<" if native == ">" else ">"
    return (other if swap else native) + code


# ---------------------------------------------------------------------------------------------
# picture -> values
def _positions(res: Resolution) -> tuple[np.ndarray, np.ndarray]:
    """x and y (true image, y up) of every pixel in file order (Radiance's pix2loc)."""
    scan, pos = np.meshgrid(np.arange(res.nscans), np.arange(res.scanlen), indexing="ij")
    x, y = (pos, scan) if res.flags & YMAJOR else (scan, pos)
    if res.flags & XDECR:
        x = res.xres - 1 - x
    if res.flags & YDECR:
        y = res.yres - 1 - y
    return x.reshape(-1), y.reshape(-1)


def _header_number(text: str) -> float:
    """A header variable's number as C's atof reads it, "nan" and "inf" included (the
    leading-number rule alone would read them as 0)."""
    words = text.split()
    if words:
        with contextlib.suppress(ValueError):
            return float(words[0])
    return leading_float(text)


def _exposure_color(s: Settings, header: Header) -> np.ndarray:
    """Radiance keeps the exposure as a float COLOR, scaled option by option."""
    color = np.ones(3, dtype=np.float32)
    color *= np.float32(s.exposure) if s.exposure != 1.0 else np.float32(1)
    if s.original:
        for line in header.lines:
            if line.startswith("EXPOSURE="):
                ev = _header_number(line[9:])
                if ev == 0 or not math.isfinite(ev):
                    shown = line[9:].strip()[:40]
                    raise PyradError(f"picture header has EXPOSURE={shown}, cannot undo it")
                color = (color.astype(np.float64) * (1.0 / ev)).astype(np.float32)
            elif line.startswith("COLORCORR="):
                cc = leading_floats(line[10:], 3)
                if cc and all(c != 0 for c in cc):
                    color = (color.astype(np.float64) / np.array(cc)).astype(np.float32)
    return color


def _output_header(s: Settings, header: Header, ncomp: int, res: Resolution) -> bytes:
    lines = []
    for line in header.lines:
        if line.startswith("FORMAT=") or line.startswith("BigEndian="):
            continue
        if s.original and (line.startswith("EXPOSURE=") or line.startswith("COLORCORR=")):
            continue
        lines.append(line)
    lines.append(format_command(["pvalue", *s.options]))
    if s.dataonly:
        lines.append(f"NCOMP={ncomp}")
        if not s.resolution and not s.uniq:
            lines.append(f"NCOLS={res.scanlen}")
            lines.append(f"NROWS={res.nscans}")
    if s.expval < 0.99 or s.expval > 1.01:
        lines.append(f"EXPOSURE={s.expval:.4e}")
    if s.swap:
        lines.append("BigEndian=0" if _native_big_endian() else "BigEndian=1")
    elif s.format not in ("a", "i", "b"):
        lines.append("BigEndian=1" if _native_big_endian() else "BigEndian=0")
    lines.append(f"FORMAT={s.fmtid}")
    return "".join(f"{ln}\n" for ln in lines).encode() + b"\n"


def _format_ascii(values: np.ndarray, xs, ys, s: Settings) -> bytes:
    """Lines as Radiance's printf formats print them ("%7d %7d " positions, "%15.3e" values)."""
    if s.format == "a":
        fast = _format_fixed_width(values, xs, ys, s.dataonly)
        if fast is not None:
            return fast
    count, ncol = values.shape
    if s.format == "i":
        numbers = np.trunc(values.astype(np.float64) * 256.0).astype(np.int64)
        field = " ".join(["%d"] * ncol) + "\n"
    else:
        numbers = values.astype(np.float64)
        field = " ".join(["%15.3e"] * ncol) + "\n"
    columns = [numbers[:, k].tolist() for k in range(ncol)]
    if not s.dataonly:
        columns = [xs.tolist(), ys.tolist(), *columns]
        field = "%7d %7d " + field
    table = np.empty((count, len(columns)), dtype=object)
    for k, column in enumerate(columns):
        table[:, k] = column
    return ((field * count) % tuple(table.ravel().tolist())).encode()


POSITION_WIDTH = 7   # "%7d"
VALUE_WIDTH = 15     # "%15.3e": never longer for a double (at most "-1.234e+308", 11 characters)


def _format_fixed_width(values: np.ndarray, xs, ys, dataonly: bool) -> bytes | None:
    """The lines of _format_ascii's "%15.3e" format, every field of fixed width, assembled as
    a byte array: each distinct value (a picture of RGBE pixels has few: at most 65536 per
    channel) is formatted once by Python's own "%15.3e" (the same digits as the C library's
    printf; values identical bit for bit share the text), positions in integer arithmetic.
    None when a position does not fit in "%7d"'s width (the general path prints it)."""
    count, ncol = values.shape
    numbers = np.ascontiguousarray(values, dtype=np.float64)
    if not dataonly and count and max(int(xs.max()), int(ys.max())) >= 10 ** POSITION_WIDTH:
        return None
    bits, inverse = np.unique(numbers.view(np.int64).reshape(-1), return_inverse=True)
    distinct = bits.view(np.float64).tolist()
    text = (("%15.3e" * len(distinct)) % tuple(distinct)).encode()
    if len(text) != VALUE_WIDTH * len(distinct):
        return None
    table = np.frombuffer(text, dtype=np.uint8).reshape(-1, VALUE_WIDTH)
    positions = 0 if dataonly else 2 * (POSITION_WIDTH + 1)
    width = positions + ncol * (VALUE_WIDTH + 1)
    lines = np.full((count, width), ord(" "), dtype=np.uint8)
    if not dataonly:
        lines[:, :POSITION_WIDTH] = _right_aligned_digits(xs)
        lines[:, POSITION_WIDTH + 1:2 * POSITION_WIDTH + 1] = _right_aligned_digits(ys)
    fields = table[inverse.reshape(count, ncol)]
    for k in range(ncol):
        start = positions + k * (VALUE_WIDTH + 1)
        lines[:, start:start + VALUE_WIDTH] = fields[:, k]
    lines[:, -1] = ord("\n")
    return lines.tobytes()


def _right_aligned_digits(numbers: np.ndarray) -> np.ndarray:
    """"%7d" of non-negative integers below 10**7 as (count, 7) ASCII bytes."""
    numbers = np.asarray(numbers, dtype=np.int64)
    out = np.full((numbers.size, POSITION_WIDTH), ord(" "), dtype=np.uint8)
    for k in range(POSITION_WIDTH):
        place = 10 ** k
        digit = (numbers // place) % 10 + ord("0")
        shown = (numbers >= place) | (k == 0)
        out[:, POSITION_WIDTH - 1 - k] = np.where(shown, digit, ord(" "))
    return out


def _format_binary(values: np.ndarray, s: Settings) -> bytes:
    if s.format in ("f", "d"):
        out = values.astype(_endian_dtype(BINARY[s.format], s.swap))
    else:
        scale = 256.0 if s.format == "b" else 65536.0
        top = 255 if s.format == "b" else 65535
        ints = np.minimum(np.trunc(values.astype(np.float64) * scale), top)
        out = np.maximum(ints, 0).astype(_endian_dtype(BINARY[s.format], s.swap))
    return out.tobytes()


def picture_to_values(s: Settings, source) -> None:
    pic = open_picture(source)
    header, res = pic.header, pic.resolution
    rgb = pic.read_scanlines().reshape(-1, 3)   # an OpenEXR file's values as stored
    xs, ys = _positions(res)
    if s.uniq:
        prev = np.vstack([np.zeros((1, 3), np.float32), rgb[:-1]])
        keep = np.any(rgb != prev, axis=1)
        rgb, xs, ys = rgb[keep], xs[keep], ys[keep]
    color = _exposure_color(s, header)
    if s.exposure != 1.0 or s.original:
        rgb = rgb * color
    if s.gamma < 0.95 or s.gamma > 1.05:
        rgb = np.power(rgb.astype(np.float64), 1.0 / s.gamma).astype(np.float32)
    if s.prim == "bright":
        if header.format == XYZE_FORMAT:
            values = rgb[:, 1:2]
        else:
            wr, wg, wb = BRIGHT_WEIGHTS
            c = rgb.astype(np.float64)
            values = (wr * c[:, 0] + wg * c[:, 1] + wb * c[:, 2])[:, None]
    elif s.prim == "all":
        values = rgb[:, ::-1] if s.bgr else rgb
    else:
        values = rgb[:, s.prim:s.prim + 1]
    out = sys.stdout.buffer
    if s.header:
        out.write(_output_header(s, header, values.shape[1], res))
    if s.resolution:
        out.write(res.line().encode())
    block = 1 << 16
    for start in range(0, values.shape[0], block):
        part = values[start:start + block]
        if s.format in ("a", "i"):
            out.write(_format_ascii(part, xs[start:start + block], ys[start:start + block], s))
        else:
            out.write(_format_binary(part, s))
    out.flush()


# ---------------------------------------------------------------------------------------------
# values -> picture
def values_to_picture(s: Settings, source, target=None) -> None:
    name = source or "<stdin>"
    data = read_input_bytes(source)
    offset = 0
    lines = ["#?RADIANCE"]
    if s.header:
        header_lines, offset = split_header(data, name)
        lines = []
        for line in header_lines:
            if line.startswith("FORMAT="):
                fmt = line[7:].strip()
                if fmt != s.fmtid:
                    raise PyradError(f"{name}: wrong input format {fmt} (expected {s.fmtid})")
                continue
            if line.startswith(("NCOMP=", "NCOLS=", "NROWS=")):
                continue  # describe the value file only (Radiance drops them too)
            if line.startswith("BigEndian="):
                big = line[10:].strip().startswith("1")
                s.swap = big != _native_big_endian()
                continue
            lines.append(line)
    if s.resolution:
        end = data.find(b"\n", offset)
        res = parse_resolution(data[offset:end].decode("latin-1")) if end >= 0 else None
        if res is None:
            raise PyradError(f"{name}: missing resolution")
        offset = end + 1
    else:
        if s.xres <= 0 or s.yres <= 0:
            raise UsageError("missing resolution: give -y and +x (or a resolution line)")
        res = Resolution(s.res_flags, s.xres, s.yres)
    npix = res.xres * res.yres
    ncomp = 3 if s.prim == "all" else 1
    values = _read_values(data[offset:], s, npix, ncomp, name)
    if ncomp == 1:
        values = np.repeat(values, 3, axis=1)
    elif s.bgr:
        values = values[:, ::-1]
    colors = values.astype(np.float32)
    if s.gamma < 0.95 or s.gamma > 1.05:
        colors = np.power(colors.astype(np.float64), s.gamma).astype(np.float32)
    if s.exposure != 1.0:
        colors = colors * np.float32(s.exposure)
    header = Header(lines)
    header.add_command(["pvalue", *s.options])
    if s.expval < 0.99 or s.expval > 1.01:
        header.add_line(f"EXPOSURE={s.expval:.4e}")
    header.set_format("32-bit_rle_rgbe")
    colrs = float_to_rgbe(colors).reshape(res.nscans, res.scanlen, 4)
    if s.uniq:  # flat scanlines
        data_out = header.to_bytes() + res.line().encode() + colrs.tobytes()
    else:
        data_out = colrs_bytes(colrs, header, res)
    write_bytes(target, data_out)


def _read_values(body: bytes, s: Settings, npix: int, ncomp: int, name: str) -> np.ndarray:
    if s.format in ("a", "i"):
        per_pixel = ncomp + (0 if s.dataonly else 2)
        words = body.split()
        if len(words) < npix * per_pixel:
            raise PyradError(f"{name}: read error (expected {npix} pixels, values end early)")
        try:
            numbers = np.array(words[:npix * per_pixel], dtype=np.float64)
        except ValueError:
            raise PyradError(f"{name}: read error (not a number among the values)") from None
        numbers = numbers.reshape(npix, per_pixel)[:, per_pixel - ncomp:]
        if s.format == "i":
            numbers = (np.trunc(numbers) + 0.5) / 256.0
        return numbers
    dtype = np.dtype(_endian_dtype(BINARY[s.format], s.swap))
    need = npix * ncomp * dtype.itemsize
    if len(body) < need:
        raise PyradError(f"{name}: read error (expected {npix} pixels, data ends early)")
    numbers = np.frombuffer(body, dtype=dtype, count=npix * ncomp).astype(np.float64)
    if s.format == "b":
        numbers = (numbers + 0.5) / 256.0
    elif s.format == "w":
        numbers = (numbers + 0.5) / 65536.0
    if not np.all(np.isfinite(numbers)):
        raise PyradError(f"{name}: input values include NaN or infinity")
    return numbers.reshape(npix, ncomp)


def main(argv: list[str]) -> int:
    s, files = parse_args(expand_option_files(argv))
    source = files[0] if files else None
    if s.reverse:
        values_to_picture(s, source)
    else:
        picture_to_values(s, source)
    return 0
