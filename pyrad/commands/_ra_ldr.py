"""Shared body of ra_png and ra_tiff: Radiance picture <-> 8/16-bit picture."""

from __future__ import annotations

from pyrad.errors import UsageError
from pyrad.image import Header, read_picture_stream, write_bytes, picture_bytes
from pyrad.image.exposure import AUTO, exposure_factor
from pyrad.image.header import exposure_multiplier
from pyrad.image.ldr import ldr_bytes, read_ldr
from pyrad.options import expand_option_files, parse_float
from pyrad.streams import open_input, read_input_bytes


# Radiance ra_tiff options for TIFF variants pyrad does not write or read.
_TIFF_ONLY = {"-z": "LZW compression", "-L": "SGILOG compression",
              "-l": "SGILOG24 compression", "-f": "32-bit float output",
              "-w": "16-bit output", "-b": "8-bit greyscale output",
              "-x": "XYZE output from -r"}


def run(kind: str, argv: list[str]) -> int:
    args = expand_option_files(argv)
    exposure, gamma, reverse, bits = 1.0, None, False, 8
    i = 0
    while i < len(args) and args[i].startswith("-") and args[i] != "-":
        word = args[i]
        if word == "-e":
            if i + 1 >= len(args):
                raise UsageError("option -e needs a value")
            exposure = (AUTO if args[i + 1].strip().lower() == AUTO
                        else exposure_multiplier(args[i + 1], "-e"))
            i += 2
        elif word == "-g":
            if i + 1 >= len(args):
                raise UsageError("option -g needs a value")
            gamma = parse_float(args[i + 1], "-g")
            if gamma <= 0:
                raise UsageError("option -g expects a positive gamma")
            i += 2
        elif word == "-r":
            reverse = True
            i += 1
        elif kind == "tiff" and word in _TIFF_ONLY:
            raise UsageError(f"option {word} ({_TIFF_ONLY[word]}) is not supported by "
                             "pyrad ra_tiff")
        else:
            raise UsageError(f"unknown option '{word}' (see -help)")
    files = args[i:]
    if len(files) > 2:
        raise UsageError(f"usage: ra_{kind} [options] [input [output]]")
    source = files[0] if files else None
    target = files[1] if len(files) > 1 else None
    if reverse:
        if exposure == AUTO:
            raise UsageError("option -e auto measures the picture it exposes: give -r an "
                             "exposure (+N/-N f-stops or a multiplier)")
        rgb = read_ldr(read_input_bytes(source), source or "<stdin>", exposure, gamma)
        header = Header()
        header.add_command([f"ra_{kind}", *args[:i], *files])
        write_bytes(target, picture_bytes(rgb, header))
        return 0
    stream = open_input(source)
    rgb, _ = read_picture_stream(stream, source or "<stdin>")
    write_bytes(target, ldr_bytes(rgb, kind, exposure_factor(exposure, rgb, "-e"), gamma,
                                  bits))
    return 0
