"""Every type oconv accepts is one the renderer traces or shades; the rest are refused by name.

Radiance's scene language has 53 types (pyrad/scene/types.py TYPES). pyrad's renderer traces
every surface type but instance and mesh, and shades the materials and patterns that have a
model (pyrad.render.plugins.implementation). The rule (issue 14): oconv accepts a type
only where that means it is rendered; otherwise it refuses it with one line naming the type,
the primitive and its file:line, before any rendering starts:
* instance and mesh are refused wherever they appear (Radiance's oconv would load them);
* a modifier without a model is refused once a surface uses it (its modifier chain, an
  illum's alternate). Defined and never used, it is accepted: Radiance accepts it too and it
  changes nothing (material libraries define many), so it is "rendered" as Radiance does.
Until the refusal moved to oconv, such a modifier was refused only when a ray first hit it
("not supported by pyrad's renderer yet" in the middle of a render, or never, when no ray
happened to), and instances and meshes were silently left out of the picture.

The walk below makes, for every registered type, a scene whose one ray (0 0 -5 -> +z) meets
a surface of that type, or a sphere using a modifier of that type, compiles it as oconv does
and traces the ray. It fails on a type that is accepted but not traced or shaded, and on a
refusal that does not name the type and file:line.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from pyrad.errors import SceneError
from pyrad.render.integrator import RenderContext
from pyrad.render.plugins import implementation, refuse_unrendered
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.compiled import SURFACE_TYPES
from pyrad.scene.reader import read_scene_text
from pyrad.scene.types import TYPES, VOLUME

from conftest import run_pyrad

PLASTIC = "void plastic m 0 0 5 .5 .5 .5 0 0"
LAMP = "void light lamp 0 0 3 10 10 10\nlamp sphere bulb 0 0 4 0 -3 -3 .5"
USED = "x sphere s 0 0 4 0 0 0 1"              # the surface using the modifier under test
CAL = "r1(r,g,b) = r; g1(r,g,b) = g; b1(r,g,b) = b; noop(v) = v; u = Px; v = Py;\n"

SURFACE_ARGS = {
    "sphere": "0 0 4 0 0 0 1", "bubble": "0 0 4 0 0 0 1",
    "polygon": "0 0 12 -1 -1 0 1 -1 0 1 1 0 -1 1 0",
    "cone": "0 0 8 -1 0 0 1 0 0 1 .5", "cup": "0 0 8 -1 0 0 1 0 0 1 .5",
    "cylinder": "0 0 7 -1 0 0 1 0 0 1", "tube": "0 0 7 -1 0 0 1 0 0 1",
    "ring": "0 0 8 0 0 0 0 0 1 0 1", "instance": "1 o.oct 0 0", "mesh": "1 m.rtm 0 0",
}
MODIFIER_ARGS = {
    "plastic": "0 0 5 .5 .5 .5 0 0", "metal": "0 0 5 .5 .5 .5 0 0",
    "trans": "0 0 7 .5 .5 .5 0 0 .5 .5", "dielectric": "0 0 5 .9 .9 .9 1.5 0",
    "interface": "0 0 8 .9 .9 .9 1.5 1 1 1 1", "glass": "0 0 3 .9 .9 .9",
    "light": "0 0 3 1 1 1", "glow": "0 0 4 1 1 1 0", "spotlight": "0 0 7 1 1 1 30 0 0 -1",
    "illum": "1 m 0 3 1 1 1", "mirror": "0 0 3 .5 .5 .5", "mist": "0 0 0",
    "antimatter": "1 m 0 0",
    "plastic2": "4 1 0 0 . 0 6 .5 .5 .5 0 .1 .1", "metal2": "4 1 0 0 . 0 6 .5 .5 .5 0 .1 .1",
    "trans2": "4 1 0 0 . 0 8 .5 .5 .5 0 .1 .1 .5 .5",
    "ashik2": "4 1 0 0 . 0 8 .5 .5 .5 .1 .1 .1 10 10",
    "plasfunc": "2 1 . 0 4 .5 .5 .5 0", "metfunc": "2 1 . 0 4 .5 .5 .5 0",
    "transfunc": "2 1 . 0 6 .5 .5 .5 0 .5 .5",
    "BRTDfunc": "10 0 0 0 0 0 0 0 0 0 . 0 9 0 0 0 0 0 0 0 0 0",
    "plasdata": "4 noop d.dat f.cal Px 0 4 .5 .5 .5 0",
    "metdata": "4 noop d.dat f.cal Px 0 4 .5 .5 .5 0",
    "transdata": "4 noop d.dat f.cal Px 0 6 .5 .5 .5 0 .5 .5",
    "BSDF": "6 0 b.xml 0 0 1 . 0 0", "aBSDF": "5 b.xml 0 0 1 . 0 0",
    "prism1": "5 1 0 0 1 . 0 0", "prism2": "9 1 0 0 1 1 0 0 1 . 0 0",
    # patterns and textures (they modify the plastic the sphere uses)
    "texfunc": "4 0 0 0 . 0 0", "texdata": "8 noop noop noop d.dat d.dat d.dat f.cal Px 0 0",
    "colorfunc": "4 1 1 1 . 0 0", "brightfunc": "2 1 . 0 0",
    "colordata": "8 noop noop noop d.dat d.dat d.dat f.cal Px 0 0",
    "brightdata": "4 noop d.dat f.cal Px 0 0", "colorpict": "7 r1 g1 b1 p.hdr f.cal u v 0 0",
    "probeseq": "7 r1 g1 b1 s.seq f.cal u v 0 1 1",
    "probesource": "1 s.txt 0 3 0 0 1",
    "colortext": "2 f.fnt t.txt 0 15 0 0 0 1 0 0 0 1 0 1 1 1 0 0 0",
    "brighttext": "2 f.fnt t.txt 0 11 0 0 0 1 0 0 0 1 0 1 0",
    # mixtures (the sphere's own modifier)
    "mixfunc": "4 m void .5 . 0 0", "mixdata": "6 m void noop d.dat f.cal Px 0 0",
    "mixpict": "7 m void r1 p.hdr f.cal u v 0 0",
    "mixtext": "4 m void f.fnt t.txt 0 9 0 0 0 1 0 0 0 1 0",
}


def example(type_name: str) -> str:
    """A scene whose ray meets the type: as the surface hit, or the modifier of that surface."""
    info = TYPES[type_name]
    if type_name == "source":
        return f"{LAMP}\nlamp source x 0 0 4 0 0 1 10\n"
    if type_name == "alias":
        return f"{LAMP}\n{PLASTIC}\nvoid alias x m\n{USED}\n"
    if info.is_surface or info.kind == VOLUME:
        return f"{LAMP}\n{PLASTIC}\nm {type_name} x {SURFACE_ARGS[type_name]}\n"
    definition = f"void {type_name} x {MODIFIER_ARGS[type_name]}"
    if info.kind in ("pattern", "texture"):
        return f"{LAMP}\n{PLASTIC}\n{definition}\nx plastic y 0 0 5 .5 .5 .5 0 0\n" \
               f"{USED.replace('x sphere', 'y sphere')}\n"
    return f"{LAMP}\n{PLASTIC}\n{definition}\n{USED}\n"


def renderer_has(type_name: str) -> bool:
    """Whether pyrad's renderer traces (surfaces) or shades (modifiers) the type."""
    info = TYPES[type_name]
    if info.is_surface or info.kind == VOLUME:
        return type_name in SURFACE_TYPES and info.kind != VOLUME
    return type_name == "alias" or implementation(type_name) is not None


def oconv(text: str):
    """What pyrad oconv does with scene text: compile it, refuse what is not rendered."""
    scene = compile_scene(read_scene_text(text, "s.rad"))
    refuse_unrendered(scene)
    return scene


@pytest.fixture
def scene_dir(tmp_path, monkeypatch):
    """The files the examples name: a .cal file, a 1-D data file, a picture; stand-ins for
    the files only refused types name (font, text, BSDF, octree, mesh)."""
    from pyrad.image import write_picture
    (tmp_path / "f.cal").write_text(CAL)
    (tmp_path / "d.dat").write_text("1\n-10 10 3\n1 1 1\n")
    write_picture(tmp_path / "p.hdr", np.full((4, 4, 3), 0.5, np.float32))
    (tmp_path / "s.seq").write_text("0 0 0 p.hdr\n1 0 0 p.hdr\n")
    (tmp_path / "s.txt").write_text("0 0 0 1 1 1\n1 0 0 .5 .5 .5\n")
    for name in ("f.fnt", "t.txt", "b.xml", "o.oct", "m.rtm"):
        (tmp_path / name).write_text("stand-in\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_registered_type_has_an_example():
    shown = set(SURFACE_ARGS) | set(MODIFIER_ARGS) | {"source", "alias"}
    assert shown == set(TYPES)


@pytest.mark.parametrize("type_name", sorted(TYPES))
def test_accepted_types_are_rendered_and_the_rest_refused_by_name(scene_dir, type_name):
    text = example(type_name)
    try:
        scene = oconv(text)
    except SceneError as exc:
        assert not renderer_has(type_name), f"{type_name} is rendered but oconv refused it"
        assert re.match(rf"s\.rad:\d+: {type_name} 'x'", str(exc)), str(exc)
        return
    assert renderer_has(type_name), f"oconv accepted {type_name}, which is not rendered"
    ctx = RenderContext(scene, RenderParams.for_rtrace())
    origin, direction = np.array([[0.0, 0, -5]]), np.array([[0.0, 0, 1]])
    if type_name != "source":           # the ray meets the example's surface
        hit = ctx.tracer.nearest(origin, direction)
        assert scene.surface_name(int(hit.surface[0])) in ("x", "s")
    value = ctx.trace(RayBatch.primary(origin, direction))
    assert np.isfinite(value).all()


def test_unused_definitions_of_unrendered_types_are_accepted(scene_dir):
    """A material library's definitions that no surface uses change nothing, in Radiance and
    in pyrad: they are accepted."""
    unused = "\n".join(f"void {name} x{k} {MODIFIER_ARGS[name]}"
                       for k, name in enumerate(sorted(MODIFIER_ARGS))
                       if not renderer_has(name) and name not in ("illum", "antimatter"))
    scene = oconv(f"{PLASTIC}\n{unused}\nm sphere s 0 0 4 0 0 0 1\n")
    assert scene.surface_count == 1


INSTANCE_SCENE = """void plastic red 0 0 5 .7 .1 .1 0 0
red instance car 1 car.oct 0 0
"""
MESH_SCENE = """void plastic red 0 0 5 .7 .1 .1 0 0
red mesh figure 1 figure.rtm 0 0
"""
CAR = "void plastic blue 0 0 5 .1 .1 .7 0 0\nblue sphere body 0 0 4 0 0 0 1\n"
FIGURE_OBJ = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n"


@pytest.mark.oracle
def test_instances_are_refused_where_radiance_renders_them(radiance, tmp_path):
    """Radiance traces the instance (the ray hits the car at distance 4); pyrad's oconv,
    which cannot place octrees, refuses it by name (it used to drop it: rtrace -oL gave
    1e10, the ray seeing nothing)."""
    (tmp_path / "car.rad").write_text(CAR)
    (tmp_path / "car.oct").write_bytes(radiance.run("oconv", "car.rad", cwd=tmp_path).stdout)
    (tmp_path / "s.rad").write_text(INSTANCE_SCENE)
    (tmp_path / "s.oct").write_bytes(radiance.run("oconv", "s.rad", cwd=tmp_path).stdout)
    theirs = radiance.run("rtrace", "-h", "-oL", "s.oct", input=b"0 0 -5 0 0 1\n",
                          cwd=tmp_path).stdout.split()
    assert float(theirs[0]) == pytest.approx(4.0)
    ours = run_pyrad("oconv", "s.rad", cwd=tmp_path)
    assert ours.returncode == 1 and ours.stdout == b""
    assert ours.stderr.decode().strip() == (
        "pyrad oconv: error: s.rad:2: instance 'car': instances (octrees placed in the scene) "
        "are not supported by pyrad yet")


@pytest.mark.oracle
def test_meshes_are_refused_where_radiance_renders_them(radiance, tmp_path):
    (tmp_path / "figure.obj").write_text(FIGURE_OBJ)
    radiance.run("obj2mesh", "figure.obj", "figure.rtm", cwd=tmp_path)
    (tmp_path / "s.rad").write_text(MESH_SCENE)
    (tmp_path / "s.oct").write_bytes(radiance.run("oconv", "s.rad", cwd=tmp_path).stdout)
    theirs = radiance.run("rtrace", "-h", "-oL", "s.oct", input=b"0 0 -5 0 0 1\n",
                          cwd=tmp_path).stdout.split()
    assert float(theirs[0]) == pytest.approx(5.0)
    ours = run_pyrad("oconv", "s.rad", cwd=tmp_path)
    assert ours.returncode == 1
    assert ours.stderr.decode().strip() == (
        "pyrad oconv: error: s.rad:2: mesh 'figure': meshes (Radiance's compiled triangle "
        "meshes) are not supported by pyrad yet")
    # the other ways to compile a scene refuse them too
    from pyrad.api import load_scene
    with pytest.raises(SceneError, match="mesh 'figure'"):
        load_scene(tmp_path / "s.rad")
    xformed = run_pyrad("xform", "-t", "1", "0", "0", "s.rad", cwd=tmp_path, check=True)
    piped = run_pyrad("oconv", "-", input=xformed.stdout, cwd=tmp_path)
    assert "mesh 'figure'" in piped.stderr.decode() and piped.returncode == 1
