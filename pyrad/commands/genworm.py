"""pyrad genworm: Radiance's genworm (a worm: spheres joined by cones along a curve)."""

from __future__ import annotations

import sys

from pyrad.generators.genworm import generate
from pyrad.scene.writer import write_primitives

HELP = """\
usage: pyrad genworm material name x(t) y(t) z(t) r(t) nseg [-e expr] [-f file]

A worm along the curve (x(t), y(t), z(t)), 0 <= t <= 1, of radius r(t): nseg+1 spheres joined
by cones (cylinders where the radius does not change), as Radiance's genworm makes it.
The functions are .cal expressions of t; nseg is an expression too.
  -e expr    define .cal variables or functions first (any number of -e and -f)
  -f file    load a .cal file first (searched on the RAYPATH)

Not supported (rejected with a message): none (every genworm option is accepted).
"""

def main(argv: list[str]) -> int:
    prims = generate(argv)
    write_primitives(prims, sys.stdout, header=" ".join(["genworm", *argv]))
    return 0
