"""ra_exr: convert a Radiance picture to OpenEXR, or OpenEXR to a Radiance picture (-r)."""

from __future__ import annotations

from pyrad.errors import UsageError
from pyrad.image import picture_bytes, read_picture_stream, write_bytes
from pyrad.image.exr import exr_bytes, read_exr_bytes
from pyrad.image.header import exposure_multiplier
from pyrad.options import expand_option_files
from pyrad.streams import open_input, read_input_bytes

HELP = """\
usage: pyrad ra_exr [-half][-e exposure] in.hdr out.exr
       pyrad ra_exr -r [-e exposure] in.exr out.hdr

Convert between Radiance pictures and OpenEXR (standard input/output when names are missing).
The Radiance header is kept in the EXR attribute 'radianceHeader' and restored by -r.
  -half     store 16-bit half floats (default: 32-bit floats)
  -e exp    multiply pixels by an exposure: '+1'/'-1' f-stops (leading sign), else a factor
  -r        reverse: OpenEXR to Radiance RGBE

Not supported (rejected with a message): none (Radiance 6.0a has no ra_exr).
"""


def main(argv: list[str]) -> int:
    args = expand_option_files(argv)
    half, reverse, exposure = False, False, 1.0
    i = 0
    while i < len(args) and args[i].startswith("-") and args[i] != "-":
        word = args[i]
        if word == "-half":
            half = True
        elif word == "-r":
            reverse = True
        elif word == "-e":
            if i + 1 >= len(args):
                raise UsageError("option -e needs a value")
            exposure = exposure_multiplier(args[i + 1], "-e")
            i += 1
        else:
            raise UsageError(f"unknown option '{word}' (see -help)")
        i += 1
    files = args[i:]
    if len(files) > 2:
        raise UsageError("usage: ra_exr [-r][-half][-e exp] [input [output]]")
    source = files[0] if files else None
    target = files[1] if len(files) > 1 else None
    name = source or "<stdin>"
    if reverse:
        rgb, header = read_exr_bytes(read_input_bytes(source), name)
    else:
        rgb, header = read_picture_stream(open_input(source), name)
    if exposure != 1.0:
        rgb = rgb * exposure
        header.add_line(f"EXPOSURE={exposure:g}")
    header.add_command(["ra_exr", *args])
    data = picture_bytes(rgb, header) if reverse else exr_bytes(rgb, header, half)
    write_bytes(target, data)
    return 0
