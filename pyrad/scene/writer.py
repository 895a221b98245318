"""Printing primitives as .rad text, in the layout Radiance's generators and xform use.

Reals are printed with 12 significant digits (Radiance prints "%18.12g"), which keeps generator
output diff-comparable with Radiance's while losing nothing a scene can resolve.
"""

from __future__ import annotations

from typing import Iterable, TextIO

from pyrad.scene.primitive import Primitive


def _quote(word: str) -> str:
    """A word as Radiance's fputword() writes it: quoted when it holds white space, or a quote
    character after its first and before its last one (then in the other kind of quote).
    An empty word is written "" so it reads back (fputword would write nothing)."""
    if not word:
        return '""'
    spaced = False
    quote = ""
    for i, c in enumerate(word):
        if c.isspace():
            spaced = True
        elif 0 < i < len(word) - 1 and c in "\"'":
            quote = "'" if c == '"' else '"'
    if spaced or quote:
        quote = quote or '"'
        return f"{quote}{word}{quote}"
    return word


def format_real(value: float) -> str:
    return f"{value:.12g}"


def format_primitive(prim: Primitive) -> str:
    """One primitive as .rad text (ending in a newline)."""
    head = f"\n{_quote(prim.modifier)} {prim.type} {_quote(prim.name)}"
    if prim.type == "alias":
        target = f" {_quote(prim.strings[0])}" if prim.strings else ""
        return f"{head}{target}\n"
    lines = [head]
    lines.append(" ".join([str(len(prim.strings)), *map(_quote, prim.strings)]))
    lines.append(" ".join([str(len(prim.ints)), *map(str, prim.ints)]))
    reals = [format_real(v) for v in prim.reals]
    if len(reals) > 4 and len(reals) % 3 == 0:
        # Vertex lists read best one point per line, as genbox and genworm print them.
        rows = [" ".join(reals[i:i + 3]) for i in range(0, len(reals), 3)]
        lines.append(str(len(reals)) + "\n\t" + "\n\t".join(rows))
    else:
        lines.append(" ".join([str(len(reals)), *reals]))
    return "\n".join(lines) + "\n"


def write_primitives(primitives: Iterable[Primitive], stream: TextIO,
                     header: str | None = None) -> None:
    """Write primitives as .rad text, after an optional '# command line' comment."""
    if header:
        stream.write(f"# {header}\n")
    for prim in primitives:
        stream.write(format_primitive(prim))
