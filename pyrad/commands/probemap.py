"""probemap: redraw a light probe from one mapping into another (mirror ball, angular map,
latitude-longitude). No Radiance program does this; HDRShop's panoramic transformations did,
for Debevec's tutorial. The mappings are pyrad/probes/mappings.py's, the resampling
pyrad/probes/resample.py's.
"""

from __future__ import annotations

from pyrad.errors import PyradError, UsageError
from pyrad.image import read_picture, write_picture
from pyrad.options import ArgReader, unknown_option
from pyrad.probes.mappings import MAPPINGS, Mapping, capture_frame, mapping
from pyrad.probes.resample import MAX_SUPERSAMPLING, remap

HELP = f"""\
usage: pyrad probemap [-i ball|angular|latlong][-o ball|angular|latlong][-x res][-y res]
                      [-s N][-vd dx dy dz][-vu ux uy uz] [input [output]]

Redraw a light probe picture in another mapping: a mirror-ball photograph as the angular map
that angmap.cal reads, as a latitude-longitude picture for latlong.cal, and back. The picture
is read from standard input and written to standard output when no names are given (a name
ending in .exr reads or writes OpenEXR).
  -i map    the input's mapping (default ball)
  -o map    the output's mapping (default angular)
              ball     orthographic picture of a mirror sphere filling the picture's inscribed
                       circle, taken from +z (looking along -z, +y up): +z at the centre, -z on
                       the rim, +x on the right; square
              angular  Debevec's angular map (angmap.cal): the same layout, distance from the
                       centre proportional to the angle from +z; square
              latlong  latitude-longitude (latlong.cal), 2:1: -z at the centre, +x to its right,
                       +z on the left and right edges, +y along the top row
  -x res    output width
  -y res    output height. Given one, the other follows the output's shape (square, or
            2:1). Default: the input's size; a square input of N pixels makes an N x N/2
            latitude-longitude picture, a W x H latitude-longitude one a W x W square
  -s N      N x N samples in every output pixel (1 to {MAX_SUPERSAMPLING}); default: chosen pixel by
            pixel from how many input pixels the output pixel covers, so shrinking averages
  -vd dx dy dz, -vu ux uy uz
            how the input probe was captured: the camera's view direction and up (rpict's
            -vd and -vu; default -vd 0 0 -1 -vu 0 1 0). A ball or angular input shows the
            direction opposite -vd (behind the camera) at its centre, a latlong input -vd
            itself. The output is in the world of angmap.cal and latlong.cal (+z the
            probe's centre, +y up): -vd 1 0 0 -vu 0 0 1 turns a ball shot looking along +x
            with z up into it
Pixels outside a ball's or angular map's circle are 0.

Not supported (rejected with a message): none (a pyrad command, not a Radiance program).
"""

MAX_PIXELS = 1 << 26          # a 11585 x 5792 latitude-longitude picture; about 0.8 GB of floats


def main(argv: list[str]) -> int:
    options, files, option_words = parse(argv)
    source, target = options["i"], options["o"]
    if options["x"] is not None and options["y"] is not None:
        output_size(None, source, target, options["x"], options["y"])   # before any reading
    rgb, header = read_picture(files[0] if files else None)
    check_shape(rgb.shape, source)
    if abs(header.pixaspect - 1.0) > 0.01:
        raise PyradError(f"the input's pixels are not square (PIXASPECT={header.pixaspect:g}); "
                         "a probe must be resampled to square pixels first (pfilt -p 1)")
    width, height = output_size(rgb.shape, source, target, options["x"], options["y"])
    frame = capture_frame(options["vd"], options["vu"])
    out = remap(rgb, source, target, width, height, frame, options["s"])
    write_picture(files[1] if len(files) > 1 else None, out, output_header(header, option_words))
    return 0


def parse(argv: list[str]) -> tuple[dict, list[str], list[str]]:
    """The options (defaults filled in), the file names and the option words."""
    options = {"i": MAPPINGS["ball"], "o": MAPPINGS["angular"], "x": None, "y": None,
               "s": None, "vd": (0.0, 0.0, -1.0), "vu": (0.0, 1.0, 0.0)}
    reader = ArgReader(argv)
    while reader.has_more() and reader.peek().startswith("-") and reader.peek() != "-":
        word = reader.next_word()
        if word in ("-i", "-o"):
            options[word[1:]] = mapping(reader.value(word))
        elif word in ("-x", "-y"):
            options[word[1:]] = positive(reader.value_int(word), word)
        elif word == "-s":
            count = reader.value_int(word)
            if not 1 <= count <= MAX_SUPERSAMPLING:
                raise UsageError(f"option -s expects 1 to {MAX_SUPERSAMPLING} samples a side, "
                                 f"got {count}")
            options["s"] = count
        elif word in ("-vd", "-vu"):
            options[word[1:]] = tuple(reader.values_float(word, 3))
        else:
            raise unknown_option(word)
    option_words = reader.words[:reader.pos]
    files = reader.rest()
    if len(files) > 2:
        raise UsageError("usage: probemap [options] [input [output]] (see -help)")
    return options, files, option_words


def positive(value: int, option: str) -> int:
    if value < 1:
        raise UsageError(f"option {option} expects a positive size, got {value}")
    return value


def named(mapping: Mapping) -> str:
    """'a ball', 'an angular', 'a latlong'."""
    return f"{'an' if mapping.name[0] in 'aeiou' else 'a'} {mapping.name}"


def check_shape(shape, source: Mapping) -> None:
    """Refuse pictures that cannot be in ``source``'s mapping (before any work is done)."""
    height, width = shape[:2]
    if width != source.aspect * height:
        need = "square" if source.aspect == 1 else f"{source.aspect}:1 (twice as wide as high)"
        hint = (" (crop it to the sphere's bounding square)" if source.name == "ball" else "")
        raise PyradError(f"{named(source)} picture must be {need}, got {width}x{height}{hint}")


def output_size(shape, source: Mapping, target: Mapping, x: int | None,
                y: int | None) -> tuple[int, int]:
    """(width, height) of the output: the options, else the input's size in target's shape."""
    if x is None and y is None:
        height, width = shape[:2]
        # the same detail at the probe's centre: a square N maps to N x N/2 and back
        if source.aspect == target.aspect:
            x, y = width, height
        elif target.aspect == 2:
            y = max(1, width // 2)
        else:
            x = width
    if x is None:
        x = y * target.aspect
    if y is None:
        if x % target.aspect:
            raise UsageError(f"{named(target)} picture is {target.aspect}:1: -x {x} is odd")
        y = x // target.aspect
    if x != target.aspect * y:
        raise UsageError(f"{named(target)} picture is "
                         f"{'square' if target.aspect == 1 else f'{target.aspect}:1'}: "
                         f"-x {x} -y {y} is not")
    if x * y > MAX_PIXELS:
        raise UsageError(f"-x {x} -y {y} is more than {MAX_PIXELS} pixels")
    return x, y


def output_header(header, option_words: list[str]):
    """The input's header without the lines that described its old layout, plus our line
    (the options only, as Radiance's filters record themselves)."""
    out = header.copy()
    out.lines = [line for line in out.lines
                 if not line.startswith(("VIEW=", "PIXASPECT="))]
    out.orientation = None          # written in the standard order (-Y N +X M)
    out.add_command(["probemap", *option_words])
    return out
