"""pyrad rview: a progressive preview of a scene (in place of Radiance's interactive rview).

Radiance's rview draws a coarse picture at once and refines it while the user looks. pyrad's
rview does the same in passes: each pass renders the view at twice the resolution of the one
before (1/16 of -x/-y first, full size last) and replaces the preview — a PNG file, rewritten
atomically after every pass, and a window where a display exists. After the last pass it
reads commands from standard input as rview does: 'q' or the end of input quits, so
``rview ... < /dev/null`` (or a script without a terminal) renders and returns.
"""

from __future__ import annotations

import sys

import numpy as np

from pyrad.commands._display import Display, parse_stops
from pyrad.image.exposure import auto_exposure
from pyrad.diagnostics import set_warnings_enabled
from pyrad.errors import UsageError
from pyrad.options import expand_option_files, parse_int
from pyrad.render.options_help import (RENDER_NOT_SUPPORTED, RENDER_OPTIONS_HELP,
                                      VIEW_OPTIONS_HELP)
from pyrad.render.option_loop import option_value, read_options
from pyrad.render.rpict_options import RpictOptions, apply_rpict_option, parse_rpict_args
from pyrad.version import __version__

HELP = f"""\
usage: pyrad rview [view, picture and render options] [-pe stops] [-N passes]
                   [--png FILE] [--window|--no-window] [@file] scene.oct

Render a progressive preview of a compiled scene: passes at 1/16, 1/8, ... of the picture size
and finally the full size (-x/-y, default 512x512), each one replacing the preview. The
preview is a PNG (rview.png, or --png FILE) rewritten after every pass, and a window where a
display exists (DISPLAY set and Tk available; never required). After the passes, commands
are read from standard input: 'q' (or the end of input) quits. Ctrl-C stops at once; the
PNG then holds the last finished pass.

{VIEW_OPTIONS_HELP}
picture and preview options:
  -x res, -y res  size of the last pass (default 512 by 512)
  -pa rat      pixel aspect ratio        -ps N     pixel sample spacing
  -pt frac     pixel sample tolerance    -pj frac  pixel sample jitter
  -pm 0, -pd 0 no motion blur, no depth of field    -pRGB  RGB (the only output)
  -pe stops    exposure in f-stops (+1 doubles); default: the first pass's mean brightness
               is exposed to 0.5 (as rview exposes its first picture)
  -N passes    stop after this many passes (pyrad; default: up to the full size)
  --png FILE   the preview file (default rview.png)
  --window     insist on a window (a warning if none can be opened); --no-window: PNG only
  -w[+-]       warnings     @file  read options from file     -version  print the version

{RENDER_OPTIONS_HELP}
Not supported (rejected with a message): -o dev (display devices: the preview is a PNG and/or
a Tk window), -b (black and white), -R rfile (rview command files), -n nproc (processes),
-e efile (error file), -devices, -defaults, -z file, -r file, -ro file, -t sec (rpict's
output options), -S seqstart, -P pfile, -PP pfile, -pm frac, -pd dia (non-zero), -pc xr yr xg
yg xb yb xw yw, -pXYZ,
{RENDER_NOT_SUPPORTED}.

Interactive commands other than 'q' (view, aim, exposure, ...) are reported as unsupported.
"""

FIRST_PASS_DIVISOR = 16
_REJECTED = {"-o": "-o dev (display devices)", "-R": "-R rfile (rview command files)",
             "-b": "-b (black and white display)", "-z": "-z (distance file)",
             "-r": "-r (recovery)", "-ro": "-ro (recovery)", "-e": "-e (error file)",
             "-t": "-t (progress reports)", "-n": "-n nproc (parallel processes)",
             "-devices": "-devices (listing display devices)",
             "-defaults": "-defaults (printing the defaults; see pyrad rpict -defaults)"}


def _parse(argv: list[str]) -> tuple[dict, list[str], str]:
    words = expand_option_files(argv)
    opts = {"exposure": None, "passes": None, "png": "rview.png", "window": None,
            "xres": 512, "yres": 512, "version": False}
    render_words: list[str] = []

    def apply(words: list[str], i: int) -> int:
        used = _apply_rview_option(opts, words, i)
        if not used:
            # everything else is rpict's: let rpict's parser take the option and its values
            used = _rpict_option_length(words, i)
            render_words.extend(words[i:i + used])
        return used

    i = read_options(words, apply, done=lambda: opts["version"])
    if opts["version"]:
        return opts, render_words, ""
    _refuse_unsupported_settings(render_words)
    rest = words[i:]
    if len(rest) != 1:
        raise UsageError("usage: pyrad rview [options] scene.oct (the compiled scene last)")
    return opts, render_words, rest[0]


def _apply_rview_option(opts: dict, words: list[str], i: int) -> int:
    """Apply one of rview's own options (0: not one of them)."""
    word = words[i]
    if word in _REJECTED:
        raise UsageError(f"{_REJECTED[word]} is not supported by pyrad rview")
    if word in ("-pe", "-N", "--png", "-x", "-y"):
        value = option_value(words, i)
        if word == "-pe":
            opts["exposure"] = parse_stops(value, word)
        elif word == "-N":
            opts["passes"] = parse_int(value, word)
            if opts["passes"] < 1:
                raise UsageError("option -N expects at least 1 pass")
        elif word == "--png":
            opts["png"] = value
        else:
            opts["xres" if word == "-x" else "yres"] = parse_int(value, word)
        return 2
    if word in ("--window", "--no-window"):
        opts["window"] = word == "--window"
        return 1
    if word == "-version":
        opts["version"] = True
        return 1
    return 0


def _refuse_unsupported_settings(render_words: list[str]) -> None:
    """rpict's checks (-pm/-pd non-zero, a participating medium, ...) before any work."""
    parse_rpict_args(render_words).check()


def _rpict_option_length(words: list[str], i: int) -> int:
    """How many words rpict's own parser takes for the option at words[i] (errors as rpict)."""
    return apply_rpict_option(RpictOptions(), words, i)


def pass_sizes(xres: int, yres: int, passes: int | None) -> list[tuple[int, int]]:
    """-x/-y of each pass: halving from full size down to 1/16 (at least 8 pixels), coarse first."""
    sizes = []
    divisor = 1
    while divisor <= FIRST_PASS_DIVISOR and min(xres, yres) // divisor >= 8:
        sizes.append((xres // divisor, yres // divisor))
        divisor *= 2
    sizes = sizes[::-1] or [(xres, yres)]
    return sizes[:passes] if passes else sizes


def _upscale(rgb: np.ndarray, height: int, width: int) -> np.ndarray:
    """Nearest-pixel enlargement of a coarse pass to the preview size (blocky, like rview)."""
    rows = np.minimum((np.arange(height) * rgb.shape[0]) // height, rgb.shape[0] - 1)
    cols = np.minimum((np.arange(width) * rgb.shape[1]) // width, rgb.shape[1] - 1)
    return rgb[rows][:, cols]


def main(argv: list[str]) -> int:
    from pyrad.api import load_scene, render_words

    opts, words, scene_path = _parse(argv)
    if opts["version"]:
        print(f"pyrad {__version__}")
        return 0
    scene = load_scene(scene_path)
    display = Display(opts["png"], f"rview {scene_path}", opts["window"])
    sizes = pass_sizes(opts["xres"], opts["yres"], opts["passes"])
    exposure = opts["exposure"]
    try:
        final = None
        for number, (x, y) in enumerate(sizes, 1):
            rgb, _ = render_words(scene, [*words, "-x", str(x), "-y", str(y)])
            if final is None:
                # the full picture's size, from rpict's own fitting of the view's aspect
                final = _full_size(words, opts["xres"], opts["yres"])
            if exposure is None:
                exposure = auto_exposure(rgb)
            display.show(_upscale(rgb, *final), exposure)
            print(f"pyrad rview: pass {number} of {len(sizes)} ({rgb.shape[1]}x{rgb.shape[0]}) "
                  f"-> {display.png_path}", file=sys.stderr, flush=True)
            set_warnings_enabled(False)    # every pass would repeat the first one's warnings
    except KeyboardInterrupt:
        print(f"pyrad rview: interrupted; the preview is in {display.png_path}",
              file=sys.stderr)
        return 0
    finally:
        set_warnings_enabled(True)
    return _command_loop(display)


def _full_size(words: list[str], xres: int, yres: int) -> tuple[int, int]:
    from pyrad.render.view import fit_resolution

    opts = parse_rpict_args([*words, "-x", str(xres), "-y", str(yres)])
    width, height, _ = fit_resolution(opts.view.prepared().aspect, xres, yres,
                                      opts.pixel_aspect)
    return height, width


def _command_loop(display: Display) -> int:
    """rview's command prompt, reduced to 'q': the end of input quits too."""
    interactive = sys.stdin is not None and sys.stdin.isatty()
    while True:
        if interactive:
            print("rview: ", end="", file=sys.stderr, flush=True)
        try:
            line = sys.stdin.readline() if sys.stdin is not None else ""
        except KeyboardInterrupt:
            return 0
        if not line:
            return 0
        command = line.strip()
        if command in ("q", "quit"):
            return 0
        if command:
            print(f"pyrad rview: command '{command.split()[0]}' is not supported (q quits; "
                  f"the preview is {display.png_path})", file=sys.stderr)
        display.poll()
