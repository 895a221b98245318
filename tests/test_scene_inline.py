"""Inline `!` commands: sh-like word splitting without a shell, in-process generators,
refusal of everything else unless allowed."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from pyrad.errors import PyradError, SceneError
from pyrad.generators.registry import INLINE_GENERATORS
from pyrad.scene import Primitive, read_scene_text
from pyrad.scene.inline import split_command


def sh_words(line: str) -> list[str]:
    """How /bin/sh itself splits a line into words (the independent truth)."""
    out = subprocess.run(["/bin/sh", "-c", f"printf '%s\\0' {line}"], capture_output=True,
                         check=True, cwd="/")
    return out.stdout.decode().split("\0")[:-1]


@pytest.mark.parametrize("line", [
    'genworm m w "cos(2*PI*t)" "0.06+0.1" \'sin(t)\' 0.06 200',
    'a\\ b "c \\"d\\" \\\\e" \'f\\g\' h"i"j',
    'x \\\n y "z\\\nw"',
    'one "" two \'\' three',
    'genbox m b 1 2 3 -r .1 # a comment',
    '"a|b" c\\|d',
    'x\t\ty   z',
])
def test_word_splitting_agrees_with_sh(line):
    assert split_command(line).stages == [sh_words(line)]


def test_pipeline_stages():
    parsed = split_command('genworm a b "x|y" 3 | xform -t 1 0 0 |xform -s 2')
    assert parsed.stages == [["genworm", "a", "b", "x|y", "3"], ["xform", "-t", "1", "0", "0"],
                             ["xform", "-s", "2"]]
    assert parsed.shell_syntax is None


@pytest.mark.parametrize("line, operator", [
    ("genbox m b 1 1 1 > out.rad", ">"), ("genbox m b 1 1 1; rm x", ";"),
    ("genbox m b $N 1 1", "$"), ("genbox m b `cat n` 1 1", "`"), ('gensky "$D"', "$"),
    ("a || b", "||"), ("a & b", "&"),
])
def test_shell_operators_are_detected(line, operator):
    assert split_command(line).shell_syntax == operator


@pytest.mark.parametrize("line", ['genbox "m b', "genbox 'm", "genbox m |", "| xform", "a || "])
def test_malformed_lines(line):
    with pytest.raises(ValueError):
        split_command(line)


# ---- running stages --------------------------------------------------------------------------

@pytest.fixture
def fake_generators(monkeypatch):
    """Register two tiny generators, fakebox and fakemove, beside pyrad's own."""
    calls = []

    def fakebox(argv, input, reader):
        calls.append(("fakebox", list(argv), input))
        if argv and argv[0] == "fail":
            raise PyradError("fakebox: bad size 'x'")
        return [Primitive(argv[0], "polygon", f"{argv[1]}.{i}", (), (), (float(i),) * 9)
                for i in range(int(argv[2]))]

    def fakemove(argv, input, reader):
        calls.append(("fakemove", list(argv), input))
        dx = float(argv[0])
        return [Primitive(p.modifier, p.type, p.name, p.strings, p.ints,
                          tuple(v + dx for v in p.reals)) for p in input or []]

    for name, func in (("fakebox", fakebox), ("fakemove", fakemove)):
        monkeypatch.setitem(INLINE_GENERATORS, name, lambda func=func: func)
    return calls


def test_generator_runs_in_process_with_location(fake_generators):
    text = "void plastic m 0 0 5 1 1 1 0 0\n\n!fakebox m box \\\n 2\nm sphere s 0 0 4 0 0 0 1\n"
    prims = read_scene_text(text, "s.rad")
    assert [p.name for p in prims] == ["m", "box.0", "box.1", "s"]
    assert [p.line for p in prims] == [1, 3, 3, 5]
    assert {p.file for p in prims} == {"s.rad"}
    assert fake_generators == [("fakebox", ["m", "box", "2"], None)]


def test_pipeline_feeds_previous_output(fake_generators):
    prims = read_scene_text("!pyrad fakebox m b 2 | fakemove 10 | pyrad fakemove 0.5", "p.rad")
    assert [p.reals[0] for p in prims] == [10.5, 11.5]
    assert [c[0] for c in fake_generators] == ["fakebox", "fakemove", "fakemove"]
    assert fake_generators[1][2][1].name == "b.1"      # second stage got the first's output


def test_generator_error_names_file_line_and_command(fake_generators):
    with pytest.raises(SceneError) as info:
        read_scene_text("\n\n!fakebox fail x 1", "g.rad")
    assert str(info.value) == ("g.rad:3: inline command '!fakebox fail x 1': fakebox: "
                               "fakebox: bad size 'x'")


@pytest.mark.parametrize("command, word", [
    ("cat x", "cat"), ("rm -rf /", "rm"), ("fakebox m b 1 | sort", "sort"),
    ("/usr/bin/genbox m b 1 1 1", "/usr/bin/genbox"), ("pyrad oconv x", "oconv"),
    ("os m", "os"),
])
def test_other_commands_are_refused(fake_generators, command, word):
    with pytest.raises(SceneError) as info:
        read_scene_text(f"# x\n!{command}\n", "r.rad")
    assert str(info.value) == (f"r.rad:2: inline command '!{command}': '{word}' is not a pyrad "
                               "generator; refusing to run it (use --allow-commands to run "
                               "other programs)")
    assert fake_generators == []                      # not even the generator stage ran


def test_refused_command_does_not_run(tmp_path):
    marker = tmp_path / "ran"
    with pytest.raises(SceneError):
        read_scene_text(f"!touch {marker}", "r.rad")
    with pytest.raises(SceneError, match="shell operator '>'"):
        read_scene_text(f"!echo x > {marker}", "r.rad")
    assert not marker.exists()


def test_unterminated_quote_in_command():
    with pytest.raises(SceneError) as info:
        read_scene_text('!genworm m w "cos(t)\n', "q.rad")
    assert str(info.value) == "q.rad:1: inline command '!genworm m w \"cos(t)': unterminated \" quote"


@pytest.mark.skipif(shutil.which("cat") is None, reason="needs cat")
def test_allow_commands_runs_external_program(tmp_path, fake_generators, capsys):
    part = tmp_path / "part.rad"
    part.write_text("void plastic m 0 0 5 1 1 1 0 0\nm polygon p 0 0 9 0 0 0 1 0 0 0 1 0\n")
    prims = read_scene_text(f"\n!cat {part} | fakemove 1\n", "a.rad", allow_commands=True)
    assert [p.name for p in prims] == ["m", "p"]
    assert prims[1].reals[:3] == (1.0, 1.0, 1.0)
    assert {(p.file, p.line) for p in prims} == {("a.rad", 2)}
    err = capsys.readouterr().err
    assert err.count("warning") == 1 and "a.rad:2: running external program 'cat'" in err
    # an external stage in the middle gets the previous stage's output as .rad text
    prims = read_scene_text("!fakebox m b 2 | cat | fakemove 1", "b.rad", allow_commands=True)
    assert [p.reals[0] for p in prims] == [1.0, 2.0]


def test_allow_commands_reports_failures(tmp_path):
    with pytest.raises(SceneError, match=r"^f\.rad:1: inline command '!no-such-program-x': "
                                         r"cannot execute 'no-such-program-x'"):
        read_scene_text("!no-such-program-x", "f.rad", allow_commands=True)
    with pytest.raises(SceneError, match=r"^f\.rad:1: .*'false' failed with status 1"):
        read_scene_text("!false", "f.rad", allow_commands=True)
    out = read_scene_text("!echo 'void glow g 0 0 4 1 1 1 0' > /dev/stdout", "f.rad",
                          allow_commands=True)
    assert out == [Primitive("void", "glow", "g", (), (), (1.0, 1.0, 1.0, 0.0))]
