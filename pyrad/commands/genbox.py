"""pyrad genbox: Radiance's genbox (a box, optionally bevelled or rounded)."""

from __future__ import annotations

import sys

from pyrad.generators.genbox import generate
from pyrad.scene.writer import write_primitives

HELP = """\
usage: pyrad genbox material name xsize ysize zsize [-i] [-b bevel | -r radius [-n nsegs]]

A box from the origin to (xsize, ysize, zsize), as Radiance's genbox makes it.
  -i         inward-facing surfaces
  -b bevel   bevel the edges by this depth
  -r radius  round edges and corners (cylinders and spheres; polygons with -i or -n)
  -n nsegs   segments per rounded edge (forces polygonal rounding when > 2)
  -s         smoothing: accepted where it has no effect (no polygonal rounding), as in genbox

Not supported (rejected with a message): -s (smoothed normals with polygonal rounding),
-o (Wavefront .OBJ output).
"""

def main(argv: list[str]) -> int:
    prims = generate(argv)
    write_primitives(prims, sys.stdout, header=" ".join(["genbox", *argv]))
    return 0
