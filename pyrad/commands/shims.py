"""pyrad shims DIR: write one small script per pyrad command (rpict, oconv, pfilt, ...) into DIR.

With DIR put on PATH, Radiance command lines and shell scripts run pyrad unchanged
(``rpict -vf camera.vp scene.oct > render.hdr``). It is opt-in on purpose: nothing is put on
PATH by installing pyrad, so a real Radiance installation is never shadowed by accident. Each
script runs this installation's Python (an absolute path), so it works without activating the
virtual environment. Existing files that are not pyrad shims are never overwritten.
"""

from __future__ import annotations

import os
import shlex
import shutil
import sys
from pathlib import Path

from pyrad.errors import PyradError, UsageError

HELP = """\
usage: pyrad shims [--force] [--list] DIR

Write a script named after each pyrad command (oconv, rpict, rtrace, pfilt, rview, ximage,
gensky, genbox, genworm, xform, getinfo, pflip, pvalue, ra_png, ra_tiff, ra_exr, mksource,
radcompare, falsecolor) into DIR,
each running 'pyrad COMMAND "$@"' with this installation's Python. Then

    export PATH="DIR:$PATH"

makes Radiance command lines run pyrad. Opt-in: installing pyrad puts none of these names on
PATH. A file in DIR that is not a pyrad shim is left alone (an error names it) unless --force.
pyrad's own commands that are not Radiance programs (demo, shims, probemap, probeseq) get no
shim.

  --force   replace files of those names that are not pyrad shims
  --list    print the names that would be written, and exit

Not supported (rejected with a message): none (a pyrad command, not a Radiance program).
"""

MARKER = "# pyrad shim"
NOT_RADIANCE = {"demo", "shims", "probemap", "probeseq"}


def shim_names() -> list[str]:
    from pyrad.cli import available_commands

    return [name for name in available_commands() if name not in NOT_RADIANCE]


def shim_text(command: str) -> str:
    python = shlex.quote(sys.executable)
    return (f"#!/bin/sh\n{MARKER}: Radiance's '{command}' run by pyrad "
            f"(written by 'pyrad shims')\nexec {python} -m pyrad {command} \"$@\"\n")


def _is_shim(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return MARKER.encode() in f.read(512)
    except OSError:
        return False


def write_shims(directory: Path, force: bool = False) -> list[Path]:
    """Write every shim into ``directory`` (created if needed); returns their paths."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PyradError(f"cannot create directory '{directory}': {exc.strerror}") from None
    names = shim_names()
    blocking = [n for n in names if (directory / n).exists() and not _is_shim(directory / n)]
    if blocking and not force:
        raise PyradError(f"{directory} already has files that are not pyrad shims: "
                         f"{', '.join(blocking)} (use --force to replace them)")
    written = []
    for name in names:
        target = directory / name
        tmp = directory / f".{name}.pyrad-shim"
        tmp.write_text(shim_text(name))
        tmp.chmod(0o755)
        os.replace(tmp, target)
        written.append(target)
    return written


def main(argv: list[str]) -> int:
    force = listing = False
    rest = []
    for word in argv:
        if word == "--force":
            force = True
        elif word == "--list":
            listing = True
        elif word.startswith("-"):
            raise UsageError(f"unknown option '{word}' (pyrad shims --help lists them)")
        else:
            rest.append(word)
    if listing:
        print("\n".join(shim_names()))
        return 0
    if len(rest) != 1:
        raise UsageError("usage: pyrad shims [--force] DIR")
    directory = Path(rest[0])
    written = write_shims(directory, force)
    print(f"pyrad shims: wrote {len(written)} scripts into {directory}: "
          + " ".join(p.name for p in written))
    absolute = shlex.quote(str(directory.resolve()))
    shadowed = [n for n in ("rpict", "oconv") if _other_on_path(n, directory)]
    print(f'To use them: export PATH={absolute}:"$PATH"')
    if shadowed:
        print("Note: a Radiance installation is on PATH (" + ", ".join(
            str(shutil.which(n)) for n in shadowed) + "); with DIR first, pyrad runs instead.")
    return 0


def _other_on_path(name: str, directory: Path) -> bool:
    found = shutil.which(name)
    return found is not None and Path(found).resolve().parent != directory.resolve()
