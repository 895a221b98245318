"""The record of one scene primitive, as read from a .rad file or made by a generator.

A Radiance primitive is ``modifier type identifier`` followed by three argument lists: strings,
integers and reals (doc/ray.html). pyrad keeps the three lists as read and remembers where the
primitive came from, so every later message can name the file and line.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(slots=True)
class Primitive:
    modifier: str
    type: str
    name: str
    strings: tuple[str, ...] = ()
    ints: tuple[int, ...] = ()
    reals: tuple[float, ...] = ()
    file: str | None = field(default=None, compare=False)
    line: int | None = field(default=None, compare=False)

    def where(self) -> str:
        """'file:line' for messages (or '<generated>' when unknown)."""
        if self.file is None:
            return "<generated>"
        return f"{self.file}:{self.line}" if self.line is not None else self.file
