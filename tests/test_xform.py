"""xform against Radiance's xform: arrays, mirrors, -I, -n/-m, every transformable type."""

import pytest

from conftest import run_pyrad
from radtext import assert_same_primitives, parse_rad

MIXED = """
void plastic red 0 0 5 .7 .1 .1 .06 .1
void light bright 0 0 3 100 100 100
void glow halo 0 0 4 1 1 1 2.5
void spotlight spot 0 0 7 10 10 10 30 0 0 -1
void dielectric glassy 0 0 5 .9 .8 .7 1.52 0
void interface inter 0 0 8 .9 .9 .9 1.3 .8 .8 .8 1.5
void colorpict pict 9 red green blue earth.hdr picture.cal u v -s 2 0 0
void texfunc wavy 6 dx dy dz wave.cal -rz 10 0 0
void mixfunc mix 4 red void mx mix.cal 0 0
void mist fog 1 lightsrc 0 3 .1 .2 .3
void brighttext label 2 helvet.fnt Hello 0 12 0 0 0 1 0 0 0 0 -1 .25 .3 .4
red sphere ball 0 0 4 1 2 3 .5
red bubble bub 0 0 4 0 0 0 1
red cone c1 0 0 8 0 0 0 0 0 1 .5 .2
red cup c2 0 0 8 1 1 1 2 2 2 .3 .1
red cylinder cyl 0 0 7 0 0 0 1 0 0 .1
red tube tb 0 0 7 0 0 0 0 1 0 .2
red ring rg 0 0 8 0 0 1 0 0 1 .1 .5
red polygon poly 0 0 12 0 0 0 1 0 0 1 1 0 0 1 0
bright source sun 0 0 4 .3 .4 .5 .5
red instance inst 1 thing.oct 0 0
red mesh msh 5 thing.rtm -t 1 0 0 0 0
red alias red2 red
"""

CASES = [
    "-t 1 2 3",
    "-rx 30 -ry -45 -rz 10 -s 2.5",
    "-mx", "-my -t 1 0 0", "-mz -mx",
    "-I", "-I -mx",
    "-n pre -m newmat -s .5",
    "-a 3 -t 2 0 0 -a 2 -ry 90 -i 2",
    "-n base -a 2 -rz 45 -a 3 -mx -t 1 0 0",
    "-s 1.1 -t 2 0 2 -a 4 -ry 90 -i 1",
    "-i 3 -rz 30 -t 1 0 0",
    "-n x -n y -a 2 -rz 45",
]


@pytest.fixture
def mixed_file(tmp_path):
    path = tmp_path / "mixed.rad"
    path.write_text(MIXED)
    return path


@pytest.mark.oracle
@pytest.mark.parametrize("args", CASES)
def test_xform_file_matches_radiance(radiance, mixed_file, args):
    expected = radiance.run("xform", *args.split(), mixed_file.name, cwd=mixed_file.parent).stdout
    got = run_pyrad("xform", *args.split(), mixed_file.name, cwd=mixed_file.parent, check=True)
    assert_same_primitives(got.stdout, expected)


TUTORIAL = [
    ('genworm black_matte twist "cos(2*PI*t)*(1+0.1*cos(30*PI*t))" "0.06+0.1+0.1*sin(30*PI*t)" '
     '"sin(2*PI*t)*(1+0.1*cos(30*PI*t))" "0.06" 200', "-s 1.1 -t 2 0 2 -a 4 -ry 90 -i 1"),
    ("genbox gray_plastic pedestal_top 8 0.5 8 -r 0.08", "-t -4 -0.5 -4"),
    ("genbox gray_plastic pedestal_shaft 6 16 6", "-t -3 -16.5 -3"),
]


@pytest.mark.oracle
@pytest.mark.parametrize("gen,xf", TUTORIAL, ids=["worm", "top", "shaft"])
def test_tutorial_pipelines(radiance, gen, xf):
    """The tutorial scene's three command lines: xform input = Radiance's generator output, so
    this checks xform alone (the generators are checked in their own tests)."""
    stage1 = radiance.shell(gen)
    expected = radiance.shell(f"xform {xf}", input=stage1)
    from pyrad.generators.xform import generate
    from pyrad.scene.reader import READER, read_scene_text
    from pyrad.scene.writer import format_primitive
    prims = generate(xf.split(), read_scene_text(stage1.decode(), "<stage1>"), READER)
    assert_same_primitives("".join(map(format_primitive, prims)), expected)


@pytest.mark.oracle
def test_argfile(radiance, tmp_path, mixed_file):
    (tmp_path / "args").write_text("# two placements\n-t 1 0 0\n-n named -ry 90\n\n-mx -s 2\n")
    expected = radiance.run("xform", "-f", "args", "mixed.rad", cwd=tmp_path).stdout
    got = run_pyrad("xform", "-f", "args", "mixed.rad", cwd=tmp_path, check=True).stdout
    assert_same_primitives(got, expected)


@pytest.mark.oracle
def test_stdin_and_unexpanded_commands(radiance, tmp_path):
    text = b"!genbox m b 1 1 1\nm sphere s 0 0 4 0 0 0 1\n"
    expected = radiance.run("xform", "-c", "-t", "1", "0", "0", input=text).stdout
    expected = expected.replace(str(radiance.bindir / "xform").encode(), b"xform")
    got = run_pyrad("xform", "-c", "-t", "1", "0", "0", input=text, check=True).stdout
    records = parse_rad(got)
    assert records[0] == "!genbox m b 1 1 1 | xform -e -t 1 0 0"
    assert_same_primitives(got, expected)
    expected = radiance.run("xform", "-rz", "20", input=text).stdout
    got = run_pyrad("xform", "-rz", "20", input=text, check=True).stdout
    assert_same_primitives(got, expected)


def test_errors_name_the_problem(tmp_path):
    (tmp_path / "odd.rad").write_text("m weird w 0 0 0\n")
    r = run_pyrad("xform", "-t", "1", "0", "0", "odd.rad", cwd=tmp_path)
    assert r.returncode == 1 and b'"weird"' in r.stderr and b"Traceback" not in r.stderr
    (tmp_path / "bad.rad").write_text("m sphere s 0 0 3 1 2 3\n")
    r = run_pyrad("xform", "-t", "1", "0", "0", "bad.rad", cwd=tmp_path)
    assert r.returncode == 1 and b'bad sphere "s"' in r.stderr
    for args in (["-t", "1", "0"], ["-a", "0", "-t", "1", "0", "0"], ["-q"]):
        r = run_pyrad("xform", *args, "bad.rad", cwd=tmp_path)
        assert r.returncode == 2 and b"Traceback" not in r.stderr


def test_array_names_and_positions():
    from pyrad.generators.xform import generate
    from pyrad.scene.primitive import Primitive
    from pyrad.scene.reader import READER
    ball = [Primitive("m", "sphere", "s", (), (), (0.0, 0.0, 0.0, 1.0))]
    out = generate("-a 3 -t 2 0 0 -a 2 -t 0 5 0".split(), ball, READER)
    assert [p.name for p in out] == ["a0.0.s", "a0.1.s", "a1.0.s", "a1.1.s", "a2.0.s", "a2.1.s"]
    assert [p.reals[:2] for p in out] == [(0, 0), (0, 5), (2, 0), (2, 5), (4, 0), (4, 5)]


QUOTED = """# two cars, as test/renders' porsches.rad names them
void plastic "red paint" 0 0 5 .7 .1 .1 0 0
# the body
"red paint" sphere 'porsche body' 0 0 4 0 0 0 1
void plastic 'say "hi"' 0 0 5 .5 .5 .5 0 0
'say "hi"' ring "the ring" 0 0 8 0 0 2 0 0 1 0 1
void plastic plain 0 0 5 .5 .5 .5 0 0
inherit alias "plain copy" plain
# end
"""


def _comments(text: bytes) -> list[str]:
    """The comment lines, with xform's own '# xform ...' lines (one a copy, naming the program
    as it was called) reduced to their options."""
    lines = [line for line in text.decode().splitlines() if line.startswith("#")]
    return [line.split("xform", 1)[1] if "xform -" in line else line for line in lines]


@pytest.mark.oracle
@pytest.mark.parametrize("args", ["-t 1 0 0", "-n car -a 2 -t 1 0 0", "-c -s 2"])
def test_xform_quotes_names_and_keeps_comments_as_radiance(radiance, tmp_path, args):
    """Names with blanks or quotes are written quoted (Radiance's fputword), so the output
    reads back, and every comment is copied for every copy, where it was."""
    (tmp_path / "cars.rad").write_text(QUOTED)
    expected = radiance.run("xform", *args.split(), "cars.rad", cwd=tmp_path).stdout
    got = run_pyrad("xform", *args.split(), "cars.rad", cwd=tmp_path, check=True).stdout
    assert_same_primitives(got, expected)
    assert _comments(got) == _comments(expected)
    assert len(_comments(got)) >= 3
    (tmp_path / "out.rad").write_bytes(got)
    radiance.run("oconv", "out.rad", cwd=tmp_path)         # Radiance reads it back
    run_pyrad("oconv", "out.rad", cwd=tmp_path, check=True)


def test_xform_quotes_an_alias_target_with_blanks(tmp_path):
    """Radiance's xform writes an alias's target unquoted ('red paint' reads back as two
    words); pyrad quotes it like every other word, so its output reads back."""
    (tmp_path / "a.rad").write_text(QUOTED + 'inherit alias "red copy" "red paint"\n')
    got = run_pyrad("xform", "-t", "1", "0", "0", "a.rad", cwd=tmp_path, check=True).stdout
    assert b'inherit alias "red copy" "red paint"' in got
    run_pyrad("oconv", "-", input=got, cwd=tmp_path, check=True)
