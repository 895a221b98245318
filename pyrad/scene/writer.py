"""Printing primitives as .rad text, in the layout Radiance's generators and xform use.

Reals are printed with 12 significant digits (Radiance prints "%18.12g"), which keeps generator
output diff-comparable with Radiance's while losing nothing a scene can resolve.
"""

from __future__ import annotations

from typing import Iterable, TextIO

from pyrad.scene.primitive import Primitive


def _quote(word: str) -> str:
    if word and not any(c.isspace() or c in "\"'" for c in word):
        return word
    if '"' not in word:
        return f'"{word}"'
    return f"'{word}'"


def format_real(value: float) -> str:
    return f"{value:.12g}"


def format_primitive(prim: Primitive) -> str:
    """One primitive as .rad text (ending in a newline)."""
    if prim.type == "alias":
        target = f" {prim.strings[0]}" if prim.strings else ""
        return f"\n{prim.modifier} alias {prim.name}{target}\n"
    lines = [f"\n{prim.modifier} {prim.type} {prim.name}"]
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
