"""The tutorial scene read by pyrad equals Radiance's own expansion of it.

Radiance's xform expands inline commands by default (xform.c: ``expand = 1``; ``-c`` would pass
them through), so ``xform scene.rad`` prints every primitive the scene holds, generators run.
Those records are parsed by tests/radtext.py (not by pyrad's reader) and compared number by
number with what pyrad.scene.read_scene_file gives.
"""

from __future__ import annotations

import pytest

from pyrad.generators.registry import INLINE_GENERATORS, inline_generator
from pyrad.scene import Primitive, read_scene_file
from tests.conftest import SCENES
from tests.radtext import RadRecord, assert_same_primitives, parse_rad

GENERATORS = ("genbox", "genworm", "xform")


def as_records(prims: list[Primitive]) -> list[RadRecord]:
    return [RadRecord(p.modifier, p.type, p.name, list(p.strings), list(p.ints), list(p.reals))
            for p in prims]


def require_generators() -> None:
    """Fail (never skip) while a generator the scene uses has no in-process generate()."""
    missing = []
    for name in GENERATORS:
        try:
            generate = inline_generator(name)
        except ImportError as exc:
            missing.append(f"{name} ({exc})")
            continue
        if not callable(generate):
            missing.append(f"{name} (no generate function)")
    if missing:
        pytest.fail("scene.rad needs pyrad generators that are not there yet: "
                    + ", ".join(missing))


@pytest.mark.oracle
def test_scene_equals_radiance_xform_expansion(radiance):
    require_generators()
    expected = parse_rad(radiance.run("xform", "scene.rad", cwd=SCENES).stdout)
    assert not any(isinstance(r, str) for r in expected), "xform left a command unexpanded"
    prims = read_scene_file(SCENES / "scene.rad")
    assert_same_primitives(as_records(prims), expected, rel=1e-9, abs_tol=1e-9)
    # every primitive made by a command carries the line of its '!'
    text = (SCENES / "scene.rad").read_text().splitlines()
    for prim in prims:
        assert prim.file == str(SCENES / "scene.rad")
        first = text[prim.line - 1]
        assert first.startswith("!") or first.split()[:3] == [prim.modifier, prim.type,
                                                              prim.name]


@pytest.mark.oracle
def test_scene_as_printed_gives_the_same_list_with_one_warning(radiance, capsys):
    require_generators()
    expected = parse_rad(radiance.run("xform", "scene.rad", cwd=SCENES).stdout)
    capsys.readouterr()
    prims = read_scene_file(SCENES / "scene_as_printed.rad")
    warnings = capsys.readouterr().err.strip().splitlines()
    assert_same_primitives(as_records(prims), expected, rel=1e-9, abs_tol=1e-9)
    assert len(warnings) == 1, warnings
    assert "scene_as_printed.rad:52: replaced typographic characters" in warnings[0]


@pytest.fixture
def recording_generators(monkeypatch):
    """Stand-ins for genbox/genworm/xform that record their arguments."""
    calls = []
    for name in GENERATORS:
        def generate(argv, input, reader, name=name):
            calls.append((name, list(argv), None if input is None else len(input)))
            return list(input or []) + [Primitive("void", "plastic", f"{name}{len(calls)}")]
        monkeypatch.setitem(INLINE_GENERATORS, name, lambda generate=generate: generate)
    return calls


def test_printed_and_plain_scene_run_the_same_commands(recording_generators, capsys):
    plain = read_scene_file(SCENES / "scene.rad")
    plain_calls = list(recording_generators)
    recording_generators.clear()
    printed = read_scene_file(SCENES / "scene_as_printed.rad")
    assert recording_generators == plain_calls
    assert plain == printed
    assert plain_calls[0] == ("genworm", ["black_matte", "twist",
                                          "cos(2*PI*t)*(1+0.1*cos(30*PI*t))",
                                          "0.06+0.1+0.1*sin(30*PI*t)",
                                          "sin(2*PI*t)*(1+0.1*cos(30*PI*t))", "0.06", "200"],
                              None)
    assert plain_calls[1] == ("xform", ["-s", "1.1", "-t", "2", "0", "2", "-a", "4", "-ry", "90",
                                        "-i", "1"], 1)
    assert plain_calls[-1] == ("xform", ["-t", "-3", "-16.5", "-3"], 1)
    assert [p.name for p in plain[:3]] == ["red_plastic", "steel", "gold"]
    assert len(plain) == 7 + 5 + 3 * 2 + 2
    assert capsys.readouterr().err.count("warning") == 1


@pytest.mark.oracle
def test_scene_without_genworm_equals_radiance(radiance, tmp_path):
    """The genbox | xform lines alone (genworm also needs the .cal engine)."""
    text = (SCENES / "scene.rad").read_text()
    start = text.index("!genworm")
    end = text.index("!genbox")
    path = tmp_path / "no_worm.rad"
    path.write_text(text[:start] + text[end:])
    expected = parse_rad(radiance.run("xform", path.name, cwd=tmp_path).stdout)
    assert_same_primitives(as_records(read_scene_file(path)), expected)
