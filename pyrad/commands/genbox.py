"""pyrad genbox: Radiance's genbox (a box, optionally bevelled or rounded)."""

from __future__ import annotations

import sys

from pyrad.errors import UsageError
from pyrad.generators.genbox import genbox
from pyrad.options import parse_float, parse_int
from pyrad.scene.primitive import Primitive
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

_USAGE = "usage: genbox material name xsize ysize zsize [-i] [-b bevel | -r radius [-n nsegs]]"


def generate(argv: list[str], input: list[Primitive] | None = None) -> list[Primitive]:
    """The primitives of ``genbox ARGV`` (``argv`` without the program name)."""
    if len(argv) < 5:
        raise UsageError(_USAGE)
    material, name = argv[0], argv[1]
    size = [parse_float(w, label) for w, label in zip(argv[2:5], ("xsize", "ysize", "zsize"))]
    if min(size) <= 0.0:
        raise UsageError("genbox: xsize, ysize and zsize must be positive")
    inward = smooth = rounded = False
    bevel, segments = 0.0, 1
    words = argv[5:]
    i = 0
    while i < len(words):
        word = words[i]
        if len(word) < 2 or word[0] != "-":
            raise UsageError(f"genbox: unexpected argument '{word}'\n{_USAGE}")
        letter = word[1]  # genbox looks only at the letter after '-'
        if letter == "i":
            inward = True
        elif letter == "s":
            smooth = True
        elif letter in ("r", "b"):
            rounded = rounded or letter == "r"
            if i + 1 >= len(words):
                raise UsageError(f"option {word} needs a value")
            i += 1
            bevel = parse_float(words[i], word)
            if bevel <= 0.0:
                raise UsageError(f"genbox: {word} needs a positive value, got '{words[i]}'")
        elif letter == "n":
            if i + 1 >= len(words):
                raise UsageError(f"option {word} needs a value")
            i += 1
            segments = parse_int(words[i], word)
            if segments <= 0:
                raise UsageError(f"genbox: -n needs a positive count, got '{words[i]}'")
        elif letter == "o":
            raise UsageError("genbox: -o (Wavefront .OBJ output) is not supported by pyrad")
        else:
            raise UsageError(f"genbox: unknown option '{word}'\n{_USAGE}")
        i += 1
    prims = genbox(material, name, size, inward=inward, bevel=bevel, rounded=rounded,
                   segments=segments)
    if smooth and rounded and (inward or segments > 2):
        # Only the polygonal rounding uses -s (Radiance writes texfunc-smoothed triangles).
        raise UsageError("genbox: -s (smoothed polygonal rounding) is not supported by pyrad")
    return prims


def main(argv: list[str]) -> int:
    prims = generate(argv)
    write_primitives(prims, sys.stdout, header=" ".join(["genbox", *argv]))
    return 0
