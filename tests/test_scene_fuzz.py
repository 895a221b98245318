"""Mutated tutorial scenes either read cleanly or fail with one PyradError, nothing else.

Mutations: delete, insert or replace characters, words and lines; swap numbers for junk; splice
in quotes, comments, commands and typographic characters. Inline commands go to cheap stand-in
generators (a mutation may ask genworm for 10**9 segments); they still split their command line
as the real reader does, and unknown commands must be refused without running anything.
"""

from __future__ import annotations

import re
import sys
import types

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pyrad.errors import PyradError
from pyrad.scene import Primitive, read_scene_text
from tests.conftest import SCENES

SOURCES = [(SCENES / name).read_text() for name in ("scene.rad", "scene_as_printed.rad",
                                                    "scene_ibl.rad")]
JUNK_WORDS = ["x", "1e", ".", "-", "+", "nan", "inf", "1_0", "0x1f", '"', "'", "#", "!", "\\",
              "|", "!cat x", "!rm -rf /", "\u201c", "\u2013", "\u00a0", "999999999999",
              "-5", "1e999", "alias", "void", "\n", "\t", "5 .7 .1", '"a b', "!genbox |"]
NUMBER = re.compile(r"(?<![^\s])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![^\s])")
CHARS = st.sampled_from(list("0123456789.-+eE \n\t\"'#!\\|xa;>$`") + ["\u201d", "\u2212"])


def _fake_generate(argv, input):
    if argv and argv[0] == "fail":
        raise PyradError("stand-in generator: bad arguments")
    return list(input or []) + [Primitive("void", "plastic", "fake", (), (), (1.0,))]


def _install_fakes():
    saved = {}
    for name in ("genbox", "genworm", "xform", "gensky"):
        key = f"pyrad.commands.{name}"
        saved[key] = sys.modules.get(key)
        module = types.ModuleType(key)
        module.generate = _fake_generate
        sys.modules[key] = module
    return saved


def _restore(saved):
    for key, module in saved.items():
        if module is None:
            sys.modules.pop(key, None)
        else:
            sys.modules[key] = module


def _mutate(text: str, data) -> str:
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        kind = data.draw(st.sampled_from(["char", "word", "line", "number"]), label="kind")
        if kind == "char":
            i = data.draw(st.integers(0, len(text)), label="at")
            op = data.draw(st.sampled_from(["del", "ins", "rep"]))
            c = data.draw(CHARS)
            text = {"del": text[:i] + text[i + 1:], "ins": text[:i] + c + text[i:],
                    "rep": text[:i] + c + text[i + 1:]}[op]
        elif kind == "word":
            words = text.split(" ")
            i = data.draw(st.integers(0, len(words) - 1), label="word")
            op = data.draw(st.sampled_from(["del", "ins", "rep"]))
            junk = data.draw(st.sampled_from(JUNK_WORDS + words[:40]), label="junk")
            if op == "del":
                del words[i]
            elif op == "ins":
                words.insert(i, junk)
            else:
                words[i] = junk
            text = " ".join(words)
        elif kind == "line":
            lines = text.split("\n")
            i = data.draw(st.integers(0, len(lines) - 1), label="line")
            j = data.draw(st.integers(0, len(lines) - 1), label="other")
            op = data.draw(st.sampled_from(["del", "dup", "swap"]))
            if op == "del":
                del lines[i]
            elif op == "dup":
                lines.insert(j, lines[i])
            else:
                lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
        else:
            spans = [m.span() for m in NUMBER.finditer(text)]
            if spans:
                start, end = data.draw(st.sampled_from(spans), label="number")
                junk = data.draw(st.sampled_from(JUNK_WORDS), label="junk")
                text = text[:start] + junk + text[end:]
    return text


def _category(message: str) -> str:
    for words in ("inline command", "unterminated quote", "end of file", "not a number",
                  "not an integer", "expected the number", "fewer were given"):
        if words in message:
            return words
    return "other"


@settings(max_examples=2000, deadline=None, derandomize=False,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(source=st.sampled_from(SOURCES), data=st.data())
def test_mutated_scenes_parse_or_raise_pyrad_errors(source, data):
    text = _mutate(source, data)
    saved = _install_fakes()
    try:
        prims = read_scene_text(text, "fuzz.rad")
    except PyradError as exc:
        message = str(exc)
        event(f"error: {_category(message)}")
        assert message.startswith("fuzz.rad"), message
        assert "\n" not in message.split(": ", 1)[0]
        return
    finally:
        _restore(saved)
    event("clean parse")
    for prim in prims:
        assert isinstance(prim, Primitive)
        assert prim.file == "fuzz.rad" and isinstance(prim.line, int) and prim.line >= 1
        assert all(isinstance(v, float) for v in prim.reals)
        assert all(isinstance(v, int) for v in prim.ints)
