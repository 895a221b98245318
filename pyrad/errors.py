"""Exceptions that carry a user-facing message.

Every failure a user can cause (bad option, bad file, bad scene) is raised as a PyradError;
the command line prints it as ``pyrad CMD: error: MESSAGE`` and exits 1 (2 for usage errors),
never with a traceback.
"""

from __future__ import annotations


class PyradError(Exception):
    """An error caused by the user's input, reported as one line."""

    exit_status = 1


class UsageError(PyradError):
    """Wrong command-line usage: unknown option, missing or bad option value."""

    exit_status = 2


class SceneError(PyradError):
    """An error in a scene (.rad) or function (.cal) file, located by file and line."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None):
        self.file = file
        self.line = line
        self.bare_message = message
        super().__init__(format_location(file, line) + message)


def format_location(file: str | None, line: int | None) -> str:
    """'file:line: ' prefix for messages, as compilers and Radiance print it."""
    if file is None:
        return ""
    if line is None:
        return f"{file}: "
    return f"{file}:{line}: "


# C0 and C1 controls, DEL, and the Unicode line and paragraph separators: characters that move
# a terminal's cursor, start escape sequences or end a line where a reader does not expect one.
_CONTROL = "".join(chr(c) for c in [*range(0x20), *range(0x7F, 0xA0), 0x2028, 0x2029])
_CONTROL_TABLE = {ord(c): c.encode("unicode_escape").decode("ascii") for c in _CONTROL}


def has_control_character(text: str) -> bool:
    """True when ``text`` holds a character that printable() would escape."""
    return not text.isprintable() and any(c in _CONTROL for c in text)


def printable(text: str) -> str:
    """``text`` with control characters written as Python escapes (``\\n``, ``\\x1b``), so a
    name from the input can neither spread a message over lines nor drive the terminal."""
    return text.translate(_CONTROL_TABLE)
