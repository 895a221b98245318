"""A probe sequence file: light probes captured at positions along a path.

    # a yard, probes every 20 cm along the walk
    radius 0.04                 # optional: the mirror sphere's radius in the capture
    camera 0 0 1                # optional: from the sphere toward the capturing camera
    0.0 1.2 0.0   probe_000.hdr
    0.2 1.2 0.0   probe_001.hdr
    ...

One probe a line, ``x y z picture``, in path order (the path is the polyline through the
positions: unevenly spaced and bent paths are fine); ``#`` starts a comment; picture paths are
relative to the sequence file. Keyword lines set properties of the capture: ``radius R`` and
``camera x y z`` are what mirror-sphere reprojection needs (pyrad.probes.path). Every probe
must have the same size. A mistake is one SceneError naming the sequence file and its line.

The probes are decoded once into one array (N, rows, columns, 3), rows from the bottom as
colorpict keeps a picture, in float32, or in half floats when float32 would exceed
HALF_ABOVE bytes (500 probes of 512x512: 786 MiB instead of 1.5 GiB).

A strength file (``read_strengths``, what the probesource pattern reads and pyrad mksource
writes for a probe sequence) is the same kind of path with a colour instead of a picture:

    # the sun seen from each probe, relative to its light's radiance
    -2.0 0.0 0.7   1.0 1.0 1.0
    -1.95 0.0 0.7  0.02 0.02 0.02

one point a line, ``x y z r g b``, in path order, at least two, no two neighbours at the same
place; the values finite and not negative.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pyrad.errors import PyradError, SceneError

HALF_ABOVE = 1 << 30
KEYWORDS = {"radius": 1, "camera": 3}


@dataclass
class ProbeSequence:
    """What a sequence file says: positions (N,3) in path order, their pictures, the lines
    they came from, and the capture's keywords."""

    file: str
    positions: np.ndarray
    pictures: list[Path]
    lines: list[int]
    radius: float | None = None
    camera: np.ndarray | None = None
    keyword_lines: dict[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.positions)

    def error(self, message: str, probe: int | None = None) -> SceneError:
        line = self.lines[probe] if probe is not None else None
        return SceneError(message, self.file, line)


def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(f"cannot read {what}: {getattr(err, 'strerror', err)}",
                         str(path)) from None


def read_sequence(path: str | Path) -> ProbeSequence:
    """Read and check a sequence file (not its pictures: see ProbeStack.load)."""
    path = Path(path)
    text = _read_text(path, "probe sequence")
    sequence = ProbeSequence(str(path), np.zeros((0, 3)), [], [])
    positions = []
    for number, raw in enumerate(text.splitlines(), start=1):
        words = _words(raw, sequence.file, number)
        if not words:
            continue
        if words[0] in KEYWORDS:
            _keyword(sequence, words, number)
            continue
        positions.append(_probe_line(words, sequence.file, number))
        sequence.pictures.append(path.parent / words[3])
        sequence.lines.append(number)
    sequence.positions = np.array(positions, np.float64).reshape(-1, 3)
    _check_path(sequence)
    return sequence


def _words(raw: str, file: str, number: int) -> list[str]:
    text = raw.split("#", 1)[0]
    try:
        return shlex.split(text)
    except ValueError as err:
        raise SceneError(f"malformed line ({err})", file, number) from None


def _numbers(words: list[str], file: str, number: int, what: str) -> list[float]:
    try:
        values = [float(w) for w in words]
    except ValueError:
        raise SceneError(f"expected {what}, got {' '.join(words)!r}", file, number) from None
    if not all(math.isfinite(v) for v in values):
        raise SceneError(f"{what} must be finite numbers, got {' '.join(words)!r}", file,
                         number)
    return values


def _keyword(sequence: ProbeSequence, words: list[str], number: int) -> None:
    name, count = words[0], KEYWORDS[words[0]]
    if len(words) != count + 1:
        raise SceneError(f"'{name}' takes {count} number{'s' if count > 1 else ''}, got "
                         f"{len(words) - 1}", sequence.file, number)
    if name in sequence.keyword_lines:
        raise SceneError(f"'{name}' given twice (first on line "
                         f"{sequence.keyword_lines[name]})", sequence.file, number)
    sequence.keyword_lines[name] = number
    values = _numbers(words[1:], sequence.file, number, f"the numbers of '{name}'")
    if name == "radius":
        if values[0] <= 0:
            raise SceneError(f"radius must be positive, got {values[0]:g}", sequence.file,
                             number)
        sequence.radius = values[0]
    else:
        axis = np.array(values)
        length = float(np.linalg.norm(axis))
        if length == 0:
            raise SceneError("camera direction must not be zero", sequence.file, number)
        sequence.camera = axis / length


def _probe_line(words: list[str], file: str, number: int) -> list[float]:
    if len(words) != 4:
        raise SceneError(f"expected 'x y z picture' or a keyword ({', '.join(KEYWORDS)}), "
                         f"got {len(words)} words", file, number)
    return _numbers(words[:3], file, number, "a position x y z")


def _check_path(sequence, too_few: str = "a probe sequence needs at least 2 probes",
                what: str = "probe") -> None:
    if len(sequence) < 2:
        raise SceneError(f"{too_few}, found {len(sequence)}", sequence.file)
    steps = np.linalg.norm(np.diff(sequence.positions, axis=0), axis=1)
    for k in np.flatnonzero(steps == 0).tolist():
        raise sequence.error(f"{what} at the same position as the one before it (line "
                             f"{sequence.lines[k]})", k + 1)


@dataclass
class ProbeStack:
    """The sequence's probes in one array: (N, rows, columns, 3), rows from the bottom of each
    picture; ``height`` and ``width`` are the extents of v and u, as for colorpict."""

    pixels: np.ndarray
    height: float
    width: float

    @classmethod
    def load(cls, sequence: ProbeSequence, read_picture) -> "ProbeStack":
        """Decode every probe (``read_picture(path) -> (rgb, header)``), one at a time."""
        stack, shape, aspect = None, None, None
        for k, rgb, header in iter_probes(sequence, read_picture):
            if stack is None:
                shape, aspect = rgb.shape, header.pixaspect
                dtype = np.float16 if _bytes(len(sequence), shape, 4) > HALF_ABOVE else np.float32
                stack = np.empty((len(sequence), *shape), dtype)
            stack[k] = rgb[::-1]
        rows, columns = shape[:2]
        if columns <= rows * aspect:
            height, width = aspect * rows / columns, 1.0
        else:
            height, width = 1.0, columns / rows / aspect
        return cls(stack, height, width)


def iter_probes(sequence: ProbeSequence, read_picture):
    """(index, rgb (rows, columns, 3) top row first, header) of each probe in path order, read
    one at a time and checked as a render reads them: a missing or bad picture, or one of
    another size than the first, is an error naming the sequence file and the probe's line."""
    shape = None
    for k, picture in enumerate(sequence.pictures):
        rgb, header = _read_probe(sequence, k, picture, read_picture)
        if shape is None:
            shape = rgb.shape
        elif rgb.shape != shape:
            raise sequence.error(f"probe {picture.name} is {rgb.shape[1]}x{rgb.shape[0]}, "
                                 f"the first is {shape[1]}x{shape[0]}: every probe of a "
                                 "sequence must have the same size", k)
        yield k, rgb, header


def _bytes(count: int, shape: tuple, itemsize: int) -> int:
    return count * int(np.prod(shape)) * itemsize


def _read_probe(sequence: ProbeSequence, k: int, picture: Path, read_picture):
    if not picture.is_file():
        raise sequence.error(f"cannot find probe picture '{picture}'", k)
    try:
        rgb, header = read_picture(picture)
    except (PyradError, OSError) as err:
        raise sequence.error(f"bad probe picture '{picture}': {err}", k) from None
    if rgb.shape[0] < 2 or rgb.shape[1] < 2:
        raise sequence.error(f"probe picture '{picture}' is smaller than 2x2 pixels", k)
    if not np.isfinite(rgb).all():
        raise sequence.error(f"probe picture '{picture}' holds values that are not finite", k)
    return rgb, header


@dataclass
class PathStrengths:
    """A strength file: positions (N,3) in path order, an RGB value (N,3) at each, and the
    lines they came from."""

    file: str
    positions: np.ndarray
    values: np.ndarray
    lines: list[int]

    def __len__(self) -> int:
        return len(self.positions)

    def error(self, message: str, point: int | None = None) -> SceneError:
        return SceneError(message, self.file, self.lines[point] if point is not None else None)


def read_strengths(path: str | Path) -> PathStrengths:
    """Read and check a strength file (``x y z r g b`` a line)."""
    path = Path(path)
    text = _read_text(path, "strength file")
    rows, lines = [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        words = _words(raw, str(path), number)
        if not words:
            continue
        if len(words) != 6:
            raise SceneError(f"expected 'x y z r g b', got {len(words)} words", str(path),
                             number)
        values = _numbers(words, str(path), number, "six numbers x y z r g b")
        if min(values[3:]) < 0:
            raise SceneError(f"the strength must not be negative, got "
                             f"{' '.join(words[3:])}", str(path), number)
        rows.append(values)
        lines.append(number)
    table = np.array(rows, np.float64).reshape(-1, 6)
    strengths = PathStrengths(str(path), table[:, :3].copy(), table[:, 3:].copy(), lines)
    _check_path(strengths, "a strength file needs at least 2 points", "point")
    return strengths


def write_strengths(path: str | Path, positions: np.ndarray, values: np.ndarray,
                    comments: list[str] = ()) -> Path:
    """A strength file that read_strengths reads back."""
    path = Path(path)
    lines = [f"# {line}" for line in comments]
    lines += [f"{x:.6f} {y:.6f} {z:.6f}  {r:.6g} {g:.6g} {b:.6g}"
              for (x, y, z), (r, g, b) in zip(np.asarray(positions, np.float64),
                                             np.asarray(values, np.float64))]
    path.write_text("\n".join(lines) + "\n")
    return path
