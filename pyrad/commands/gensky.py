"""pyrad gensky: print a CIE sky as Radiance scene text, like Radiance's gensky."""

from __future__ import annotations

import sys

from pyrad.diagnostics import warn
from pyrad.generators.gensky import (
    compute_sky,
    defaults_text,
    parse_gensky_args,
    strip_program_name,
)
from pyrad.options import expand_option_files
from pyrad.scene.writer import write_primitives

HELP = """\
usage: pyrad gensky month day time [options]
       pyrad gensky -ang altitude azimuth [options]
       pyrad gensky -defaults

Print a CIE standard sky (Radiance's gensky): a 'brightfunc skyfunc' using skybright.cal and,
for sunny and intermediate skies, a sun source. Axes: x east, y north, z up.

time       local standard time, hh:mm or decimal hours; a zone suffix (14:30EST, 9PDT, CET,
           ...) sets the standard meridian; a leading '+' (+14:30) means local solar time
-ang A Z   solar altitude and azimuth in degrees (azimuth west of south) instead of a date

sky type (the last one given wins; default +s):
  +s / -s  CIE clear sky with / without the sun
  +i / -i  CIE intermediate sky with / without a (subdued) sun
  -c       CIE overcast sky
  -u       uniform sky

  -g rfl   ground reflectance (0.2)
  -b brt   zenith radiance, W/sr/m2 (default computed from sun altitude and turbidity)
  -B irr   zenith radiance from the horizontal diffuse irradiance, W/m2
  -r rad   solar radiance, W/sr/m2 (0 removes the sun and its light on the ground)
  -R irr   solar radiance from the horizontal direct irradiance, W/m2
  -t trb   turbidity (2.45)
  -y year  use Michalsky's more accurate solar position for that year (1950-2050)
  -a lat   site latitude, degrees north (37.815)
  -o lon   site longitude, degrees west (122.04)
  -m mer   standard meridian, degrees west (120); a time zone on the time overrides it
  -defaults  print the default option values

Not supported (rejected with a message): none (every gensky option is accepted).
"""


def _command_line(argv: list[str]) -> str:
    """The command line as gensky echoes it: words with spaces are quoted."""
    words = ["gensky", *argv]
    return " ".join(f'"{w}"' if any(c.isspace() for c in w) else w for w in words)


def main(argv: list[str]) -> int:
    argv = strip_program_name(list(argv))
    if expand_option_files(argv) == ["-defaults"]:
        sys.stdout.write(defaults_text())
        return 0
    sky = compute_sky(parse_gensky_args(argv))
    for message in sky.warnings:
        warn(f"gensky: {message}")
    out = sys.stdout
    out.write(f"# {_command_line(argv)}\n")
    for line in sky.comments:
        out.write(f"# {line}\n")
    write_primitives(sky.primitives, out)
    out.flush()
    return 0
