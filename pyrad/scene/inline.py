"""Inline commands (``!genworm ... | xform ...`` lines in a scene), run without a shell.

Radiance hands the line to /bin/sh and reads its output. pyrad splits the line into words the way
sh would (quotes, backslashes, ``\\``-newline continuations, ``|`` between stages) and runs each
stage that names a pyrad generator in-process: the word ``genbox`` (or ``pyrad genbox``) means the
generator pyrad.generators.registry finds by that name, whose ``generate(argv, input, reader)``
returns primitives; ``input`` is the previous stage's output (None for the first stage), and
``reader`` the scene reader running this line (xform reads its files with it). Nothing else is
executed, unless the caller passes ``allow_commands=True`` (the ``--allow-commands`` flag): then
other programs run as real subprocesses, fed and read as .rad text, with a warning. Primitives a
command produces carry the file and line of its ``!`` line.
"""

from __future__ import annotations

import glob
import io
import os
import subprocess
from dataclasses import dataclass, field

from pyrad.diagnostics import warn
from pyrad.errors import PyradError, SceneError, format_location
from pyrad.generators.registry import Generator, inline_generator
from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader
from pyrad.scene.writer import write_primitives

_BLANKS = " \t\n"
# Unquoted, these make sh do something a word list cannot express (redirection, lists,
# substitution, subshells). pyrad refuses them rather than guess.
_SHELL_OPERATORS = ";&<>()`$"
_GLOB_CHARS = "*?["


@dataclass
class _Word:
    text: str = ""
    glob: bool = False      # has an unquoted * ? [ : sh would expand it against file names
    tilde: bool = False     # starts with an unquoted ~ : sh would expand the home directory
    started: bool = False   # quotes make a word even when empty ("" is one empty word)


@dataclass
class CommandLine:
    """A command line split into pipeline stages of words."""
    stages: list[list[str]] = field(default_factory=list)
    shell_syntax: str | None = None   # the first sh operator pyrad cannot run itself


def split_command(line: str) -> CommandLine:
    """Split a command line into stages of words as sh would, without running a shell.

    Raises ValueError for an unterminated quote or an empty pipeline stage."""
    result = CommandLine()
    stage: list[_Word] = []
    word = _Word()
    i, n = 0, len(line)

    def end_word() -> None:
        nonlocal word
        if word.started:
            stage.append(word)
        word = _Word()

    def end_stage() -> None:
        nonlocal stage
        end_word()
        if not stage:
            raise ValueError("empty command in a pipeline")
        result.stages.append(_expand(stage))
        stage = []

    while i < n:
        c = line[i]
        if c == "\\":
            if i + 1 < n and line[i + 1] == "\n":
                i += 2                       # line continuation: nothing at all
                continue
            if i + 1 < n and line[i + 1:i + 3] == "\r\n":
                i += 3
                continue
            if i + 1 < n:
                word.text += line[i + 1]
            word.started = True
            i += 2
        elif c == "'":
            close = line.find("'", i + 1)
            if close < 0:
                raise ValueError("unterminated ' quote")
            word.text += line[i + 1:close]
            word.started = True
            i = close + 1
        elif c == '"':
            i = _double_quoted(line, i + 1, word, result)
        elif c in _BLANKS or c == "\r":
            end_word()
            i += 1
        elif c == "|":
            end_stage()
            i += 1
            if line[i:i + 1] == "|":         # sh's "or" list: not a pipeline
                result.shell_syntax = result.shell_syntax or "||"
                i += 1
        elif c == "#" and not word.started:
            break                            # sh comment to the end of the line
        else:
            if c in _SHELL_OPERATORS and result.shell_syntax is None:
                result.shell_syntax = c
            if c in _GLOB_CHARS:
                word.glob = True
            if c == "~" and not word.started:
                word.tilde = True
            word.text += c
            word.started = True
            i += 1
    end_word()
    if stage or result.stages:
        end_stage()
    return result


def _double_quoted(line: str, i: int, word: _Word, result: CommandLine) -> int:
    """Read a "..." section starting after its opening quote; return the index after it."""
    word.started = True
    while i < len(line):
        c = line[i]
        if c == '"':
            return i + 1
        if c == "\\" and i + 1 < len(line) and line[i + 1] in '$`"\\\n':
            if line[i + 1] != "\n":
                word.text += line[i + 1]
            i += 2
            continue
        if c in "$`" and result.shell_syntax is None:
            result.shell_syntax = c
        word.text += c
        i += 1
    raise ValueError('unterminated " quote')


def _expand(words: list[_Word]) -> list[str]:
    """sh's tilde and file name expansion of unquoted words (no match: the word stays)."""
    out: list[str] = []
    for w in words:
        text = os.path.expanduser(w.text) if w.tilde else w.text
        matches = sorted(glob.glob(text)) if w.glob else []
        out.extend(matches or [text])
    return out


def find_generator(words: list[str]) -> tuple[str, Generator | None]:
    """The pyrad generator a stage names (dropping a leading 'pyrad') and its generate()."""
    name = words[1] if words[0] == "pyrad" and len(words) > 1 else words[0]
    return name, inline_generator(name)


def _stage_argv(words: list[str]) -> list[str]:
    return words[2:] if words[0] == "pyrad" and len(words) > 1 else words[1:]


def run_inline_command(command: str, file: str | None, line: int | None, reader: SceneReader, *,
                       allow_commands: bool = False) -> list[Primitive]:
    """Run the command of one ``!`` line (without the '!') and return the primitives it makes;
    ``reader`` reads the scenes the command reads or prints."""
    shown = " ".join(command.replace("\\\n", " ").split())
    where = format_location(file, line)
    try:
        parsed = split_command(command)
    except ValueError as exc:
        raise SceneError(f"inline command '!{shown}': {exc}", file, line) from None
    if not parsed.stages:
        raise SceneError("empty inline command '!'", file, line)
    if parsed.shell_syntax is not None:
        if not allow_commands:
            raise SceneError(f"inline command '!{shown}' uses the shell operator "
                             f"'{parsed.shell_syntax}'; pyrad runs commands without a shell "
                             "(use --allow-commands to run it with /bin/sh)", file, line)
        warn(f"{where}running inline command '!{shown}' with /bin/sh (--allow-commands)")
        primitives = _run_external(["/bin/sh", "-c", command], None, shown, file, line, reader)
        return _relocate(primitives, file, line)

    stages = [(words, *find_generator(words)) for words in parsed.stages]
    unknown = [name for _, name, generate in stages if generate is None]
    if unknown and not allow_commands:
        raise SceneError(f"inline command '!{shown}': '{unknown[0]}' is not a pyrad generator; "
                         "refusing to run it (use --allow-commands to run other programs)",
                         file, line)
    if unknown:
        warn(f"{where}running external program '{unknown[0]}' of inline command '!{shown}' "
             "(--allow-commands)")

    # Between stages flows what a pipe carries: a program's output goes to the next stage
    # as it is (text, not necessarily a scene: `!echo ... | sh`), and is read as scene text
    # only where a pyrad generator or the scene itself takes it.
    data: list[Primitive] | str | None = None
    for words, name, generate in stages:
        if generate is None:
            data = _run_program(words, data, shown, file, line)
            continue
        if isinstance(data, str):
            data = _read_output(data, shown, file, line, reader)
        try:
            data = list(generate(_stage_argv(words), data, reader))
        except SceneError as exc:
            if exc.line is not None and exc.file is not None and not exc.file.startswith("<"):
                raise           # a line of a file the generator read: that file and line
            # a generator's own text (genworm's "<genworm x(t)>"), a file it cannot open:
            # the scene line says where, the message what
            raise SceneError(f"inline command '!{shown}': {name}: {exc}", file, line) from None
        except PyradError as exc:
            raise SceneError(f"inline command '!{shown}': {name}: {exc}", file, line) from None
    if isinstance(data, str):
        data = _read_output(data, shown, file, line, reader)
    return _relocate(data or [], file, line)


def _run_external(argv: list[str], data: list[Primitive] | None, shown: str,
                  file: str | None, line: int | None, reader: SceneReader) -> list[Primitive]:
    return _read_output(_run_program(argv, data, shown, file, line), shown, file, line, reader)


def _read_output(text: str, shown: str, file: str | None, line: int | None,
                 reader: SceneReader) -> list[Primitive]:
    origin = f"{format_location(file, line)}output of '!{shown}'"
    return reader.read_text(text, origin, allow_commands=True)


def _run_program(argv: list[str], data: list[Primitive] | str | None, shown: str,
                 file: str | None, line: int | None) -> str:
    """Run one program with ``data`` (primitives, or the previous program's text) as its
    standard input; its standard output."""
    stdin = data if isinstance(data, str) else None
    if isinstance(data, list):
        buffer = io.StringIO()
        write_primitives(data, buffer)
        stdin = buffer.getvalue()
    try:
        result = subprocess.run(argv, input=stdin if stdin is not None else "",
                                capture_output=True, text=True)
    except OSError as exc:
        raise SceneError(f"inline command '!{shown}': cannot execute '{argv[0]}' "
                         f"({exc.strerror or exc})", file, line) from None
    if result.returncode != 0:
        detail = result.stderr.strip().splitlines()
        reason = f": {detail[-1]}" if detail else ""
        raise SceneError(f"inline command '!{shown}': '{argv[0]}' failed with status "
                         f"{result.returncode}{reason}", file, line)
    return result.stdout


def _relocate(primitives: list[Primitive], file: str | None, line: int | None) -> list[Primitive]:
    for prim in primitives:
        prim.file = file
        prim.line = line
    return primitives
