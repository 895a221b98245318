"""ra_tiff: convert a Radiance picture to TIFF (exposure, sRGB or gamma), or back with -r."""

from __future__ import annotations

from pyrad.commands._ra_ldr import run

HELP = """\
usage: pyrad ra_tiff [-e exposure|auto][-g gamma][-r] [input [output]]

Convert a Radiance picture to 8-bit TIFF (standard input/output when names are missing).
  -e exp    exposure: '+1'/'-2' f-stops (leading sign), 'auto' (the mean brightness to 0.5,
            as ximage -e auto), otherwise a multiplier
  -g gamma  encode with a power 1/gamma instead of the sRGB curve (the default)
  -r        reverse: TIFF to a Radiance picture (undoing -e and -g)
Unlike Radiance's ra_tiff, an unsigned -e is a multiplier (Radiance reads f-stops) and the
default encoding is sRGB (Radiance: gamma 2.2).

Not supported (rejected with a message): -z (LZW compression), -L (SGILOG), -l (SGILOG24),
-f (32-bit floats), -w (16-bit words), -b (8-bit greyscale), -x (XYZE output with -r).
"""


def main(argv: list[str]) -> int:
    return run("tiff", argv)
