"""pyrad oconv: modifier resolution, errors with file:line, compiled scene round trip."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pyrad.errors import PyradError, SceneError
from pyrad.scene import compiled
from pyrad.scene.compile import compile_scene
from pyrad.scene.compiled import load, save
from pyrad.scene.primitive import Primitive

from conftest import SCENES, run_pyrad


def P(mod, type_, name, strings=(), reals=(), line=1, file="s.rad"):
    return Primitive(mod, type_, name, tuple(strings), (), tuple(map(float, reals)), file, line)


PLASTIC = (0.5, 0.5, 0.5, 0, 0)
SQUARE = (0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)


def test_latest_definition_before_use_wins():
    prims = [P("void", "plastic", "m", reals=PLASTIC, line=1),
             P("m", "polygon", "a", reals=SQUARE, line=5),
             P("void", "metal", "m", reals=PLASTIC, line=9),
             P("m", "polygon", "b", reals=SQUARE, line=13)]
    scene = compile_scene(prims)
    mods = scene.surface_modifier
    assert [scene.modifiers[i].type for i in mods] == ["plastic", "metal"]


def test_modifier_chain_resolved_to_indices():
    prims = [P("void", "brightfunc", "pat", ["f", "."], line=1),
             P("pat", "plastic", "m", reals=PLASTIC, line=4),
             P("m", "sphere", "s", reals=(0, 0, 0, 1), line=8)]
    scene = compile_scene(prims)
    m = scene.modifiers[scene.surface_modifier[0]]
    assert m.name == "m" and scene.modifiers[m.modifier].name == "pat"
    assert scene.modifiers[m.modifier].modifier == -1


def test_undefined_modifier_names_file_and_line():
    prims = [P("void", "plastic", "m", reals=PLASTIC, line=1),
             P("nosuch", "sphere", "s", reals=(0, 0, 0, 1), line=42)]
    with pytest.raises(SceneError, match=r"^s.rad:42: undefined modifier 'nosuch'"):
        compile_scene(prims)


def test_modifier_defined_after_use_is_undefined():
    prims = [P("m", "sphere", "s", reals=(0, 0, 0, 1), line=3),
             P("void", "plastic", "m", reals=PLASTIC, line=7)]
    with pytest.raises(SceneError, match=r"^s.rad:3: undefined modifier 'm'"):
        compile_scene(prims)


def test_surface_is_not_a_modifier():
    prims = [P("void", "plastic", "m", reals=PLASTIC),
             P("m", "sphere", "ball", reals=(0, 0, 0, 1), line=2),
             P("ball", "sphere", "s2", reals=(0, 0, 0, 1), line=3)]
    with pytest.raises(SceneError, match=r"s.rad:3: undefined modifier 'ball'"):
        compile_scene(prims)


def test_alias_copies_and_inherits():
    prims = [P("void", "brightfunc", "pat", ["f", "."]),
             P("void", "plastic", "m", reals=PLASTIC),
             P("inherit", "alias", "same", ["m"], line=3),
             P("pat", "alias", "patterned", ["m"], line=4),
             P("same", "sphere", "s1", reals=(0, 0, 0, 1)),
             P("patterned", "sphere", "s2", reals=(0, 0, 0, 1))]
    scene = compile_scene(prims)
    same, patterned = (scene.modifiers[i] for i in scene.surface_modifier)
    assert same.type == patterned.type == "plastic"
    assert same.modifier == -1 and scene.modifiers[patterned.modifier].name == "pat"
    assert same.alias_of == patterned.alias_of == 1
    assert same.reals == list(PLASTIC)


def test_alias_of_unknown_or_surface_is_bad_reference():
    prims = [P("void", "plastic", "m", reals=PLASTIC),
             P("m", "sphere", "ball", reals=(0, 0, 0, 1)),
             P("inherit", "alias", "x", ["ball"], line=9)]
    with pytest.raises(SceneError, match=r"s.rad:9: bad reference 'ball'"):
        compile_scene(prims)


def test_inherit_outside_alias():
    with pytest.raises(SceneError, match="s.rad:2: inappropriate use of 'inherit'"):
        compile_scene([P("inherit", "sphere", "s", reals=(0, 0, 0, 1), line=2)])


def test_mixture_references_resolved_at_definition():
    prims = [P("void", "plastic", "a", reals=PLASTIC),
             P("void", "mixfunc", "mix", ["a", "void", "0.5", "."], line=2),
             P("void", "metal", "a", reals=PLASTIC)]
    scene = compile_scene(prims)
    assert scene.modifiers[1].refs == {0: 0, 1: -1}
    bad = [P("void", "mixfunc", "mix", ["a", "void", "0.5", "."], line=6)]
    with pytest.raises(SceneError, match="s.rad:6: undefined modifier 'a'"):
        compile_scene(bad)


def test_files_resolved_or_error_with_location(tmp_path, monkeypatch):
    (tmp_path / "my.cal").write_text("f = 1;\n")
    monkeypatch.chdir(tmp_path)
    good = [P("void", "brightfunc", "b", ["f", "my.cal"])]
    scene = compile_scene(good)
    assert Path(scene.modifiers[0].paths[1]).resolve() == (tmp_path / "my.cal").resolve()
    bad = [P("void", "colorpict", "p", ["r", "g", "b", "missing.hdr", ".", "u", "v"], line=8)]
    with pytest.raises(SceneError, match="s.rad:8: cannot find picture 'missing.hdr'"):
        compile_scene(bad)


def test_polygons_triangulated_and_checked(capsys):
    prims = [P("void", "plastic", "m", reals=PLASTIC),
             P("m", "polygon", "sq", reals=SQUARE),
             P("m", "polygon", "closed", reals=SQUARE + (0, 0, 0), line=5),     # repeat
             P("m", "polygon", "flat", reals=(0, 0, 0, 1, 1, 1, 2, 2, 2), line=9),
             P("m", "polygon", "L", line=12, reals=(0, 0, 5, 2, 0, 5, 2, 1, 5, 1, 1, 5,
                                                    1, 2, 5, 0, 2, 5))]
    scene = compile_scene(prims)
    err = capsys.readouterr().err
    assert "s.rad:9: zero area, dropped (flat)" in err
    v, t = scene.vertices.astype(float), scene.triangles
    area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]),
                                axis=1)
    per_surface = np.bincount(scene.triangle_surface, weights=area, minlength=4)
    assert np.allclose(per_surface, [1, 1, 0, 3])
    assert np.allclose(scene.triangle_normal, [0, 0, 1])


def test_quadrics_normalized_as_radiance(capsys):
    prims = [P("void", "plastic", "m", reals=PLASTIC),
             P("m", "sphere", "neg", reals=(0, 0, 0, -2)),
             P("m", "cone", "c", reals=(0, 0, 0, 0, 0, 1, 1, 0.5)),
             P("m", "cone", "bad", reals=(0, 0, 0, 0, 0, 1, 1, -1), line=3),
             P("m", "tube", "t", reals=(0, 0, 0, 1, 0, 0, 0.2)),
             P("m", "ring", "r", reals=(0, 0, 0, 0, 0, 2, 1, 0.5)),
             P("m", "source", "sun", reals=(0, 0, 2, 0.5))]
    scene = compile_scene(prims)
    err = capsys.readouterr().err
    assert "negative radius (neg)" in err and "s.rad:3: illegal radii, dropped (bad)" in err
    assert scene.sphere_radius.tolist() == [2.0] and scene.sphere_inward.tolist() == [True]
    assert scene.cone_inward.tolist() == [False, True]
    assert scene.cone_r0.tolist() == [1.0, 0.2] and scene.cone_r1.tolist() == [0.5, 0.2]
    assert scene.ring_normal.tolist() == [[0, 0, 1]] and scene.ring_r0.tolist() == [0.5]
    assert scene.source_direction.tolist() == [[0, 0, 1]]
    assert scene.bounds == ([-2.0, -2.0, -2.0], [2.0, 2.0, 2.0])


def _sample_scene():
    prims = [P("void", "plastic", "m", reals=PLASTIC, line=1),
             P("m", "polygon", "sq", reals=SQUARE, line=5),
             P("m", "sphere", "ball", reals=(1, 2, 3, 0.5), line=9, file="other.rad")]
    return compile_scene(prims, info={"command": "test"})


def test_save_load_round_trip(tmp_path):
    scene = _sample_scene()
    path = tmp_path / "s.oct"
    save(scene, path)
    back = load(path)
    for name in compiled.ARRAYS:
        assert np.array_equal(back.arrays[name], scene.arrays[name]), name
        assert back.arrays[name].dtype == np.dtype(compiled.ARRAYS[name][0])
    assert back.modifiers == scene.modifiers
    assert [back.surface_name(i) for i in range(2)] == ["sq", "ball"]
    assert back.surface_where(1) == "other.rad:9"
    assert back.bounds == scene.bounds and back.info == {"command": "test"}


def test_load_rejects_foreign_stale_and_truncated(tmp_path):
    octree = tmp_path / "r.oct"
    octree.write_bytes(b"#?RADIANCE\noconv s.rad\nFORMAT=Radiance_octree\n\n\x00\x01")
    with pytest.raises(PyradError, match="this is a Radiance octree; make it with pyrad oconv"):
        load(octree)
    picture = tmp_path / "p.hdr"
    picture.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n")
    with pytest.raises(PyradError, match="Radiance file"):
        load(picture)
    other = tmp_path / "x.oct"
    other.write_bytes(b"hello world\n")
    with pytest.raises(PyradError, match="not a compiled scene"):
        load(other)
    good = tmp_path / "g.oct"
    save(_sample_scene(), good)
    data = good.read_bytes()
    old = tmp_path / "old.oct"
    old.write_bytes(data.replace(b"FORMAT_VERSION=2", b"FORMAT_VERSION=1", 1))
    with pytest.raises(PyradError, match="older pyrad .* run pyrad oconv on it again"):
        load(old)
    first_format = tmp_path / "first.oct"        # format 1 had no Radiance header
    first_format.write_bytes(b"#?PYRAD_SCENE\nFORMAT_VERSION=1 META_BYTES=2\n{}")
    with pytest.raises(PyradError, match="older pyrad .* run pyrad oconv on it again"):
        load(first_format)
    short = tmp_path / "short.oct"
    short.write_bytes(data[:-40])
    with pytest.raises(PyradError, match="truncated"):
        load(short)


RAD = """void plastic red
0
0
5 .7 .1 .1 .06 .1

red polygon floor
0
0
12 -5 -5 0  5 -5 0  5 5 0  -5 5 0

red sphere ball
0
0
4 0 0 1 1
"""


def test_cli_reads_files_and_stdin(tmp_path):
    (tmp_path / "a.rad").write_text(RAD)
    out = run_pyrad("oconv", "a.rad", cwd=tmp_path, check=True)
    (tmp_path / "a.oct").write_bytes(out.stdout)
    scene = load(tmp_path / "a.oct")
    assert scene.surface_count == 2 and len(scene.triangles) == 2
    piped = run_pyrad("oconv", "-", input=RAD.encode(), cwd=tmp_path, check=True)
    assert load_bytes(piped.stdout).surface_count == 2


def load_bytes(data):
    return compiled.scene_from_buffer(data)


def test_cli_extends_with_i_and_checks_b(tmp_path):
    (tmp_path / "a.rad").write_text(RAD)
    (tmp_path / "b.rad").write_text("red sphere ball2\n0\n0\n4 3 3 3 1\n")
    (tmp_path / "a.oct").write_bytes(run_pyrad("oconv", "a.rad", cwd=tmp_path,
                                               check=True).stdout)
    out = run_pyrad("oconv", "-i", "a.oct", "b.rad", cwd=tmp_path, check=True)
    scene = load_bytes(out.stdout)
    assert scene.surface_count == 3 and scene.sphere_radius.tolist() == [1, 1]
    assert scene.surface_name(2) == "ball2"
    bad = run_pyrad("oconv", "-b", "0", "0", "0", "1", "a.rad", cwd=tmp_path)
    assert bad.returncode == 1 and b"boundary does not encompass scene" in bad.stderr
    ok = run_pyrad("oconv", "-b", "-10", "-10", "-10", "20", "-f", "-w", "a.rad", cwd=tmp_path)
    assert ok.returncode == 0 and ok.stderr == b""
    both = run_pyrad("oconv", "-i", "a.oct", "-b", "0", "0", "0", "1", cwd=tmp_path)
    assert both.returncode == 2 and b"only one of '-b' or '-i'" in both.stderr
    warned = run_pyrad("oconv", "-r", "1024", "-n", "8", "a.rad", cwd=tmp_path)
    assert warned.returncode == 0 and b"BVH" in warned.stderr
    unknown = run_pyrad("oconv", "-q", "a.rad", cwd=tmp_path)
    assert unknown.returncode == 2 and b"unknown option '-q'" in unknown.stderr


def test_cli_errors_are_one_line(tmp_path):
    (tmp_path / "bad.rad").write_text(RAD.replace("5 .7 .1 .1 .06 .1", "4 .7 .1 .1 .06"))
    result = run_pyrad("oconv", "bad.rad", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stderr.decode().strip() == (
        "pyrad oconv: error: bad.rad:1: plastic needs 5 real arguments, got 4 ('red')")


@pytest.mark.oracle
@pytest.mark.parametrize("text,ok", [
    (RAD, True),
    (RAD.replace("red sphere", "blue sphere"), False),                 # undefined modifier
    (RAD + "red plastik x\n0\n0\n0\n", False),                         # unknown type
    (RAD + "void plastic red\n0\n0\n5 1 1 1 0 0\nred sphere b\n0\n0\n4 0 0 0 1\n", True),
    (RAD + "red polygon p\n0\n0\n10 0 0 0 1 0 0 1 1 0 1\n", False),   # bad polygon count
    (RAD + "inherit alias red2 red\nred2 sphere b\n0\n0\n4 0 0 0 1\n", True),
    (RAD + "inherit alias r3 floor\n", False),                          # surface aliased
])
def test_accepts_and_rejects_what_radiance_oconv_does(radiance, tmp_path, text, ok):
    (tmp_path / "s.rad").write_text(text)
    theirs = radiance.run("oconv", "s.rad", cwd=tmp_path, check=False)
    ours = run_pyrad("oconv", "s.rad", cwd=tmp_path)
    assert (theirs.returncode == 0) == ok
    assert (ours.returncode == 0) == ok, ours.stderr


@pytest.mark.oracle
def test_bounds_inside_radiance_cube(radiance, tmp_path):
    (tmp_path / "s.rad").write_text(RAD)
    octree = radiance.run("oconv", "s.rad", cwd=tmp_path).stdout
    (tmp_path / "s.oct").write_bytes(octree)
    cube = [float(w) for w in radiance.run("getinfo", "-d", "s.oct", cwd=tmp_path)
            .stdout.split()[-4:]]
    scene = load_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path, check=True).stdout)
    low, high = map(np.array, scene.bounds)
    assert (low >= np.array(cube[:3])).all() and (high <= np.array(cube[:3]) + cube[3]).all()
    assert math.isclose((high - low).max(), cube[3], rel_tol=1e-3)
    our_oct = tmp_path / "ours.oct"
    our_oct.write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path, check=True).stdout)
    with pytest.raises(PyradError, match="Radiance octree"):
        load(tmp_path / "s.oct")


@pytest.mark.oracle
def test_tutorial_scene_compiles(radiance):
    """scenes/scene.rad compiles; its surfaces, counted by type, are those Radiance's own
    expansion of the scene (xform with no transform runs the inline commands) has."""
    from collections import Counter

    from pyrad.scene.reader import read_scene_text

    result = run_pyrad("oconv", "scene.rad", cwd=SCENES)
    assert result.returncode == 0, result.stderr.decode()
    scene = load_bytes(result.stdout)
    expanded = radiance.run("xform", "scene.rad", cwd=SCENES).stdout.decode()
    theirs = Counter(p.type for p in read_scene_text(expanded, "expanded.rad"))
    ours = Counter(compiled.SURFACE_TYPES[t] for t in scene.surface_type)
    assert ours == Counter({k: v for k, v in theirs.items() if k in compiled.SURFACE_TYPES})
    assert len(scene.sphere_radius) == theirs["sphere"] and len(scene.source_direction) == 1
    assert len(scene.triangles) >= 2 * theirs["polygon"]
