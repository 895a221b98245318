"""The .rad reader: syntax as doc/ray.html and Radiance's readobj()/readfargs() define it."""

from __future__ import annotations

import io
import math
import random
import sys

import pytest

from pyrad.errors import SceneError
from pyrad.scene import Primitive, read_scene_file, read_scene_files, read_scene_text


def one(text: str) -> Primitive:
    prims = read_scene_text(text, "t.rad")
    assert len(prims) == 1
    return prims[0]


def test_basic_primitive_fields_and_location():
    prims = read_scene_text("# c\nvoid plastic red\n0\n0\n5 .7 .1 .1 .06 .1\n\n"
                            "red sphere ball\n0 0 4 0 0 0 1\n", "scene.rad")
    assert prims == [Primitive("void", "plastic", "red", (), (), (.7, .1, .1, .06, .1)),
                     Primitive("red", "sphere", "ball", (), (), (0.0, 0.0, 0.0, 1.0))]
    assert [(p.file, p.line) for p in prims] == [("scene.rad", 2), ("scene.rad", 7)]


@pytest.mark.parametrize("word, value", [
    (".5", 0.5), ("5.", 5.0), ("1e-3", 1e-3), ("-0", 0.0), ("+3", 3.0), ("1E+5", 1e5),
    ("-.25e2", -25.0), ("007", 7.0), ("3.e1", 30.0), ("+.5E-1", 0.05), ("1e05", 1e5),
])
def test_real_forms_of_c(word, value):
    assert one(f"void sphere s 0 0 1 {word}").reals == (value,)
    # the same word on the slow path (after a quoted word the fast path is not taken)
    assert one(f"void 'sphere' s 0 0 2 {word} {word}").reals == (value, value)


@pytest.mark.parametrize("word", ["inf", "nan", "1_0", "0x10", "1e", "1e+", ".", "-", "1.2.3",
                                  "e5", "1,5", "5x", "--1", "1e5.5"])
def test_words_radiance_does_not_take_as_reals(word):
    with pytest.raises(SceneError, match=r"t\.rad:1: sphere 's': real argument 1 of 1 is"):
        read_scene_text(f"void sphere s 0 0 1 {word}", "t.rad")


def test_arguments_spread_over_lines_and_spaces():
    p = one("void\n\n  polygon\tp1 0\n\n 0 \n 9\n 1 2 3\n\t4 5 6\r\n7 8 9")
    assert p.reals == tuple(map(float, range(1, 10)))


def test_string_and_integer_arguments():
    p = one('void texfunc t\n4 dx dy dz "my file.cal"\n2 -3 +4\n1 2.5\n')
    assert p.strings == ("dx", "dy", "dz", "my file.cal")
    assert p.ints == (-3, 4)
    assert p.reals == (2.5,)


def test_quotes_as_fgetword_reads_them():
    # A word starting with a quote runs to the matching quote, newlines included; a quote inside
    # a word is an ordinary character; a quoted count is still a count (fgetword strips quotes).
    p = one("void brightfunc b\n4 'a \"b\"' \"x\ny\" it's \"\"\n\"0\"\n'1' \"2\"\n")
    assert p.strings == ('a "b"', "x\ny", "it's", "")
    assert p.reals == (2.0,)


def test_closing_quote_ends_a_word_at_once():
    assert one('void colorfunc c 2 "a"b 0 0').strings == ("a", "b")


def test_hash_and_bang_are_words_inside_a_primitive():
    # readobj() looks for '#' and '!' only where a primitive starts.
    p = one("void plastic #m 2 !x #y 0 5 1 2 3 4 5 # trailing comment\n")
    assert p.name == "#m" and p.strings == ("!x", "#y")


def test_void_and_modifier_chain_are_kept_as_written():
    prims = read_scene_text("void plastic a 0 0 5 1 1 1 0 0\na sphere s 0 0 4 0 0 0 1")
    assert [p.modifier for p in prims] == ["void", "a"]


def test_alias_both_forms():
    prims = read_scene_text("void plastic a 0 0 5 1 1 1 0 0\n"
                            "void alias b a\n"
                            "inherit alias c a\n"
                            "c sphere s 0 0 4 0 0 0 1\n", "t.rad")
    assert prims[1] == Primitive("void", "alias", "b", ("a",))
    assert prims[2] == Primitive("inherit", "alias", "c", ("a",))
    assert [p.line for p in prims] == [1, 2, 3, 4]


def test_any_type_word_is_accepted():
    # type checking is oconv's job; the reader keeps what it reads.
    assert one("void frobnicate x 0 0 0").type == "frobnicate"


def test_empty_and_comment_only_texts():
    assert read_scene_text("") == []
    assert read_scene_text("# just a comment\n\n# another") == []


def test_read_scene_file_and_files_with_stdin(tmp_path, monkeypatch):
    a = tmp_path / "a.rad"
    a.write_text("void plastic a 0 0 5 1 1 1 0 0\n")
    stdin = io.TextIOWrapper(io.BytesIO(b"\nvoid glow g 0 0 4 1 1 1 0\n"))
    monkeypatch.setattr(sys, "stdin", stdin)
    prims = read_scene_files([a, "-"])
    assert [p.name for p in prims] == ["a", "g"]
    assert [(p.file, p.line) for p in prims] == [(str(a), 1), ("<stdin>", 2)]
    assert read_scene_file(a) == prims[:1]


def test_latin1_file_is_read(tmp_path):
    path = tmp_path / "l.rad"
    path.write_bytes(b"# caf\xe9\nvoid plastic m 0 0 5 1 1 1 0 0\n")
    assert read_scene_file(path)[0].name == "m"


# ---- errors: one SceneError, with file and line ----------------------------------------------

def error_of(text: str) -> str:
    with pytest.raises(SceneError) as info:
        read_scene_text(text, "bad.rad")
    return str(info.value)


def test_error_count_says_more_than_given():
    text = "void plastic red\n0\n0\n5 .7 .1 .1 .06\n\nvoid plastic blue\n0\n0\n5 0 0 1 0 0\n"
    assert error_of(text) == ("bad.rad:6: plastic 'red': real argument 5 of 5 is 'void', not a "
                              "number (the count says 5; fewer were given?)")


def test_error_count_runs_past_end_of_file():
    assert error_of("void plastic red\n0\n0\n5 .7 .1\n") == (
        "bad.rad:5: plastic 'red': the real argument count (line 4) says 5, but the file ends "
        "after 2")
    assert error_of("void texfunc t\n3 a b\n") == (
        "bad.rad:3: texfunc 't': the string argument count (line 2) says 3, but the file ends "
        "after 2")


def test_error_bad_number():
    assert error_of("void plastic red\n0\n0\n5 .7 .1 x .1 .1\n") == (
        "bad.rad:4: plastic 'red': real argument 3 of 5 is 'x', not a number")


def test_error_non_integer_in_integer_list():
    assert error_of("void plastic red\n0\n2 1\n1.5\n0\n") == (
        "bad.rad:4: plastic 'red': integer argument 2 of 2 is '1.5', not an integer")


def test_error_bad_or_negative_count():
    assert error_of("void plastic red\n0\nx\n0\n") == (
        "bad.rad:3: plastic 'red': expected the number of integer arguments, found 'x'")
    assert error_of("void plastic red\n-1\n") == (
        "bad.rad:2: plastic 'red': expected the number of string arguments, found '-1'")
    assert error_of("void plastic red\n0\n0\n5.0 1 2 3 4 5\n") == (
        "bad.rad:4: plastic 'red': expected the number of real arguments, found '5.0'")


def test_error_unterminated_quote():
    assert error_of('void plastic red\n\n1 "abc\n0\n0\n') == (
        'bad.rad:3: unterminated quote " in string argument 1 of 1 of plastic \'red\' '
        '(the closing quote is missing)')


def test_error_truncated_primitive_header():
    assert error_of("\n\nvoid plastic") == (
        "bad.rad:3: unexpected end of file: expected an identifier of plastic primitive")
    assert error_of("void alias x") == (
        "bad.rad:1: unexpected end of file: expected the referenced primitive of alias 'x'")


def test_error_missing_file(tmp_path):
    missing = tmp_path / "nope.rad"
    with pytest.raises(SceneError) as info:
        read_scene_file(missing)
    assert str(info.value) == f"{missing}: cannot open scene file (No such file or directory)"
    assert info.value.file == str(missing)


# ---- typography -----------------------------------------------------------------------------

def test_typography_normalized_with_one_warning(capsys):
    text = ("void plastic m\n0\n0\n5 .5 .5 .5 0 0\n"
            "m sphere s 0 0 4 \u22121 \u20132\u00a0\u20143 1\n"
            "void brightfunc f 2 \u201cx y\u201d \u2018z\u2019 0 0\n")
    prims = read_scene_text(text, "pasted.rad")
    assert prims[1].reals == (-1.0, -2.0, -3.0, 1.0)
    assert prims[2].strings == ("x y", "z")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("pyrad: warning: pasted.rad:5: replaced typographic characters")


def test_clean_text_gives_no_warning(capsys):
    read_scene_text("void plastic m 0 0 5 .5 .5 .5 0 0\n", "clean.rad")
    assert capsys.readouterr().err == ""


# ---- size (the speed is benchmarks/bench_oconv.py's: a timed test fails on a busy machine) ---

def test_hundred_thousand_polygons_read_whole():
    rng = random.Random(5)
    parts = ["void plastic m\n0\n0\n5 .5 .5 .5 0 0\n"]
    for i in range(100_000):
        coords = " ".join(f"{rng.uniform(-10, 10):.12g}" for _ in range(12))
        parts.append(f"\nm polygon p{i}\n0\n0\n12\n\t{coords}\n")
    text = "".join(parts)
    prims = read_scene_text(text, "big.rad")
    assert len(prims) == 100_001
    last = text.rsplit("\t", 1)[1].split()
    assert prims[-1].reals == tuple(float(w) for w in last)
    assert prims[-1].line == text.count("\n", 0, text.rfind("m polygon")) + 1
    assert all(math.isfinite(v) for p in prims[:100] for v in p.reals)


ORACLE_WORDS = [".5", "5.", "1e-3", "-0", "+3", "1E+5", "-.25e2", "007", "3.e1", "1e05", '"7"',
                "'-2.5'", "inf", "nan", "1_0", "0x10", "1e", "1e+", ".", "-", "1.2.3", "e5",
                "5x", "1e5.5", "--1", "1,5", "+.e1"]


@pytest.mark.oracle
@pytest.mark.parametrize("word", ORACLE_WORDS)
def test_real_words_accepted_exactly_as_radiance_does(radiance, tmp_path, word):
    path = tmp_path / "n.rad"
    path.write_text(f"void plastic m 0 0 1 {word}\n")
    result = radiance.run("xform", path.name, cwd=tmp_path, check=False)
    radiance_ok = result.returncode == 0
    try:
        ours = read_scene_file(path)[0].reals[0]
    except SceneError:
        ours = None
    assert (ours is not None) == radiance_ok, result.stderr
    if radiance_ok:
        printed = result.stdout.decode().strip().splitlines()[-1].split()
        assert printed[0] == "1" and float(printed[1]) == ours
