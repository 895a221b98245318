"""Parse .rad text into comparable records, independently of pyrad's own scene reader.

A deliberately small tokenizer (shell-like words, '#' comments to end of line, '!' command lines
kept as records of their own) so tests can compare pyrad's output with Radiance's number by
number.  Use ``parse_rad(text)`` and ``assert_same_primitives(actual, expected)``.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass


@dataclass
class RadRecord:
    modifier: str
    type: str
    name: str
    strings: list[str]
    ints: list[int]
    reals: list[float]


def _words(text: str) -> list[str]:
    lexer = shlex.shlex(text, posix=True)
    lexer.whitespace_split = True
    lexer.commenters = ""
    return list(lexer)


def parse_rad(text: str | bytes) -> list[RadRecord | str]:
    """Records for each primitive; command lines ('!...') become plain strings."""
    if isinstance(text, bytes):
        text = text.decode()
    body, commands = [], []
    for line in text.splitlines():
        stripped = line.lstrip()
        if stripped.startswith("#"):
            continue
        if stripped.startswith("!"):
            body.append(f"\x00CMD{len(commands)}")
            commands.append(stripped)
            continue
        body.append(line)
    words = _words("\n".join(body))
    records: list[RadRecord | str] = []
    i = 0
    while i < len(words):
        if words[i].startswith("\x00CMD"):
            records.append(commands[int(words[i][4:])])
            i += 1
            continue
        mod, typ, name = words[i:i + 3]
        i += 3
        if typ == "alias":
            records.append(RadRecord(mod, typ, name, [words[i]], [], []))
            i += 1
            continue
        lists = []
        for kind in (str, int, float):
            n = int(words[i])
            lists.append([kind(w) for w in words[i + 1:i + 1 + n]])
            i += 1 + n
        records.append(RadRecord(mod, typ, name, *lists))
    return records


def close(a: float, b: float, rel: float = 1e-9, abs_tol: float = 1e-9) -> bool:
    """Equal to ``rel`` relative, with an absolute floor for values that should be zero
    (cos 90 degrees is 6e-17 in one program and 0 in another)."""
    return math.isfinite(a) and math.isfinite(b) and (
        abs(a - b) <= rel * max(abs(a), abs(b)) + abs_tol)


def assert_same_primitives(actual, expected, rel: float = 1e-9, abs_tol: float = 1e-9) -> None:
    """Names, modifiers, types, strings and ints exactly; reals to ``rel``."""
    if isinstance(actual, (str, bytes)):
        actual = parse_rad(actual)
    if isinstance(expected, (str, bytes)):
        expected = parse_rad(expected)
    assert len(actual) == len(expected), f"{len(actual)} records, expected {len(expected)}"
    for n, (a, e) in enumerate(zip(actual, expected)):
        if isinstance(e, str) or isinstance(a, str):
            assert a == e, f"record {n}: {a!r} != {e!r}"
            continue
        where = f"record {n} ({e.modifier} {e.type} {e.name})"
        assert (a.modifier, a.type, a.name) == (e.modifier, e.type, e.name), \
            f"{where}: got {a.modifier} {a.type} {a.name}"
        assert a.strings == e.strings, f"{where}: strings {a.strings} != {e.strings}"
        assert a.ints == e.ints, f"{where}: ints {a.ints} != {e.ints}"
        assert len(a.reals) == len(e.reals), f"{where}: {len(a.reals)} reals != {len(e.reals)}"
        for k, (x, y) in enumerate(zip(a.reals, e.reals)):
            assert close(x, y, rel, abs_tol), f"{where}: real {k}: {x!r} != {y!r}"
