"""probeseq: the probe-sequence tools (pyrad's own; no Radiance counterpart): build and check
sequence files, precompute their diffuse data, simplify them. See HELP."""

from __future__ import annotations

import glob
import math
import os
import shlex
from pathlib import Path

import numpy as np

from pyrad.errors import PyradError, SceneError, UsageError
from pyrad.options import expand_option_files, parse_float, parse_int

HELP = """\
usage: pyrad probeseq build -p positions [-radius R] [-camera x y z] -o out.seq picture ...
       pyrad probeseq check file.seq
       pyrad probeseq precompute [-n level] [-o out.npz] file.seq
       pyrad probeseq simplify [-t tolerance] [-floor f] -o out.seq file.seq

Tools for probe sequences, the files the probeseq pattern reads (one probe a line,
'x y z picture', path order; README, "probeseq").

build       write a sequence file from pictures and a positions file (one 'x y z' a line,
            '#' comments; as many positions as pictures), then check it as 'check' does.
            A picture word with * ? [ that names no file is a glob, expanded sorted.
            Picture paths are written relative to the output file's directory.
  -p file       the positions
  -radius R     the capture's mirror-sphere radius (a 'radius' line: reprojection)
  -camera x y z direction from the sphere toward the capturing camera ('camera' line)
  -o file       the sequence file to write
check       read the sequence and every probe picture, as a render would, and print a
            summary: probes, size, path length and spacing. A mistake is one error naming
            the sequence file and its line.
precompute  per probe the 9 spherical-harmonic irradiance coefficients (l <= 2, per RGB
            channel, each pixel weighted by its solid angle in the angular map) and the
            Voronoi down-sampled radiance over an icosphere's directions, written to
            NAME.diffuse.npz beside NAME.seq (format: pyrad/probes/diffuse.py). The probes
            must be angular maps (angmap.cal's). rpict/rtrace --diffuse-preview use it.
  -n level      icosphere subdivisions for the down-sampling: 0 12 directions, 1 42,
                2 162 (default), 3 642
  -o file       write the data there instead
simplify    keep the probes only where the light varies: a probe is removed when the linear
            interpolation of its kept neighbours (at its position, as the renderer
            interpolates) predicts every pixel within the tolerance, in radcompare's
            relative measure (grey value and the largest channel, |a-b| / max(mean, floor));
            prints how many probes remain and the largest error of a removed one.
  -t tolerance  the largest relative difference allowed (default 0.02)
  -floor f      the denominator's floor, in the probes' units (default 0.007)
  -o file       the simplified sequence (keywords kept, pictures not copied)

Not supported (rejected with a message): none (a pyrad command, not a Radiance program).
"""

SUBCOMMANDS = ("build", "check", "precompute", "simplify")


def main(argv: list[str]) -> int:
    args = expand_option_files(argv)
    if not args:
        raise UsageError(f"a subcommand is needed: {', '.join(SUBCOMMANDS)} (see -help)")
    command, rest = args[0], args[1:]
    if command not in SUBCOMMANDS:
        raise UsageError(f"unknown subcommand '{command}' (one of {', '.join(SUBCOMMANDS)}; "
                         "see -help)")
    return {"build": build, "check": check, "precompute": precompute,
            "simplify": simplify}[command](rest)


# ----- options --------------------------------------------------------------------------------

def _options(words: list[str], spec: dict[str, int]) -> tuple[dict[str, list[str]], list[str]]:
    """Options (name -> its values) and the remaining words; an option takes spec[name]
    values; options end at the first word not starting with '-'."""
    found: dict[str, list[str]] = {}
    i = 0
    while i < len(words) and words[i].startswith("-") and words[i] != "-":
        name = words[i]
        if name not in spec:
            raise UsageError(f"unknown option '{name}' (see -help)")
        count = spec[name]
        if i + count >= len(words):
            raise UsageError(f"option {name} needs {count} value{'s' if count > 1 else ''}")
        found[name] = words[i + 1:i + 1 + count]
        i += 1 + count
    return found, words[i:]


def _one_file(files: list[str], what: str) -> str:
    if len(files) != 1:
        raise UsageError(f"{what} takes one sequence file, got {len(files)} (see -help)")
    return files[0]


def _required(options: dict, name: str, what: str) -> str:
    if name not in options:
        raise UsageError(f"{what} needs {name} (see -help)")
    return options[name][0]


# ----- build and check ------------------------------------------------------------------------

def build(words: list[str]) -> int:
    options, pictures = _options(words, {"-p": 1, "-radius": 1, "-camera": 3, "-o": 1})
    positions_file = _required(options, "-p", "build")
    output = Path(_required(options, "-o", "build"))
    pictures = _expand(pictures)
    if not pictures:
        raise UsageError("build needs the probe pictures (see -help)")
    positions, lines = read_positions(positions_file)
    if len(positions) != len(pictures):
        raise SceneError(f"{len(positions)} positions for {len(pictures)} pictures",
                         positions_file, lines[len(pictures)] if len(positions) >
                         len(pictures) else None)
    text = ["# made by pyrad probeseq build from " + positions_file]
    if "-radius" in options:
        text.append(f"radius {parse_float(options['-radius'][0], '-radius')!r}")
    if "-camera" in options:
        text.append("camera " + " ".join(repr(parse_float(w, "-camera"))
                                         for w in options["-camera"]))
    text += [probe_line(p, Path(picture), output.parent) for p, picture in
             zip(positions, pictures)]
    output.write_text("\n".join(text) + "\n")
    print(summary(*load(output)))
    return 0


def _expand(words: list[str]) -> list[str]:
    out = []
    for word in words:
        if any(c in word for c in "*?[") and not os.path.exists(word):
            matches = sorted(glob.glob(word))
            if not matches:
                raise PyradError(f"no picture matches '{word}'")
            out += matches
        else:
            out.append(word)
    return out


def read_positions(path: str) -> tuple[list[list[float]], list[int]]:
    """'x y z' a line ('#' comments), with their line numbers; mistakes name file:line."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(f"cannot read positions: {getattr(err, 'strerror', err)}",
                         path) from None
    positions, lines = [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        try:
            values = [float(w) for w in words]
        except ValueError:
            values = []
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise SceneError(f"expected a position 'x y z' of finite numbers, got "
                             f"{' '.join(words)!r}", path, number)
        positions.append(values)
        lines.append(number)
    return positions, lines


def probe_line(position, picture: Path, directory: Path) -> str:
    """A sequence line; the position written exactly (repr round-trips a float64)."""
    relative = os.path.relpath(picture, directory if str(directory) else ".")
    return " ".join(repr(float(v)) for v in position) + " " + shlex.quote(relative)


def load(path):
    """The sequence and its probes, read and checked as a render reads them."""
    from pyrad.image import read_picture
    from pyrad.probes.sequence import ProbeStack, read_sequence
    sequence = read_sequence(path)
    return sequence, ProbeStack.load(sequence, read_picture)


def summary(sequence, stack) -> str:
    n, rows, columns = stack.pixels.shape[:3]
    steps = np.linalg.norm(np.diff(sequence.positions, axis=0), axis=1)
    extras = "".join(f", {name} {value}" for name, value in
                     (("radius", sequence.radius), ("camera", sequence.camera))
                     if value is not None)
    return (f"{sequence.file}: {n} probes of {columns}x{rows} ({stack.pixels.dtype.name}, "
            f"{stack.pixels.nbytes / 2 ** 20:.1f} MiB), path length {steps.sum():.6g}, "
            f"spacing {steps.min():.6g} to {steps.max():.6g}{extras}")


def check(words: list[str]) -> int:
    _, files = _options(words, {})
    print(summary(*load(_one_file(files, "check"))))
    return 0


# ----- precompute -----------------------------------------------------------------------------

def precompute(words: list[str]) -> int:
    from pyrad.probes.diffuse import DiffuseData, data_path
    options, files = _options(words, {"-n": 1, "-o": 1})
    path = _one_file(files, "precompute")
    level = parse_int(options.get("-n", ["2"])[0], "-n")
    if not 0 <= level <= 5:
        raise UsageError(f"-n {level}: the icosphere level must be 0 to 5")
    sequence, stack = load(path)
    data = DiffuseData.compute(sequence, stack, level)
    target = options["-o"][0] if "-o" in options else data_path(path)
    data.save(target)
    print(f"{target}: {len(data.sh)} probes, 9 spherical-harmonic coefficients x 3 channels "
          f"and {len(data.directions)} down-sampled directions each")
    return 0


# ----- simplify -------------------------------------------------------------------------------

def simplify(words: list[str]) -> int:
    from pyrad.probes import simplify as simplifying
    options, files = _options(words, {"-t": 1, "-floor": 1, "-o": 1})
    path = _one_file(files, "simplify")
    output = Path(_required(options, "-o", "simplify"))
    tolerance = parse_float(options.get("-t", ["0.02"])[0], "-t")
    floor = parse_float(options.get("-floor", [str(simplifying.FLOOR)])[0], "-floor")
    if not tolerance >= 0 or not floor > 0:
        raise UsageError("-t must be at least 0 and -floor above 0")
    sequence, stack = load(path)
    result = simplifying.simplify(stack.pixels, sequence.positions, tolerance, floor)
    write_simplified(output, sequence, result, tolerance)
    worst = result.worst
    removed = len(sequence) - len(result.kept)
    where = (f" (the probe of line {sequence.lines[worst]} of {sequence.file})"
             if removed else "")
    print(f"{output}: {len(result.kept)} of {len(sequence)} probes kept; largest error of a "
          f"removed probe {result.error[worst]:.4g}{where}, tolerance {tolerance:g}")
    return 0


def write_simplified(output: Path, sequence, result, tolerance: float) -> None:
    text = [f"# simplified by pyrad probeseq simplify -t {tolerance:g} from {sequence.file}: "
            f"{len(result.kept)} of {len(sequence)} probes, largest error "
            f"{result.error.max():.4g}"]
    if sequence.radius is not None:
        text.append(f"radius {sequence.radius!r}")
    if sequence.camera is not None:
        text.append("camera " + " ".join(repr(float(v)) for v in sequence.camera))
    text += [probe_line(sequence.positions[k], sequence.pictures[k], output.parent)
             for k in result.kept]
    output.write_text("\n".join(text) + "\n")
