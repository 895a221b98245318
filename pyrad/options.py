"""Radiance's command-line conventions, shared by every command.

Radiance programs read their options by hand, one letter at a time; pyrad's commands do the
same with these helpers so the syntax is exactly Radiance's:

* ``@file`` anywhere in the arguments is replaced by the words in that file (quotes group words),
  as Radiance's expandarg() does; nested ``@`` files are expanded too.
* numeric values are checked, and a bad one is a UsageError naming the option;
* booleans follow Radiance's check_bool: ``-bv`` toggles, ``-bv+``/``-bvy``/``-bv1`` set,
  ``-bv-``/``-bvn``/``-bv0`` clear; a leading ``+`` (``+s``) sets and ``-`` clears where a
  program uses that form (gensky, pfilt).
"""

from __future__ import annotations

import shlex
from pathlib import Path

from pyrad.errors import UsageError

_MAX_OPTION_FILE_DEPTH = 16


def expand_option_files(argv: list[str], depth: int = 0) -> list[str]:
    """Replace each ``@file`` word with the words the file holds."""
    if depth > _MAX_OPTION_FILE_DEPTH:
        raise UsageError("@file options nest too deeply (a file includes itself?)")
    words: list[str] = []
    for word in argv:
        if word.startswith("@") and len(word) > 1:
            path = Path(word[1:])
            try:
                text = path.read_text()
            except OSError as exc:
                raise UsageError(f"cannot read option file '{path}': {exc.strerror}") from None
            try:
                inner = shlex.split(text, comments=True)
            except ValueError as exc:
                raise UsageError(f"option file '{path}': {exc}") from None
            words.extend(expand_option_files(inner, depth + 1))
        else:
            words.append(word)
    return words


def parse_float(text: str, option: str) -> float:
    """A real number for ``option``; anything else is a usage error naming the option."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise UsageError(f"option {option} expects a number, got '{text}'") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise UsageError(f"option {option} expects a finite number, got '{text}'")
    return value


def parse_int(text: str, option: str) -> int:
    """An integer for ``option``; anything else is a usage error naming the option."""
    try:
        return int(text)
    except (TypeError, ValueError):
        raise UsageError(f"option {option} expects an integer, got '{text}'") from None


def check_bool(word: str, prefix_len: int, current: bool) -> bool:
    """Radiance's check_bool: the character after the option name decides the new value."""
    rest = word[prefix_len:]
    if rest == "":
        return not current
    if rest in ("+", "y", "Y", "t", "T", "1"):
        return True
    if rest in ("-", "n", "N", "f", "F", "0"):
        return False
    raise UsageError(f"bad boolean option '{word}'")


class ArgReader:
    """Walks a command's arguments the way Radiance's main() loops do.

    ``reader.next_word()`` returns the next word; ``value_float(option)`` etc. take the value of
    the option just read and fail with a message naming it when it is missing or malformed.
    """

    def __init__(self, argv: list[str]):
        self.words = expand_option_files(list(argv))
        self.pos = 0

    def has_more(self) -> bool:
        return self.pos < len(self.words)

    def peek(self) -> str | None:
        return self.words[self.pos] if self.pos < len(self.words) else None

    def next_word(self) -> str:
        if self.pos >= len(self.words):
            raise UsageError("missing argument")
        word = self.words[self.pos]
        self.pos += 1
        return word

    def value(self, option: str) -> str:
        if self.pos >= len(self.words):
            raise UsageError(f"option {option} needs a value")
        word = self.words[self.pos]
        self.pos += 1
        return word

    def value_float(self, option: str) -> float:
        return parse_float(self.value(option), option)

    def value_int(self, option: str) -> int:
        return parse_int(self.value(option), option)

    def values_float(self, option: str, count: int) -> list[float]:
        if self.pos + count > len(self.words):
            raise UsageError(f"option {option} needs {count} values")
        return [self.value_float(option) for _ in range(count)]

    def rest(self) -> list[str]:
        words = self.words[self.pos:]
        self.pos = len(self.words)
        return words


def unknown_option(word: str) -> UsageError:
    """The error every command raises for an option it does not know."""
    return UsageError(f"unknown option '{word}' (see -help)")
