"""Where pyrad looks for scene, .cal and picture files named without a directory.

Radiance searches RAYPATH (default ".:/usr/local/lib/ray"). pyrad searches, in order: the current
directory, the directories in the RAYPATH environment variable (':'-separated), then its own
scenes/ and cal/ directories (at the top of a checkout, or inside an installed package).
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent
_CHECKOUT_DIR = _PACKAGE_DIR.parent


def builtin_directories() -> list[Path]:
    """pyrad's own cal/ and scenes/ directories that exist on this installation."""
    found = []
    for name in ("cal", "scenes"):
        for base in (_CHECKOUT_DIR, _PACKAGE_DIR / "_data"):
            candidate = base / name
            if candidate.is_dir():
                found.append(candidate)
                break
    return found


def search_directories() -> list[Path]:
    """The full search path: '.', then RAYPATH, then pyrad's own directories."""
    dirs = [Path(".")]
    for entry in os.environ.get("RAYPATH", "").split(os.pathsep):
        if entry and Path(entry) not in dirs:
            dirs.append(Path(entry))
    dirs.extend(d for d in builtin_directories() if d not in dirs)
    return dirs


def find_file(name: str | os.PathLike, relative_to: str | os.PathLike | None = None) -> Path | None:
    """Locate ``name``: absolute or explicitly relative ('./x', '../x') paths are taken as given;
    otherwise try the current directory (Radiance's first choice), the directory of ``relative_to``
    (the file that names it, so a scene directory renders from anywhere), then the rest of the
    search path. Returns None when nothing is found."""
    path = Path(name)
    if path.is_absolute() or str(name).startswith(("./", "../")):
        return path if path.exists() else None
    directories = search_directories()
    if relative_to is not None:
        directories.insert(1, Path(relative_to).parent)
    candidates = [d / path for d in directories]
    for candidate in candidates:
        if candidate.exists():
            return candidate
    return None
