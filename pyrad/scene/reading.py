"""The scene reader as the code it runs sees it: read .rad text, read a .rad file.

Reading a scene runs its ``!`` lines (inline.py), and those read scenes in turn: xform reads the
files it transforms, and another program's output is .rad text. Rather than import the reader
that imports them, they are handed its two entry points, so every import points one way:
reader -> inline -> generators.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from pyrad.scene.primitive import Primitive


@dataclass(frozen=True)
class SceneReader:
    """pyrad.scene.reader's READER: ``read_text(text, filename, *, allow_commands, comments)``
    and ``read_file(path, *, allow_commands, comments)``, each returning primitives with
    commands expanded (and with ``comments``, the files' Comment items in place)."""

    read_text: Callable[..., list[Primitive]]
    read_file: Callable[..., list[Primitive]]
