"""Reading .rad scene text into Primitive records, as Radiance's readobj() does.

The lexical forms come from rad.lark (compiled by lark, then used here as plain regular
expressions; rad_terminals.py keeps lark's result, so reading needs no lark). The primitives themselves are count-driven (``5 .7 .1 .1 .06 .1``), so a hand loop
groups words by their counts. Measured on a 100,000-polygon scene (20 MB, 1.8 M words): lark's
lexer alone takes 4.6 s and its LALR parser 16 s; this scanner reads the whole scene in 0.8 s,
because the usual header (``mod type id 0 0 n``) and each run of ``n`` numbers are matched by one
regular expression each and converted in C, falling back to word-by-word reading for quoted
words, string arguments and to explain errors.

Semantics follow Radiance (src/common/readobj.c, readfargs.c, fgetword.c, words.c):

* white space is ASCII white space; a word starting with ``"`` or ``'`` runs to the matching
  quote (newlines included), any other word to the next white space;
* ``#`` starts a comment, and ``!`` a command line, only where a primitive could start; inside a
  primitive they are ordinary characters of a word;
* a command line continues over newlines escaped with ``\\``;
* ``modifier alias identifier reference`` has no argument lists (the reference is kept as the
  one string argument, which is how pyrad.scene.writer prints it back);
* any type word is accepted here; oconv checks types (pyrad/scene/types.py).
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterable, Iterator

from pyrad.errors import SceneError
from pyrad.scene import rad_terminals
from pyrad.scene.include import allowing_commands, commands_allowed, reading_file
from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader
from pyrad.scene.typography import normalize_typography

# rad.lark's terminals as lark compiles them (kept in rad_terminals.py: no lark at start-up)
_T = rad_terminals.terminals()
_SPACE = "[ \t\n\r\f\v]"
_END = "(?=[ \t\n\r\f\v]|\\Z)"          # a word ends at white space or the end of the text

_SKIP_SPACE = re.compile(f"{_SPACE}*")
_COMMAND = re.compile(_T["COMMAND"])
_WORD = re.compile(f"{_SPACE}*(?P<token>\"(?P<dq>[^\"]*)\"|'(?P<sq>[^']*)'"
                   f"|(?P<open>[\"'])|(?P<word>{_T['WORD']}))")
_IS_INT = re.compile(f"(?:{_T['INTEGER']})\\Z")
_IS_REAL = re.compile(f"(?:{_T['REAL']})\\Z")

# The usual primitive: three unquoted words, no strings, no integers, then the real count.
_PLAIN = "[^ \t\n\r\f\v\"'][^ \t\n\r\f\v]*"
_PLAIN_HEADER = re.compile(f"({_PLAIN}){_SPACE}+({_PLAIN}){_SPACE}+({_PLAIN}){_SPACE}+"
                           f"0{_SPACE}+0{_SPACE}+([0-9]+){_END}")

# Beyond this many arguments the one-regex fast path is not compiled (the loop still works).
_FAST_PATH_LIMIT = 100_000


@lru_cache(maxsize=512)
def _run_of(count: int, kind: str) -> re.Pattern:
    """A pattern matching exactly ``count`` unquoted numbers of ``kind`` in a row."""
    number = _T["INTEGER"] if kind == "int" else _T["REAL"]
    return re.compile(f"(?:{_SPACE}*(?:{number}){_END}){{{count}}}")


class _Scanner:
    """Position in one scene text, with line numbers computed as the position moves on."""

    def __init__(self, text: str, filename: str):
        self.text = text
        self.filename = filename
        self.pos = 0
        self._line_pos = 0
        self._line = 1

    def line_at(self, pos: int) -> int:
        if pos >= self._line_pos:
            self._line += self.text.count("\n", self._line_pos, pos)
        else:
            self._line = self.text.count("\n", 0, pos) + 1
        self._line_pos = pos
        return self._line

    def error(self, message: str, pos: int) -> SceneError:
        return SceneError(message, self.filename, self.line_at(pos))

    def skip_space(self) -> int:
        self.pos = _SKIP_SPACE.match(self.text, self.pos).end()
        return self.pos

    def word(self, what: str, owner: str | None = None) -> tuple[str, bool, int]:
        """The next word (quotes removed), whether it was quoted, and where it starts."""
        m = _WORD.match(self.text, self.pos)
        if m is None:
            where = f" of {owner}" if owner else ""
            raise self.error(f"unexpected end of file: expected {what}{where}", len(self.text))
        self.pos = m.end()
        start = m.start("token")
        if m.group("open") is not None:
            raise self.error(f"unterminated quote {m.group('open')} in {what}"
                             + (f" of {owner}" if owner else "")
                             + " (the closing quote is missing)", start)
        if m.group("word") is not None:
            return m.group("word"), False, start
        text = m.group("dq") if m.group("dq") is not None else m.group("sq")
        return text, True, start


def _describe(prim_type: str, name: str) -> str:
    return f"{prim_type} '{name}'"


def _read_count(sc: _Scanner, kind: str, owner: str) -> int:
    word, _, start = sc.word(f"the number of {kind} arguments", owner)
    if not _IS_INT.match(word) or int(word) < 0:
        raise sc.error(f"{owner}: expected the number of {kind} arguments, found '{word}'",
                       start)
    return int(word)


def _read_numbers(sc: _Scanner, count: int, kind: str, owner: str,
                  count_pos: int) -> tuple:
    """``count`` numbers (kind 'int' or 'real'), by the fast path when they are plain."""
    if count == 0:
        return ()
    convert = int if kind == "int" else float
    if count <= _FAST_PATH_LIMIT:
        m = _run_of(count, kind).match(sc.text, sc.pos)
        if m is not None:
            sc.pos = m.end()
            return tuple(map(convert, m.group().split()))
    check = _IS_INT if kind == "int" else _IS_REAL
    label = "integer" if kind == "int" else "real"
    values = []
    for index in range(1, count + 1):
        word, start = _argument_word(sc, label, index, count, owner, count_pos)
        if not check.match(word):
            wanted = "an integer" if kind == "int" else "a number"
            message = f"{owner}: {label} argument {index} of {count} is '{word}', not {wanted}"
            if _starts_later_line(sc.text, start, count_pos) and not _IS_REAL.match(word):
                # A word opening a new line where a number was promised is most often the
                # next primitive: the count is larger than the list.
                message += f" (the count says {count}; fewer were given?)"
            raise sc.error(message, start)
        values.append(convert(word))
    return tuple(values)


def _starts_later_line(text: str, pos: int, count_pos: int) -> bool:
    line_start = text.rfind("\n", 0, pos) + 1
    return line_start > count_pos and not text[line_start:pos].strip(" \t\r\f\v")


def _argument_word(sc: _Scanner, label: str, index: int, count: int, owner: str,
                   count_pos: int) -> tuple[str, int]:
    """(word, its position) of argument ``index``; a file ending early names the count."""
    try:
        word, _, start = sc.word(f"{label} argument {index} of {count}", owner)
    except SceneError as exc:
        if "end of file" in exc.bare_message:
            raise sc.error(f"{owner}: the {label} argument count (line "
                           f"{sc.line_at(count_pos)}) says {count}, but the file ends "
                           f"after {index - 1}", len(sc.text)) from None
        raise
    return word, start


def _read_strings(sc: _Scanner, count: int, owner: str, count_pos: int) -> tuple[str, ...]:
    values = []
    for index in range(1, count + 1):
        values.append(_argument_word(sc, "string", index, count, owner, count_pos)[0])
    return tuple(values)


def _read_primitive(sc: _Scanner) -> Primitive:
    start = sc.pos
    m = _PLAIN_HEADER.match(sc.text, start)
    if m is not None and m.group(2) != "alias":
        modifier, prim_type, name, nreals = m.groups()
        sc.pos = m.end()
        owner = _describe(prim_type, name)
        reals = _read_numbers(sc, int(nreals), "real", owner, m.start(4))
        return Primitive(modifier, prim_type, name, (), (), reals, sc.filename,
                         sc.line_at(start))
    return _read_primitive_slowly(sc)


def _read_primitive_slowly(sc: _Scanner) -> Primitive:
    """Any primitive, word by word (quoted words, string or integer arguments, errors)."""
    start = sc.pos
    modifier, _, _ = sc.word("a modifier")
    prim_type, _, _ = sc.word("a type", f"primitive with modifier '{modifier}'")
    name, _, _ = sc.word("an identifier", f"{prim_type} primitive")
    owner = _describe(prim_type, name)
    line = sc.line_at(start)
    if prim_type == "alias":
        reference, _, _ = sc.word("the referenced primitive", f"alias '{name}'")
        return Primitive(modifier, prim_type, name, (reference,), (), (), sc.filename, line)
    count_pos = sc.skip_space()
    nstrings = _read_count(sc, "string", owner)
    strings = _read_strings(sc, nstrings, owner, count_pos)
    count_pos = sc.skip_space()
    nints = _read_count(sc, "integer", owner)
    ints = _read_numbers(sc, nints, "int", owner, count_pos)
    count_pos = sc.skip_space()
    nreals = _read_count(sc, "real", owner)
    reals = _read_numbers(sc, nreals, "real", owner, count_pos)
    return Primitive(modifier, prim_type, name, strings, ints, reals, sc.filename, line)


@dataclass(frozen=True)
class CommandLine:
    """A ``!command`` line of a scene file, as written (without the '!')."""

    text: str
    line: int


@dataclass(frozen=True)
class Comment:
    """A ``#`` comment of a scene file, from the '#' to the end of its line (no newline)."""

    text: str
    line: int


def iter_scene_items(text: str, filename: str = "<stdin>", *, comments: bool = False
                     ) -> Iterator[Primitive | CommandLine | Comment]:
    """The primitives and ``!`` command lines of .rad text, in order, commands not run; with
    ``comments`` the comments too (xform echoes them, as Radiance's does).

    Typographic characters (curly quotes, dashes, no-break spaces) are first mapped to ASCII with
    one warning. Errors are SceneErrors naming ``filename`` and the line."""
    text = normalize_typography(text, filename)
    sc = _Scanner(text, filename)
    end = len(text)
    while sc.skip_space() < end:
        first = text[sc.pos]
        if first == "#":
            newline = text.find("\n", sc.pos)
            if comments:
                yield Comment(text[sc.pos:end if newline < 0 else newline], sc.line_at(sc.pos))
            sc.pos = end if newline < 0 else newline + 1
        elif first == "!":
            m = _COMMAND.match(text, sc.pos)
            line = sc.line_at(sc.pos)
            sc.pos = m.end()
            yield CommandLine(m.group()[1:].rstrip("\n"), line)
        else:
            yield _read_primitive(sc)


def read_scene_text(text: str, filename: str = "<stdin>", *, allow_commands: bool = False,
                    comments: bool = False) -> list[Primitive]:
    """Parse .rad text into primitives, expanding inline ``!`` commands (see iter_scene_items);
    with ``comments`` the file's Comment items stay in the list, in place."""
    # Imported here, not at the top: pyrad/scene/__init__.py imports this module, and inline.py
    # imports the generators, which import pyrad.scene.primitive; imported at the top, a first
    # import of a generator would find the pyrad.scene package half made.
    from pyrad.scene.inline import run_inline_command

    primitives: list[Primitive] = []
    with allowing_commands(allow_commands):
        allow_commands = commands_allowed()       # an outer reader's --allow-commands counts
        for item in iter_scene_items(text, filename, comments=comments):
            if isinstance(item, CommandLine):
                primitives.extend(run_inline_command(item.text, filename, item.line, READER,
                                                     allow_commands=allow_commands))
            else:
                primitives.append(item)
    return primitives


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        # Radiance reads bytes; old scenes in Latin-1 still have ASCII syntax.
        return data.decode("latin-1")


def read_scene_file(path: str | Path, *, allow_commands: bool = False,
                    comments: bool = False) -> list[Primitive]:
    """Read one .rad file (no search path: named files are opened as given, like oconv)."""
    with reading_file(str(path)):          # include cycles and depth (pyrad.scene.include)
        data = _read_scene_bytes(path)
        return read_scene_text(_decode(data), str(path), allow_commands=allow_commands,
                               comments=comments)


_CHUNK = 1 << 20


def _read_scene_bytes(path) -> bytes:
    """A scene file's bytes, read in pieces: a NUL byte means binary data, not a scene, and
    stops the reading there (``oconv /dev/zero`` read forever into memory)."""
    try:
        with open(path, "rb") as stream:
            return read_text_stream(stream, str(path))
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise SceneError(f"cannot open scene file ({reason})", str(path)) from None


def read_command_output(argument: str, *, allow_commands: bool = False) -> list[Primitive]:
    """The primitives of a '!command' file argument (oconv's, Radiance's readobj): run like an
    inline '!' line, pyrad generators in-process; the primitives' file is the argument, as
    Radiance names it in messages."""
    from pyrad.scene.inline import run_inline_command

    primitives = run_inline_command(argument[1:], None, None, READER,
                                    allow_commands=allow_commands)
    for prim in primitives:
        prim.file = argument
    return primitives


def read_text_stream(stream, name: str) -> bytes:
    """All bytes of a scene stream, refusing binary data (a NUL byte) as soon as it comes."""
    pieces, offset = [], 0
    while True:
        piece = stream.read(_CHUNK)
        if not piece:
            return b"".join(pieces)
        nul = piece.find(b"\0")
        if nul >= 0:
            raise SceneError(f"binary data (a NUL byte at byte {offset + nul}), not scene "
                             f"text", name)
        pieces.append(piece)
        offset += len(piece)


def read_scene_files(paths: Iterable[str | Path], *,
                     allow_commands: bool = False) -> list[Primitive]:
    """Read several scene files in order; '-' is standard input, and a name starting with
    '!' is a command whose output is the scene (as Radiance's readobj opens it)."""
    primitives: list[Primitive] = []
    for path in paths:
        if str(path) == "-":
            text = _decode(read_text_stream(sys.stdin.buffer, "<stdin>"))
            primitives.extend(read_scene_text(text, "<stdin>", allow_commands=allow_commands))
        elif str(path).startswith("!"):
            primitives.extend(read_command_output(str(path), allow_commands=allow_commands))
        else:
            primitives.extend(read_scene_file(path, allow_commands=allow_commands))
    return primitives


# What the inline commands this reader runs read scenes with (see reading.py).
READER = SceneReader(read_text=read_scene_text, read_file=read_scene_file)
