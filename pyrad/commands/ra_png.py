"""ra_png: convert a Radiance picture to PNG (exposure, sRGB or gamma), or back with -r."""

from __future__ import annotations

from pyrad.commands._ra_ldr import run

HELP = """\
usage: pyrad ra_png [-e exposure|auto][-g gamma][-r] [input [output]]

Convert a Radiance picture to 8-bit PNG (standard input/output when names are missing).
  -e exp    exposure: '+1'/'-2' f-stops (leading sign), 'auto' (the mean brightness to 0.5,
            as ximage -e auto), otherwise a multiplier
  -g gamma  encode with a power 1/gamma instead of the sRGB curve (the default)
  -r        reverse: PNG to a Radiance picture (undoing -e and -g)

Not supported (rejected with a message): none (Radiance 6.0a has no ra_png; the options follow
pyrad's ra_tiff).
"""


def main(argv: list[str]) -> int:
    return run("png", argv)
