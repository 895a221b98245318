"""Radiance's -u+ renders kept in the repository, so statistical tests are deterministic.

Radiance seeds -u+ from the clock, so a test that compares one pyrad render with Radiance's
spread over fresh -u+ renders draws a new reference set on every run, and a ratio limit that
Radiance's own renders exceed now and then (a render with a bright ambient patch) fails a
share of runs by chance. The renders here are Radiance 6's own output (independent truth), made
once by the tests themselves with PYRAD_FREEZE_RADIANCE=1 set:

    PYRAD_FREEZE_RADIANCE=1 python -m pytest -m conformance tests/test_ambient_conformance.py

Each file is named by the hash of everything its picture depends on (the scene's digest and
the full command line), so a changed scene, view or setting finds no frozen render and
Radiance renders afresh, as before. Only -u+ renders are frozen: -u- renders are
deterministic and always come from the oracle itself. MANIFEST.txt lists each file's key.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

DIRECTORY = Path(__file__).parent / "radiance_frozen"


def _name(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()[:20] + ".hdr"


def frozen(key: str) -> bytes | None:
    """The frozen render for this key, if one was kept."""
    path = DIRECTORY / _name(key)
    return path.read_bytes() if path.exists() else None


def freeze(key: str, picture: bytes) -> None:
    """Keep a fresh -u+ render when the user asked for it (PYRAD_FREEZE_RADIANCE=1)."""
    if os.environ.get("PYRAD_FREEZE_RADIANCE") != "1":
        return
    DIRECTORY.mkdir(exist_ok=True)
    name = _name(key)
    (DIRECTORY / name).write_bytes(picture)
    with open(DIRECTORY / "MANIFEST.txt", "a", encoding="utf-8") as manifest:
        manifest.write(f"{name} {key}\n")


def seeded_render(key: str, render) -> bytes:
    """A -u+ render: the frozen one for `key`, else `render()` (frozen if asked)."""
    picture = frozen(key)
    if picture is None:
        picture = render()
        freeze(key, picture)
    return picture
