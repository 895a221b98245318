"""mksource: distant light sources for image-based lighting, pulled out of an environment.

Radiance's mksource (src/gen/mksource.c, doc/man/man1/mksource.1) samples an octree's distant
environment with rays and prints distant `illum` sources over it. pyrad's reads the
environment's own picture: an angular map as cal/angmap.cal reads it, given as the picture
itself or as the scene that lights with it (a colorpict with angmap.cal on a glow on a
`source` of 180 degrees or more, as the tutorial's scene_ibl.rad has). The extraction is
pyrad.probes.extract's; this module reads, writes and chooses the primitives.

The output lights the scene as the input did, with the bright regions as sources:
- each region is a `light` on a distant `source` (direction, cone of the region's solid
  angle, its mean radiance). Shadow rays sample it (direct light, sharp shadows and no
  speckle), primary and mirror rays see it as a disc where the region was, and the ambient
  calculation does not see it (Radiance's badcomponent, pyrad/materials/light.py), so it is
  never counted twice;
- the environment is the residual picture (the regions replaced by the sky around them) on
  the same colorpict/glow/source, which every ray but the shadow rays sees, as before.
Both pyrad and Radiance render it: only `colorpict`, `glow`, `light`, `source` and angmap.cal.

A probe sequence (a .seq file, or a scene lighting with a probeseq pattern on angmap.cal) is
done the same way probe by probe, around sources found once (pyrad.probes.extract's
SequenceSources: on the envelope of the probes, so every probe shares their directions): the
residual is a sequence of the probes without them, on the same probeseq/glow/source; each
source is a `light` on a distant `source` whose strength at a point is looked up along the
path by a `probesource` pattern (pyrad/patterns/probesource.py) from a strength file, how
much of the source each probe saw. Only pyrad renders that (probeseq and probesource are
pyrad's own types).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pyrad.errors import PyradError, SceneError, UsageError
from pyrad.image import read_picture, write_picture
from pyrad.image.header import Header
from pyrad.options import ArgReader, unknown_option
from pyrad.probes.extract import (DEFAULT_MAX_ANGLE, Extraction, SequenceSources,
                                  extract_sources, find_sequence_sources, sequence_envelope,
                                  split_probe)
from pyrad.probes.path import REPROJECTION, reprojection_shift
from pyrad.probes.sequence import ProbeSequence, iter_probes, read_sequence, write_strengths
from pyrad.scene.reader import Comment, CommandLine, iter_scene_items
from pyrad.scene.writer import format_real
from pyrad.searchpath import find_file

HELP = f"""\
usage: pyrad mksource [-t thresh][-a maxang][-o residual] environment

Print a scene of distant light sources for the bright, concentrated regions of an
image-based-lighting environment, and the environment without them (a residual picture).
The environment is an angular-map picture (what cal/angmap.cal reads: +z at the centre, +y
up), or a scene file lighting with one (a colorpict with angmap.cal, a glow, a source of 180
degrees or more, as the tutorial's scene_ibl.rad): then the output is that scene with its
environment replaced. It may also be a probe sequence of angular maps (a .seq file, or a
scene lighting with a probeseq pattern on angmap.cal): then the residual is a sequence and
each source's strength along the path is a probesource pattern on its light.
  -t thresh   radiance threshold for sources, in watts/sr/m^2 (default: the top 2 percent
              of the environment's solid angle; of the probes' envelope for a sequence)
  -a maxang   maximum source diameter in degrees (default {DEFAULT_MAX_ANGLE:g}; at most 180)
  -o file     the residual picture (default: the environment's name with _residual.hdr),
              or for a sequence the residual sequence file (default NAME_residual.seq; its
              pictures and the strength files go into the directory NAME_residual/ beside
              it); the printed scene names them, so keep them where it is rendered from
Each source is `void light` on a distant `source`: shadow rays sample it, primary and
mirror rays see it, ambient rays do not (so it is not counted twice); every other ray sees
the residual as it saw the original. Sources plus residual hold the environment's energy
(for a sequence, probe by probe).

Not supported (rejected with a message): -d nsamps (ray samples of an octree: pyrad reads
every pixel of the environment's picture instead).
"""

PICTURE_SUFFIXES = (".hdr", ".pic", ".rgbe", ".exr")
SEQUENCE_SUFFIX = ".seq"
DEFAULT_METHOD = 1          # a bare sequence is lit by probeseq's projection
ENV_NAMES = ("mksource_environment_picture", "mksource_environment_glow",
             "mksource_environment")


def main(argv: list[str]) -> int:
    options, path = parse(argv)
    environment = Path(path)
    if not environment.exists():
        raise PyradError(f"cannot open {path}")
    if environment.suffix.lower() in PICTURE_SUFFIXES:
        scene_text, names, colour, picture_path = None, ENV_NAMES, (1.0, 1.0, 1.0), environment
        kind, method = "colorpict", None
    elif environment.suffix.lower() == SEQUENCE_SUFFIX:
        scene_text, names, colour, picture_path = None, ENV_NAMES, (1.0, 1.0, 1.0), environment
        kind, method = "probeseq", DEFAULT_METHOD
    else:
        scene_text, names, colour, picture_path, kind, method = scene_environment(environment)
    if kind == "probeseq":
        return sequence_main(argv, options, environment, scene_text, names, colour,
                             picture_path, method)
    residual_path = Path(options["o"] or f"{environment.stem}_residual.hdr")
    rgb, header = read_picture(picture_path)
    check_probe(rgb, picture_path)
    result = extract_sources(rgb * np.asarray(colour, np.float32), options["t"], options["a"])
    write_picture(residual_path, result.residual / np.asarray(colour, np.float32),
                  residual_header(header, ["mksource", *argv]))
    out = [f"# pyrad mksource {' '.join(argv)}\n",
           describe(result, residual_path)]
    if scene_text is not None:
        out.append(scene_text)
    out.append(environment_text(names, colour, residual_path))
    out.append(sources_text(result))
    sys.stdout.write("".join(out))
    return 0


def parse(argv: list[str]) -> tuple[dict, str]:
    options = {"t": None, "a": DEFAULT_MAX_ANGLE, "o": None}
    reader = ArgReader(argv)
    while reader.has_more() and reader.peek().startswith("-") and reader.peek() != "-":
        word = reader.next_word()
        if word == "-t":
            value = reader.value_float(word)
            # mksource: a threshold at or below FTINY means "choose one"
            options["t"] = value if value > 1e-6 else None
        elif word == "-a":
            value = reader.value_float(word)
            if value <= 1e-6:
                raise UsageError(f"option -a expects a positive angle, got {value:g}")
            options["a"] = min(value, 180.0)
        elif word == "-o":
            options["o"] = reader.value(word)
        elif word == "-d":
            raise UsageError("option -d is not supported: pyrad mksource reads every pixel "
                             "of the environment's picture rather than ray samples")
        else:
            raise unknown_option(word)
    files = reader.rest()
    if len(files) != 1:
        raise UsageError("usage: pyrad mksource [-t thresh][-a maxang][-o residual.hdr] "
                         "environment (see -help)")
    return options, files[0]


def check_probe(rgb: np.ndarray, path: Path) -> None:
    rows, cols = rgb.shape[:2]
    if rows != cols or rows < 2:
        raise PyradError(f"{path}: an angular map is square, got {cols}x{rows}")
    if not np.isfinite(rgb).all() or (rgb < 0).any():
        raise PyradError(f"{path}: the environment has negative or non-finite pixels")


def residual_header(original: Header, argv: list[str]) -> Header:
    header = Header([line for line in original.lines if not line.startswith("FORMAT=")])
    header.add_command(argv)
    return header


def describe(result: Extraction, residual_path: Path) -> str:
    lines = [f"# {len(result.sources)} source(s) above {result.threshold:.6g} W/sr/m^2; "
             f"the rest of the environment is {residual_path}\n"]
    for k, src in enumerate(result.sources, 1):
        lines.append(f"#   source {k}: {src.pixels} pixels, {src.solid_angle:.4g} sr, "
                     f"irradiance normal to it {float(src.radiance.mean() * src.solid_angle):.6g}"
                     "\n")
    return "".join(lines)


def _primitive(modifier: str, kind: str, name: str, strings=(), reals=()) -> str:
    words = " ".join([str(len(strings)), *strings])
    numbers = " ".join([str(len(reals)), *(format_real(float(v)) for v in reals)])
    return f"\n{modifier} {kind} {name}\n{words}\n0\n{numbers}\n"


def environment_text(names, colour, residual_path: Path, method: int | None = None) -> str:
    """The residual environment: a colorpict, or a probeseq of ``method`` for a sequence."""
    picture, glow, source = names
    strings = ("red", "green", "blue", str(residual_path), "angmap.cal", "u", "v")
    pattern = (_primitive("void", "colorpict", picture, strings) if method is None else
               _primitive("void", "probeseq", picture, strings, reals=(method,)))
    return (pattern + _primitive(picture, "glow", glow, reals=(*colour, 0))
            + _primitive(glow, "source", source, reals=(0, 1, 0, 360)))


def sources_text(result: Extraction) -> str:
    parts = []
    for k, src in enumerate(result.sources, 1):
        parts.append(_primitive("void", "light", f"mksource_light{k}", reals=src.radiance))
        parts.append(_primitive(f"mksource_light{k}", "source", f"mksource_source{k}",
                                reals=(*src.direction, src.angle)))
    return "".join(parts)


# --- a scene's environment ------------------------------------------------------------------
def scene_environment(path: Path):
    """The scene's text with its environment commented out, the environment's three names,
    the glow's colour and the picture's path (relative to the scene's directory)."""
    text = path.read_text(encoding="utf-8", errors="replace")
    items = list(iter_scene_items(text, str(path), comments=True))
    prims = {item.name: item for item in items
             if not isinstance(item, (Comment, CommandLine))}
    found = [find_environment(prims, item) for item in prims.values() if item.type == "source"]
    found = [f for f in found if f is not None]
    if len(found) != 1:
        raise PyradError(f"{path}: expected one environment (a colorpict with angmap.cal on a "
                         f"glow on a source of 180 degrees or more), found {len(found)}")
    picture, glow, source = found[0]
    found_file = find_file(picture.strings[3], relative_to=str(path))
    picture_file = found_file if found_file is not None else path.parent / picture.strings[3]
    starts = sorted(item.line for item in items)
    lines = text.splitlines(keepends=True)
    for prim in (picture, glow, source):
        later = [s for s in starts if s > prim.line]
        end = later[0] - 1 if later else len(lines)
        for i in range(prim.line - 1, end):
            lines[i] = "#mksource# " + lines[i]
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    method = int(picture.reals[0]) if picture.type == "probeseq" else None
    return ("".join(lines), (picture.name, glow.name, source.name),
            tuple(glow.reals[:3]), Path(picture_file), picture.type, method)


def find_environment(prims: dict, source):
    """(colorpict or probeseq, glow, source) when ``source`` is lit by angmap.cal probes."""
    if len(source.reals) != 4 or source.reals[3] < 180:
        return None
    glow = prims.get(source.modifier)
    if glow is None or glow.type != "glow" or len(glow.reals) != 4:
        return None
    picture = prims.get(glow.modifier)
    if picture is None or picture.type not in ("colorpict", "probeseq"):
        return None
    s = picture.strings
    if len(s) != 7 or Path(s[4]).name != "angmap.cal" or s[5:] != ("u", "v"):
        raise PyradError(f"{picture.where()}: pyrad mksource reads an environment mapped by "
                         "'angmap.cal u v' with no transform")
    if picture.type == "colorpict" and picture.reals:
        raise PyradError(f"{picture.where()}: pyrad mksource reads an environment mapped by "
                         "'angmap.cal u v' with no multipliers")
    if picture.type == "probeseq" and (len(picture.reals) != 1
                                       or picture.reals[0] not in (0, 1, 2)):
        raise PyradError(f"{picture.where()}: probeseq takes one real, the method 0, 1 or 2")
    if picture.modifier != "void" or glow.reals[3] != 0:
        raise PyradError(f"{glow.where()}: the environment's glow must have radius 0 and its "
                         "picture no modifier")
    return picture, glow, source


# --- a probe sequence -----------------------------------------------------------------------
def sequence_main(argv, options, environment: Path, scene_text, names, colour,
                  sequence_path: Path, method: int) -> int:
    """mksource for a probe sequence: the residual sequence, the strength files, the scene."""
    sequence = read_sequence(sequence_path)
    if method == REPROJECTION and (sequence.radius is None or sequence.camera is None):
        raise PyradError(f"{sequence.file}: reprojection (probeseq method 2) needs the "
                         "sequence's 'radius' and 'camera'")
    residual_seq = Path(options["o"] or f"{environment.stem}_residual.seq")
    folder = residual_seq.with_suffix("")
    if folder == residual_seq:
        folder = residual_seq.with_name(residual_seq.name + "_probes")
    refuse_overwriting(sequence, residual_seq, folder)
    tint = np.asarray(colour, np.float64)

    def probes():
        for k, rgb, _ in iter_probes(sequence, read_picture):
            if k == 0:
                check_probe(rgb, sequence.pictures[0])
            check_values(rgb, sequence, k)
            yield rgb * tint

    found = find_sequence_sources(sequence_envelope(probes()), options["t"], options["a"])
    if not found.sources:
        raise PyradError(f"{sequence.file}: no concentrated source in any probe (no region "
                         f"above {found.threshold:.6g} W/sr/m^2 holding enough light; -t sets "
                         "the threshold): nothing to pull out, light with the sequence as it is")
    folder.mkdir(parents=True, exist_ok=True)
    energy, pictures = [], []
    for k, rgb, header in iter_probes(sequence, read_picture):
        part, residual = split_probe(rgb * tint, found)
        energy.append(part)
        pictures.append(folder / f"probe_{k:03d}.hdr")
        with np.errstate(divide="ignore", invalid="ignore"):
            plain = np.where(tint > 0, residual / np.where(tint > 0, tint, 1.0), 0.0)
        write_picture(pictures[-1], plain.astype(np.float32),
                      residual_header(header, ["mksource", *argv]))
    result = SequenceSources(found.sources, found.caps, found.threshold, np.array(energy))
    write_residual_sequence(residual_seq, sequence, pictures, argv)
    strength_files = write_strength_files(folder, sequence, result, method, argv)
    out = [f"# pyrad mksource {' '.join(argv)}\n",
           describe_sequence(result, residual_seq, sequence)]
    if scene_text is not None:
        out.append(scene_text)
    out.append(environment_text(names, colour, residual_seq, method))
    out.append(sequence_sources_text(result, strength_files))
    sys.stdout.write("".join(out))
    return 0


def refuse_overwriting(sequence: ProbeSequence, residual_seq: Path, folder: Path) -> None:
    """The residual sequence and its pictures must not replace the input's own files."""
    inputs = {p.resolve() for p in sequence.pictures} | {Path(sequence.file).resolve()}
    outputs = [residual_seq, *(folder / f"probe_{k:03d}.hdr" for k in range(len(sequence)))]
    clash = next((o for o in outputs if o.resolve() in inputs), None)
    if clash is not None:
        raise PyradError(f"-o {residual_seq}: the residual would overwrite {clash}, a file of "
                         f"the sequence {sequence.file}; give -o another name")


def check_values(rgb: np.ndarray, sequence: ProbeSequence, k: int) -> None:
    if (rgb < 0).any():
        raise SceneError(f"probe picture '{sequence.pictures[k]}' has negative pixels",
                         sequence.file, sequence.lines[k])


def write_residual_sequence(path: Path, sequence: ProbeSequence, pictures, argv) -> None:
    lines = [f"# pyrad mksource {' '.join(argv)}: the probes of {sequence.file} without "
             "their sources"]
    if sequence.radius is not None:
        lines.append(f"radius {sequence.radius:.9g}")
    if sequence.camera is not None:
        lines.append("camera " + " ".join(f"{v:.9g}" for v in sequence.camera))
    for position, picture in zip(sequence.positions, pictures):
        name = picture.relative_to(path.parent) if picture.is_relative_to(path.parent) \
            else picture.resolve()
        lines.append(f"{position[0]:.9g} {position[1]:.9g} {position[2]:.9g} {name}")
    path.write_text("\n".join(lines) + "\n")


def strength_positions(sequence: ProbeSequence, direction: np.ndarray,
                       method: int) -> np.ndarray:
    """Where each probe saw the source from: its position, or for mirror-sphere captures
    lit by reprojection (method 2) the position shifted by the sphere's offset for the
    source's direction (pyrad.probes.path.reprojection_shift)."""
    if method != REPROJECTION:
        return sequence.positions
    return sequence.positions + reprojection_shift(direction[None, :], sequence.radius,
                                                   sequence.camera)


def write_strength_files(folder: Path, sequence: ProbeSequence, result: SequenceSources,
                         method: int, argv) -> list[Path]:
    files = []
    strength = result.strength
    for s, light in enumerate(result.lights):
        path = folder / f"source_{s + 1}.txt"
        d = light.direction
        write_strengths(path, strength_positions(sequence, d, method), strength[:, s], [
            f"pyrad mksource {' '.join(argv)}: source {s + 1} (direction {d[0]:.6f} "
            f"{d[1]:.6f} {d[2]:.6f}, {light.solid_angle:.4g} sr) as each probe of "
            f"{sequence.file} saw it,",
            "relative to its light's radiance (the brightest probe's view): x y z r g b"])
        files.append(path)
    return files


def describe_sequence(result: SequenceSources, residual: Path, sequence: ProbeSequence) -> str:
    lines = [f"# {len(result.sources)} source(s) above {result.threshold:.6g} W/sr/m^2 in the "
             f"envelope of {len(sequence)} probes; the rest of each probe is in {residual}\n"]
    strength = result.strength
    for s, light in enumerate(result.lights):
        grey = strength[:, s].mean(axis=1)
        normal = float(light.radiance.mean() * light.solid_angle)
        lines.append(f"#   source {s + 1}: {light.pixels} pixels, {light.solid_angle:.4g} sr, "
                     f"irradiance normal to it {normal:.6g} at most; strength "
                     f"{grey.min():.3g}-{grey.max():.3g}, above half in "
                     f"{int((grey > 0.5).sum())} of {len(grey)} probes\n")
    return "".join(lines)


def sequence_sources_text(result: SequenceSources, strength_files: list[Path]) -> str:
    parts = []
    for k, (light, path) in enumerate(zip(result.lights, strength_files), 1):
        parts.append(_primitive("void", "probesource", f"mksource_strength{k}", (str(path),),
                                reals=light.direction))
        parts.append(_primitive(f"mksource_strength{k}", "light", f"mksource_light{k}",
                                reals=light.radiance))
        parts.append(_primitive(f"mksource_light{k}", "source", f"mksource_source{k}",
                                reals=(*light.direction, light.angle)))
    return "".join(parts)
