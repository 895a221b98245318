"""genbox: a box with one corner at the origin, optionally bevelled or rounded (src/gen/genbox.c).

Vertices are named by 6-bit codes, as genbox names its surfaces: bit k (k = 0, 1, 2 for x, y, z)
picks the low or high side along that axis, and bit 3+k says the coordinate is pulled in by the
bevel.  Surface names are the box name, '.', and one letter per vertex code (``box.1540``,
``box.dhgc`` ...), so output matches Radiance's name for name.

Rounded edges are cylinders and spheres, except when the box is inverted (-i) or more segments
are asked for (-n): then Radiance tessellates the rounding into polygons (its .OBJ code path,
src/common/objutil.c), which we reproduce: quads around each edge, a recursively subdivided
triangle patch at each corner, written in reverse order of creation and numbered from 1.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.errors import UsageError
from pyrad.options import parse_float, parse_int
from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader

LETTERS = "0123456789._ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
_FTINY = 1e-6

# The faces of each box variant as vertex codes (octal: bevel bits, then side bits).
_MAJOR_FACES = [(1, 5, 4, 0), (4, 6, 2, 0), (2, 3, 1, 0), (3, 2, 6, 7), (5, 1, 3, 7), (6, 4, 5, 7)]
_MINOR_FACES = [(0o51, 0o55, 0o54, 0o50), (0o64, 0o66, 0o62, 0o60), (0o32, 0o33, 0o31, 0o30),
                (0o53, 0o52, 0o56, 0o57), (0o65, 0o61, 0o63, 0o67), (0o36, 0o34, 0o35, 0o37)]
_BEVEL_FACES = [(0o31, 0o51, 0o50, 0o30), (0o60, 0o62, 0o32, 0o30), (0o50, 0o54, 0o64, 0o60),
                (0o34, 0o36, 0o66, 0o64), (0o37, 0o57, 0o56, 0o36), (0o52, 0o62, 0o66, 0o56),
                (0o52, 0o53, 0o33, 0o32), (0o57, 0o67, 0o63, 0o53), (0o61, 0o31, 0o33, 0o63),
                (0o65, 0o67, 0o37, 0o35), (0o55, 0o51, 0o61, 0o65), (0o34, 0o54, 0o55, 0o35)]
_BEVEL_CORNERS = [(0o30, 0o50, 0o60), (0o51, 0o31, 0o61), (0o32, 0o62, 0o52), (0o64, 0o54, 0o34),
                  (0o36, 0o56, 0o66), (0o65, 0o35, 0o55), (0o53, 0o63, 0o33), (0o37, 0o67, 0o57)]
_ROUND_EDGES = [(0o70, 0o71), (0o70, 0o74), (0o70, 0o72), (0o73, 0o71), (0o73, 0o72), (0o73, 0o77),
                (0o75, 0o71), (0o75, 0o74), (0o75, 0o77), (0o76, 0o72), (0o76, 0o74), (0o76, 0o77)]
_ROUND_CORNERS = [0o70, 0o71, 0o72, 0o73, 0o74, 0o75, 0o76, 0o77]


class _Box:
    def __init__(self, size, bevel: float, inward: bool):
        self.size = [float(s) for s in size]
        self.bevel = float(bevel)
        self.rev = 1 if inward else 0

    def vertex(self, code: int) -> list[float]:
        point = []
        for axis in range(3):
            high = ((code >> axis) & 1) ^ self.rev
            if (code >> axis) & 0o10:
                point.append(self.size[axis] - self.bevel if high else self.bevel)
            else:
                point.append(self.size[axis] if high else 0.0)
        return point


def _name(base: str, codes) -> str:
    return base + "." + "".join(LETTERS[c] for c in codes)


def _polygon(material: str, name: str, points) -> Primitive:
    reals = tuple(float(v) for p in points for v in p)
    return Primitive(material, "polygon", name, (), (), reals)


def genbox(material: str, name: str, size, *, inward: bool = False, bevel: float = 0.0,
           rounded: bool = False, segments: int = 1) -> list[Primitive]:
    """The primitives genbox prints for ``genbox material name sx sy sz [options]``.

    ``bevel`` is the bevel depth (-b) or, with ``rounded``, the rounding radius (-r); ``segments``
    is -n.  Raises UsageError for the inputs genbox rejects."""
    if min(size) <= 0.0:
        raise UsageError("genbox: box sizes must be positive")
    if (rounded or bevel != 0.0) and bevel <= 0.0:
        raise UsageError("genbox: the bevel (-b) or radius (-r) must be positive")
    if segments <= 0:
        raise UsageError("genbox: -n needs a positive number of segments")
    box = _Box(size, bevel, inward)
    level = _rounding_level(rounded, inward, segments)
    if level > 1:
        return _tessellated(box, material, name, level)
    prims: list[Primitive] = []
    if bevel > 0.0:
        prims += [_polygon(material, _name(name, f), map(box.vertex, f)) for f in _MINOR_FACES]
    if bevel > 0.0 and not rounded:
        prims += [_polygon(material, _name(name, f), map(box.vertex, f)) for f in _BEVEL_FACES]
        prims += [_polygon(material, _name(name, f), map(box.vertex, f)) for f in _BEVEL_CORNERS]
    if bevel > 0.0 and rounded:
        for a, b in _ROUND_EDGES:
            prims.append(Primitive(material, "cylinder", _name(name, (a, b)), (), (),
                                   (*box.vertex(a), *box.vertex(b), bevel)))
        for c in _ROUND_CORNERS:
            prims.append(Primitive(material, "sphere", _name(name, (c,)), (), (),
                                   (*box.vertex(c), bevel)))
    if bevel == 0.0:
        prims += [_polygon(material, _name(name, f), map(box.vertex, f)) for f in _MAJOR_FACES]
    return prims


def _rounding_level(rounded: bool, inward: bool, segments: int) -> int:
    """genbox's 'rounde': 0 = no rounding, 1 = cylinders and spheres, L > 1 = polygons with
    2**L segments per quarter circle.  Inverted boxes default to 32 segments."""
    if not rounded:
        return 0
    if inward and segments == 1:
        segments = 32
    level, n = 1, segments - 1
    n >>= 1
    while n:
        level += 1
        n >>= 1
    return level


def _tessellated(box: _Box, material: str, name: str, level: int) -> list[Primitive]:
    """Rounded box as polygons, in the order and numbering Radiance's toRadiance() gives."""
    faces: list[np.ndarray] = [np.array([box.vertex(c) for c in f]) for f in _MINOR_FACES]
    for a, b in _ROUND_EDGES:
        faces.extend(_edge_quads(box, a, b, 1 << level))
    for c in _ROUND_CORNERS:
        faces.extend(_corner_triangles(box, c, level))
    faces = [f for f in faces if _face_area(f) > _FTINY * _FTINY]
    faces.reverse()  # Radiance keeps faces on a stack and writes the newest first
    return [_polygon(material, f"{name}.{n}", f) for n, f in enumerate(faces, start=1)]


def _edge_quads(box: _Box, v0: int, v1: int, nseg: int) -> list[np.ndarray]:
    p0, p1 = np.array(box.vertex(v0)), np.array(box.vertex(v1))
    size, r = box.size, box.bevel

    def outward(axis: int) -> float:
        return r * (1.0 - 2.0 * (p1[axis] < 0.5 * size[axis]))

    start, turn = np.zeros(3), np.zeros(3)
    along = (v0 ^ v1) & 0o7
    if along == 1:
        turn[1], start[2] = outward(1), outward(2)
    elif along == 2:
        start[0], turn[2] = outward(0), outward(2)
    else:
        start[1], turn[0] = outward(1), outward(0)
    angles = (0.5 * math.pi / nseg) * np.arange(nseg + 1)
    offsets = np.cos(angles)[:, None] * start + np.sin(angles)[:, None] * turn
    offsets[0] = start  # the first ring sits exactly at the start axis
    ring0, ring1 = p0 + offsets, p1 + offsets
    return [np.array([ring0[i - 1], ring1[i - 1], ring1[i], ring0[i]]) for i in range(1, nseg + 1)]


def _normalize(v: np.ndarray) -> np.ndarray:
    d = float(v @ v)
    if d == 0.0:
        return v
    if 1.0 - _FTINY <= d <= 1.0 + _FTINY:
        return v * (2.0 - (0.5 + 0.5 * d))  # Radiance's first-order shortcut near unit length
    return v * (1.0 / math.sqrt(d))


def _corner_triangles(box: _Box, code: int, depth: int) -> list[np.ndarray]:
    dirs = [np.zeros(3) for _ in range(3)]
    for axis in range(3):
        dirs[axis][axis] = 2 * (((code >> axis) & 1) ^ box.rev) - 1
    if code & 0o7 in (0, 3, 5, 6):  # keep every corner patch facing out
        dirs[0], dirs[1] = dirs[1], dirs[0]
    origin = np.array(box.vertex(code))
    out: list[np.ndarray] = []

    def subdivide(c0, c1, c2, lvl):
        if lvl <= 0:
            out.append(np.array([origin + c0 * box.bevel, origin + c1 * box.bevel,
                                 origin + c2 * box.bevel]))
            return
        m01, m12, m20 = _normalize(c0 + c1), _normalize(c1 + c2), _normalize(c2 + c0)
        subdivide(c0, m01, m20, lvl - 1)
        subdivide(c1, m12, m01, lvl - 1)
        subdivide(c2, m20, m12, lvl - 1)
        subdivide(m01, m12, m20, lvl - 1)

    subdivide(dirs[0], dirs[1], dirs[2], depth)
    return out


def _face_area(points: np.ndarray) -> float:
    edges = points[1:] - points[0]
    total = np.cross(edges[:-1], edges[1:]).sum(axis=0)
    return 0.5 * float(np.sqrt(total @ total))


_USAGE = "usage: genbox material name xsize ysize zsize [-i] [-b bevel | -r radius [-n nsegs]]"


def generate(argv: list[str], input: list[Primitive] | None = None,
             reader: SceneReader | None = None) -> list[Primitive]:
    """The primitives of ``genbox ARGV`` (``argv`` without the program name); genbox reads
    neither input nor files."""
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
