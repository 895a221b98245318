"""`pyrad <command> ...`: one console script whose subcommands are Radiance's programs.

Each command lives in pyrad/commands/<name>.py and provides ``HELP`` (its option summary, shown by
``-help``/``--help``) and ``main(argv) -> int``. Commands raise PyradError for anything the user
did wrong; this module turns that into ``pyrad CMD: error: ...`` on stderr and exit status 1
(2 for usage errors), so no user ever sees a traceback for bad input.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import sys

from pyrad.errors import PyradError, printable

# name -> one-line summary; the module is pyrad.commands.<name>.
COMMANDS: dict[str, str] = {
    "oconv": "compile scene files into a scene pyrad renders quickly",
    "rpict": "render a picture of a scene",
    "rtrace": "trace rays given on standard input",
    "pfilt": "filter, scale and expose a picture",
    "getinfo": "print a picture's header, or add lines to it",
    "pflip": "flip a picture horizontally or vertically",
    "pvalue": "convert a picture to or from pixel values",
    "ra_png": "convert a picture to PNG (exposure, sRGB or gamma)",
    "ra_tiff": "convert a picture to TIFF (exposure, sRGB or gamma)",
    "ra_exr": "convert between Radiance pictures and OpenEXR",
    "genbox": "generate a box (optionally rounded or bevelled)",
    "genworm": "generate a worm: a tube along a parametric curve",
    "xform": "transform, rename and array scene primitives",
    "gensky": "generate a CIE sky description",
    "rview": "progressive preview of a scene (a PNG refreshed pass by pass; a window if any)",
    "probemap": "redraw a light probe: mirror ball, angular map, latitude-longitude",
    "ximage": "show a picture (a window where there is a display, else a PNG)",
    "demo": "first run: a sunset light probe and the tutorial's IBL scene (README)",
    "shims": "write 'rpict', 'oconv', ... scripts into a directory (opt-in, for PATH)",
    "probeseq": "probe sequences: build, check, precompute diffuse data, simplify",
    "mksource": "distant light sources pulled out of a light probe, and the rest of it",
    "radcompare": "compare two Radiance files (pictures, text, data) within limits",
    "falsecolor": "false-colour luminance map of a picture, with a legend",
}


def _module_name(command: str) -> str:
    return f"pyrad.commands.{command}"


def available_commands() -> list[str]:
    """Registered commands whose module is present in this installation."""
    return [c for c in COMMANDS if importlib.util.find_spec(_module_name(c)) is not None]


def _print_overview() -> None:
    print("usage: pyrad COMMAND [options] [files]\n       pyrad --version\n")
    print("Radiance's programs, with Radiance's own options. 'pyrad COMMAND -help' lists a")
    print("command's options.\n\ncommands:")
    for name in available_commands():
        print(f"  {name:<10} {COMMANDS[name]}")


def run_command(command: str, argv: list[str]) -> int:
    """Run one command as the console script would, returning its exit status."""
    if command not in available_commands():
        print(f"pyrad: unknown command '{command}' (pyrad --help lists them)", file=sys.stderr)
        return 2
    module = importlib.import_module(_module_name(command))
    try:
        if any(word in ("-help", "--help") for word in argv):
            print(module.HELP.rstrip())
            sys.stdout.flush()
            return 0
        with _quiet_floating_point():
            status = int(module.main(argv) or 0)
        sys.stdout.flush()      # inside the guard: a closed pipe shows here, not at exit
        return status
    except PyradError as exc:
        # names from the input are escaped: one line, and no terminal escape sequences
        print(f"pyrad {command}: error: {printable(str(exc))}", file=sys.stderr)
        return exc.exit_status
    except MemoryError:
        print(f"pyrad {command}: error: out of memory", file=sys.stderr)
        return 1
    except RecursionError:
        # a last resort: the readers and the .cal compiler name their own limits first
        print(f"pyrad {command}: error: input nested too deeply (recursion limit)",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"pyrad {command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): not an error worth a message.
        _silence_stdout()
        return 1


def _quiet_floating_point():
    """Overflow and invalid operations are handled where values are used (patterns fall back,
    pictures are clamped), so numpy's own RuntimeWarnings would only be noise on stderr.
    The warnings filter covers worker threads too (numpy's errstate is per thread), and the
    numpy a command imports only inside ``main``. numpy is not imported here: a command that
    does not need it (getinfo) starts without it."""
    import warnings

    warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"numpy(\.|$)")
    warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"pyrad(\.|$)")
    numpy = sys.modules.get("numpy")
    return numpy.errstate(all="ignore") if numpy is not None else contextlib.nullcontext()


def _silence_stdout() -> None:
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("--version", "-version"):
        from pyrad.version import __version__

        print(f"pyrad {__version__}")
        return 0
    if not args or args[0] in ("-h", "-help", "--help"):
        try:
            _print_overview()
            sys.stdout.flush()
        except BrokenPipeError:
            _silence_stdout()
        return 0 if args else 2
    status = run_command(args[0], args[1:])
    if argv is None:
        sys.exit(status)
    return status


if __name__ == "__main__":
    main()
