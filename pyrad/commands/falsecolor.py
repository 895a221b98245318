"""falsecolor: a picture's luminance in false colour with a legend (Radiance's falsecolor).

The arithmetic is pyrad.image.falsecolor's (also pyrad.falsecolor in Python); this module reads
falsecolor's options, the pictures, and writes the result: a Radiance picture on the standard
output (as Radiance's falsecolor), or with pyrad's -o FILE a picture file chosen by its
extension: .png (8-bit sRGB, as ra_png), .exr, else RGBE.
"""

from __future__ import annotations

import sys

import numpy as np

from pyrad.errors import UsageError

HELP = """\
usage: pyrad falsecolor [-i picture][-p background | -ip picture][-s scale][-m mult]
                        [-l label][-n ndivs][-log decades][-cl|-cb|-cp][-e][-pal palette]
                        [-lw width][-lh height][-d digits][-o output]

Show a picture's luminance in false colour with a legend at the left (Radiance's falsecolor).
  -i pict     the picture to map (default: the standard input)
  -p pict     the picture shown where contour lines or bands leave gaps
  -ip pict    both: map pict and show it under the contours (also -pi)
  -s scale    the top of the scale (default 1000)
  -m mult     multiplier from picture values to the unit (default 179: W/sr/m2 to cd/m2)
  -l label    the legend's unit label (default cd/m2)
  -n ndivs    divisions of the legend (default 8)
  -log dec    logarithmic mapping over dec decades below the scale (default 0: linear)
  -cl         contour lines at the divisions
  -cb         contour bands at the divisions
  -cp         posterize: one colour a division
  -e          mark the darkest and brightest pixel with their values
  -pal name   palette: def (default), spec, pm3d, hot, eco
  -lw N -lh N legend width and height (default 100 and 200; 20 and 40 or less: no legend)
  -d N        decimals kept in the legend's numbers (default 3)
The picture's EXPOSURE is divided out, as Radiance's falsecolor does (pcomb's le(1)).

pyrad's own option:
  -o FILE     write FILE instead of the standard output: PNG for .png (8-bit sRGB, as
              ra_png), OpenEXR for .exr, else a Radiance picture

Not supported (rejected with a message): -r expr (a red mapping function in the .cal
language), -g expr (green), -b expr (blue), -pal tbo (Radiance's 256-sample palette),
-palettes (the palette chart), -s auto (a scale from phisto), -spec (deprecated in Radiance
too: -pal spec).

The legend's text is drawn with pyrad's own bitmap font (Radiance's psign uses its vector
font): the strip's colours, size and position are Radiance's, the glyphs are not.
"""

_VALUE_OPTIONS = {"-s", "-m", "-l", "-n", "-log", "-pal", "-lw", "-lh", "-d", "-i", "-p",
                  "-ip", "-pi", "-o"}
_REFUSED = {
    "-r": "-r (a red mapping function in the .cal language)",
    "-g": "-g (a green mapping function in the .cal language)",
    "-b": "-b (a blue mapping function in the .cal language)",
    "-palettes": "-palettes (the palette chart)",
    "-spec": "-spec (deprecated in Radiance: use -pal spec)",
}


def _number(word: str, option: str, kind=float):
    try:
        return kind(word)
    except ValueError:
        raise UsageError(f"{option}: '{word}' is not a{'n integer' if kind is int else ' number'}"
                         ) from None


def parse_args(argv: list[str]):
    """(FalseColorSettings, picture name or None, background name or None, output or None)."""
    from pyrad.image.falsecolor import FalseColorSettings

    s = FalseColorSettings()
    picture = background = output = None
    i = 0
    while i < len(argv):
        word = argv[i]
        if word in _REFUSED:
            raise UsageError(f"{_REFUSED[word]} is not supported by pyrad's falsecolor")
        if word in _VALUE_OPTIONS:
            if i + 1 >= len(argv):
                raise UsageError(f"{word} needs a value")
            value = argv[i + 1]
            i += 2
            if word == "-s":
                if value[:1] in "aA":
                    raise UsageError("-s auto (a scale from phisto) is not supported by pyrad's"
                                     " falsecolor: give the scale as a number")
                s.scale = _number(value, word)
            elif word == "-m":
                s.mult = _number(value, word)
            elif word == "-l":
                s.label = value
            elif word == "-n":
                s.ndivs = _number(value, word, int)
            elif word == "-log":
                s.decades = _number(value, word)
            elif word == "-pal":
                if value == "tbo":
                    raise UsageError("-pal tbo (Radiance's 256-sample palette) is not supported"
                                     " by pyrad's falsecolor")
                s.palette = value
            elif word == "-lw":
                s.legend_width = _number(value, word, int)
            elif word == "-lh":
                s.legend_height = _number(value, word, int)
            elif word == "-d":
                s.digits = _number(value, word, int)
            elif word == "-i":
                picture = value
            elif word == "-p":
                background = value
            elif word in ("-ip", "-pi"):
                picture = background = value
            else:
                output = value
            continue
        if word == "-cl":
            s.contour, s.posterize = "lines", False
        elif word == "-cb":
            s.contour, s.posterize = "bands", False
        elif word == "-cp":
            s.contour, s.posterize = "", True
        elif word == "-e":
            s.extrema = True
        else:
            raise UsageError(f"bad option '{word}' (see -help)")
        i += 1
    if s.digits < 0:
        raise UsageError(f"-d {s.digits}: the number of decimals cannot be negative")
    from pyrad.errors import PyradError

    try:
        s.check()
    except PyradError as exc:
        raise UsageError(str(exc)) from None
    return s, picture, background, output


def main(argv: list[str]) -> int:
    from pyrad.image import read_picture
    from pyrad.image.falsecolor import falsecolor
    from pyrad.image.header import XYZE_FORMAT, Header

    settings, picture, background, output = parse_args(argv)
    rgb, header = read_picture(picture if picture is not None else "-")
    back = None
    if background is not None:
        back = rgb if background == picture else read_picture(background)[0]
    result = falsecolor(rgb, settings, exposure=header.exposure,
                        xyz=header.format == XYZE_FORMAT, background=back)
    out_header = Header()
    out_header.add_command(["falsecolor", *argv])
    write_result(output, result, out_header)
    return 0


def write_result(output: str | None, picture: np.ndarray, header) -> None:
    from pyrad.image import write_picture

    if output is not None and output.lower().endswith(".png"):
        from pyrad.image.ldr import ldr_bytes
        from pyrad.streams import write_bytes

        write_bytes(output, ldr_bytes(picture, "png"))
        return
    write_picture(output if output is not None else sys.stdout.buffer, picture, header)
