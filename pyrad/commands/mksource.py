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
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.image import read_picture, write_picture
from pyrad.image.header import Header
from pyrad.options import ArgReader, unknown_option
from pyrad.probes.extract import DEFAULT_MAX_ANGLE, Extraction, extract_sources
from pyrad.scene.reader import Comment, CommandLine, iter_scene_items
from pyrad.scene.writer import format_real

HELP = f"""\
usage: pyrad mksource [-t thresh][-a maxang][-o residual.hdr] environment

Print a scene of distant light sources for the bright, concentrated regions of an
image-based-lighting environment, and the environment without them (a residual picture).
The environment is an angular-map picture (what cal/angmap.cal reads: +z at the centre, +y
up), or a scene file lighting with one (a colorpict with angmap.cal, a glow, a source of 180
degrees or more, as the tutorial's scene_ibl.rad): then the output is that scene with its
environment replaced.
  -t thresh   radiance threshold for sources, in watts/sr/m^2 (default: the top 2 percent
              of the environment's solid angle)
  -a maxang   maximum source diameter in degrees (default {DEFAULT_MAX_ANGLE:g}; at most 180)
  -o file     the residual picture (default: the environment's name with _residual.hdr);
              the printed scene names it, so keep it where the scene is rendered from
Each source is `void light` on a distant `source`: shadow rays sample it, primary and
mirror rays see it, ambient rays do not (so it is not counted twice); every other ray sees
the residual as it saw the original. Sources plus residual hold the environment's energy.

Not supported (rejected with a message): -d nsamps (ray samples of an octree: pyrad reads
every pixel of the environment's picture instead).
"""

PICTURE_SUFFIXES = (".hdr", ".pic", ".rgbe", ".exr")
ENV_NAMES = ("mksource_environment_picture", "mksource_environment_glow",
             "mksource_environment")


def main(argv: list[str]) -> int:
    options, path = parse(argv)
    environment = Path(path)
    if not environment.exists():
        raise PyradError(f"cannot open {path}")
    residual_path = Path(options["o"] or f"{environment.stem}_residual.hdr")
    if environment.suffix.lower() in PICTURE_SUFFIXES:
        scene_text, names, colour, picture_path = None, ENV_NAMES, (1.0, 1.0, 1.0), environment
    else:
        scene_text, names, colour, picture_path = scene_environment(environment)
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


def environment_text(names, colour, residual_path: Path) -> str:
    picture, glow, source = names
    return (_primitive("void", "colorpict", picture,
                       ("red", "green", "blue", str(residual_path), "angmap.cal", "u", "v"))
            + _primitive(picture, "glow", glow, reals=(*colour, 0))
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
    picture_file = path.parent / picture.strings[3]
    starts = sorted(item.line for item in items)
    lines = text.splitlines(keepends=True)
    for prim in (picture, glow, source):
        later = [s for s in starts if s > prim.line]
        end = later[0] - 1 if later else len(lines)
        for i in range(prim.line - 1, end):
            lines[i] = "#mksource# " + lines[i]
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    return ("".join(lines), (picture.name, glow.name, source.name),
            tuple(glow.reals[:3]), picture_file)


def find_environment(prims: dict, source):
    """(colorpict, glow, source) when ``source`` is lit by an angmap.cal picture."""
    if len(source.reals) != 4 or source.reals[3] < 180:
        return None
    glow = prims.get(source.modifier)
    if glow is None or glow.type != "glow" or len(glow.reals) != 4:
        return None
    picture = prims.get(glow.modifier)
    if picture is None or picture.type != "colorpict":
        return None
    s = picture.strings
    if len(s) != 7 or Path(s[4]).name != "angmap.cal" or s[5:] != ("u", "v") or picture.reals:
        raise PyradError(f"{picture.where()}: pyrad mksource reads an environment mapped by "
                         "'angmap.cal u v' with no multipliers")
    if picture.modifier != "void" or glow.reals[3] != 0:
        raise PyradError(f"{glow.where()}: the environment's glow must have radius 0 and its "
                         "picture no modifier")
    return picture, glow, source
