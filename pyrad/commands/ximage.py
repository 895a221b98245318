"""pyrad ximage: show Radiance pictures (Radiance's ximage), as a window or as a PNG.

Where a display exists each picture opens in a window (close it to go on); where none does,
each picture is written as a PNG (its name with .png, in the current directory) and ximage
says where. -e sets the exposure in f-stops as Radiance's ximage does.
"""

from __future__ import annotations

from pathlib import Path

from pyrad.commands._display import Display, parse_stops
from pyrad.image.exposure import auto_exposure
from pyrad.errors import UsageError
from pyrad.image import read_picture
from pyrad.options import expand_option_files, parse_float

HELP = """\
usage: pyrad ximage [-e stops|auto] [-g gamma] [--png FILE] [--window|--no-window] picture ...

Show Radiance pictures: in a window where a display exists (DISPLAY set and Tk available),
and always as a PNG file, NAME.png in the current directory for picture NAME.hdr (or --png
FILE for a single picture). Without a display the PNG is the result, and its name is printed.

  -e stops    exposure compensation in f-stops (+2 is 4 times brighter); 'auto' exposes the
              mean brightness to 0.5 (pyrad scales the picture; Radiance's ximage also
              compresses its range as pcond does)
  -g gamma    display gamma (default: the sRGB curve)
  --png FILE  name of the PNG (one picture only)
  --window    insist on a window (a warning if none can be opened); --no-window: PNG only

Not supported (rejected with a message): =geometry (window geometry), -di display (X display),
-c ncolors (colour table size), -d (no dithering), -b (greyscale), -m (monochrome), -f (server
pixmap), -s (one picture at a time), -ospec (what the 't' command prints), -t intvl (mouse
tracking interval), -e human (human visibility exposure).

The interactive commands are not available.
"""

_REJECTED = {"-di": "choosing an X display", "-c": "a colour table size",
             "-d": "turning dithering off", "-b": "black and white display",
             "-m": "monochrome display", "-f": "a server-side pixmap",
             "-k": "keeping the colour map", "-s": "showing pictures one at a time",
             "-o": "what the 't' command prints", "-t": "a mouse tracking interval"}


def _parse(argv: list[str]) -> dict:
    words = expand_option_files(argv)
    opts = {"exposure": "0", "gamma": None, "png": None, "window": None, "pictures": []}
    i = 0
    while i < len(words):
        word = words[i]
        if word.startswith("="):
            raise UsageError(f"{word}: window geometry is not supported by pyrad ximage")
        if not word.startswith("-") or word == "-":
            opts["pictures"].append(word)
            i += 1
            continue
        if word in ("-e", "-g", "--png"):
            if i + 1 >= len(words):
                raise UsageError(f"option {word} needs a value")
            value = words[i + 1]
            if word == "-e":
                if value == "human":
                    raise UsageError("-e human (pcond's human visibility) is not supported")
                opts["exposure"] = value
            elif word == "-g":
                opts["gamma"] = parse_float(value, word)
                if opts["gamma"] <= 0:
                    raise UsageError("option -g expects a positive gamma")
            else:
                opts["png"] = value
            i += 2
        elif word in ("--window", "--no-window"):
            opts["window"] = word == "--window"
            i += 1
        elif word in _REJECTED:
            raise UsageError(f"{word} ({_REJECTED[word]}) is not supported by pyrad ximage")
        elif word.startswith("-o"):
            raise UsageError(f"{word} (what the 't' command prints) is not supported by "
                             "pyrad ximage")
        else:
            raise UsageError(f"unknown option '{word}' (pyrad ximage -help lists them)")
    if not opts["pictures"]:
        raise UsageError("usage: pyrad ximage [options] picture ...")
    if opts["png"] is not None and len(opts["pictures"]) > 1:
        raise UsageError("--png names one PNG: give one picture")
    return opts


def png_name(picture: str) -> str:
    return Path(picture).stem + ".png" if picture != "-" else "stdin.png"


def main(argv: list[str]) -> int:
    opts = _parse(argv)
    for picture in opts["pictures"]:
        rgb, _ = read_picture(picture if picture != "-" else None)
        if opts["exposure"] == "auto":
            exposure = auto_exposure(rgb)
        else:
            exposure = parse_stops(opts["exposure"], "-e")
        display = Display(opts["png"] or png_name(picture), f"ximage {picture}",
                          opts["window"], opts["gamma"])
        display.show(rgb, exposure)
        print(f"pyrad ximage: {picture} -> {display.png_path}"
              + (" (and a window: close it to continue)" if display.has_window else ""))
        display.wait_closed()
    return 0
