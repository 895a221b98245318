"""Patterns and textures (colorpict, brightfunc, colorfunc, texfunc) against Radiance's rtrace,
analytic values of the picture interpolation, and bad input.

Oracle scenes put the pattern on a glow (seen directly, -ab 0), so a primary ray's value is the
pattern colour times the glow's colour: what rtrace -ov prints. Radiance runs with RAYPATH
"., pyrad's cal/, Radiance's lib" (the `radiance` fixture), in the directory of the scene.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyrad.errors import SceneError
from pyrad.image import Header, write_picture
from pyrad.render.interaction import Shading
from pyrad.render.plugins import implementation, load_implementations
from pyrad.patterns.calenv import FHUGE, FunctionFrame, ray_variables
from pyrad.patterns.picture import PictureData
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

TOLERANCE = 0.005       # relative, the task's agreement target


# ----- helpers ---------------------------------------------------------------------------------


def unit_directions(n, seed=3):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def make_picture(path, height, width, seed=7, header=None, orientation=None):
    """A small smooth-but-varied test picture (values 0.2..2.2)."""
    rng = np.random.default_rng(seed)
    rgb = (0.2 + 2.0 * rng.random((height, width, 3))).astype(np.float32)
    header = header or Header()
    if orientation:
        header.orientation = orientation
    write_picture(path, rgb, header)
    return rgb


def rtrace(radiance, directory, text, origins, directions, outputs="-ov"):
    (directory / "scene.rad").write_text(text)
    octree = radiance.run("oconv", "scene.rad", cwd=directory).stdout
    (directory / "scene.oct").write_bytes(octree)
    rays = "".join(" ".join(repr(float(x)) for x in (*o, *d)) + "\n"
                   for o, d in zip(origins, directions)).encode()
    out = radiance.run("rtrace", "-h", "-ab", "0", "-dj", "0", "-ds", "0", "-ss", "0",
                       outputs, "-fad", "scene.oct", input=rays, cwd=directory).stdout
    return np.frombuffer(out, np.float64).reshape(len(origins), -1)


def pyrad_context(directory, text):
    scene = compile_scene(read_scene_text(text, str(directory / "scene.rad")))
    return RenderContext(scene, RenderParams.for_rtrace())


def pyrad_values(directory, text, origins, directions):
    ctx = pyrad_context(directory, text)
    return ctx.trace(RayBatch.primary(origins, directions), slots=len(origins))


def assert_close(got, expected, floor=1e-3):
    scale = np.maximum(np.abs(expected), floor * max(np.abs(expected).max(), 1e-30))
    worst = float(np.max(np.abs(got - expected) / scale))
    assert worst <= TOLERANCE, f"worst relative difference {worst:.3g}"
    return worst


def compare_with_rtrace(radiance, directory, monkeypatch, text, origins, directions):
    monkeypatch.chdir(directory)
    expected = rtrace(radiance, directory, text, origins, directions)
    got = pyrad_values(directory, text, origins, directions)
    assert np.isfinite(got).all()
    return assert_close(got, expected)


# ----- rtrace agreement ------------------------------------------------------------------------


PROBE = """
void colorpict probe_image
{n} red green blue probe.hdr angmap.cal u v{transform}
0
0

probe_image glow probe_glow
0
0
4 1 1 1 0

probe_glow source probe_sky
0
0
4 0 0 1 360
"""


@pytest.mark.oracle
@pytest.mark.parametrize("transform", ["", " -rz 90", " -rx 30 -rz -45 -s 3"])
def test_colorpict_light_probe_on_a_source(radiance, tmp_path, monkeypatch, transform):
    make_picture(tmp_path / "probe.hdr", 16, 16)
    directions = unit_directions(3000)
    origins = np.zeros_like(directions)
    text = PROBE.format(transform=transform, n=7 + len(transform.split()))
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text, origins, directions))


POLYGON = """
void colorpict pict
{n} {funcs} pict.hdr pmap.cal pu pv{transform}
0
{reals}

pict glow pict_glow
0
0
4 2 1.5 1 0

pict_glow polygon wall
0
0
12  -2 -2 0   3 -2 0   3 3 0   -2 3 0
"""

PMAP = """
pu = Px * arg(1) + .1;
pv = Py * arg(2) - .05;
half(v) = v / 2;
"""


@pytest.mark.oracle
@pytest.mark.parametrize("funcs,transform,aspect,orientation", [
    ("red green blue", "", None, None),
    ("noop half clip_b", " -s 0.7 -t 0.3 -0.2 0", None, None),
    ("grey red noop", " -rz 30 -t 0.5 0.5 0", "0.8", "+X -Y"),
    ("red green blue", " -mx -t 1 0 0", "1.6", "-Y -X"),
])
def test_colorpict_cal_mapping_on_a_polygon(radiance, tmp_path, monkeypatch, funcs, transform,
                                            aspect, orientation):
    """Coordinates from a .cal file of Px, Py and arg(n), a transform, a non-square picture
    with pixel aspect and scanline order; the polygon reaches well beyond the picture, so
    the edge extrapolation and its harmonic tail are sampled too."""
    header = Header()
    if aspect:
        header.add_line(f"PIXASPECT={aspect}")
    make_picture(tmp_path / "pict.hdr", 6, 9, header=header, orientation=orientation)
    (tmp_path / "pmap.cal").write_text(PMAP)
    text = POLYGON.format(funcs=funcs, transform=transform, reals="2 0.9 1.1",
                          n=7 + len(transform.split()))
    rng = np.random.default_rng(11)
    n = 3000
    targets = np.column_stack([rng.uniform(-1.9, 2.9, n), rng.uniform(-1.9, 2.9, n),
                               np.zeros(n)])
    origins = np.tile([0.4, 0.3, 4.0], (n, 1))
    directions = targets - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text, origins, directions))


SKY_GLOWS = """
skyfunc glow sky_glow
0
0
4 1 1 1 0

sky_glow source sky
0
0
4 0 0 1 180

skyfunc glow ground_glow
0
0
4 1 .8 .5 0

ground_glow source ground
0
0
4 0 0 -1 180
"""


@pytest.mark.oracle
@pytest.mark.parametrize("sky", [["-ang", "35", "-20", "+s"], ["-ang", "60", "40", "-i"],
                                 ["-ang", "20", "100", "-c"], ["-ang", "50", "0", "-u"]])
def test_gensky_skyfunc(radiance, tmp_path, monkeypatch, sky):
    """gensky's own output (brightfunc skyfunc with skybright.cal and its 3 or 7 reals)."""
    text = radiance.run("gensky", *sky).stdout.decode() + SKY_GLOWS
    directions = unit_directions(3000, seed=5)
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text,
                              np.zeros_like(directions), directions))


FUNCS_CAL = """
r = 1.5 + .3*sin(3*Px) + .2*Nx + .1*Dz + arg(1)*.01*Rdot;
g = 1.2 + .25*cos(2*Py + Pz) + .1*Ny*S - .05*Dx + .02*(Tx + Iy + Jz + Kx);
b = .9 + .2*noise3(Px, Py, Pz) + .15*Nz*Dy + arg(2)*.001*T;
br = 1 + .1*Px*Px + .05*(Dx + Ny) + .01*arg(arg(0)) + .001*Ts;
"""

FUNCS_SCENE = """
void colorfunc cf
{n4} r g b funcs.cal{transform}
0
3 2 3 -4

void brightfunc bf
{n2} br funcs.cal{transform}
0
2 1 5

cf glow cf_glow
0
0
4 1 1 1 0

bf glow bf_glow
0
0
4 .8 1 1.2 0

cf_glow sphere ball
0
0
4 0 0 0 1.2

bf_glow polygon floor
0
0
12  -4 -4 -2   4 -4 -2   4 4 -2   -4 4 -2
"""


@pytest.mark.oracle
@pytest.mark.parametrize("transform", ["", " -rx 30 -t 1 0 .5 -s 2", " -my -rz 60"])
def test_colorfunc_and_brightfunc_ray_variables(radiance, tmp_path, monkeypatch, transform):
    """Px Dx Nx Rdot T Ts S Tx Ix.. and arg(n) through the inverse transform."""
    (tmp_path / "funcs.cal").write_text(FUNCS_CAL)
    rng = np.random.default_rng(2)
    n = 2000
    origins = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n),
                               rng.uniform(2, 4, n)])
    targets = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n),
                               rng.uniform(-2, 1, n)])
    directions = targets - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    words = len(transform.split())
    text = FUNCS_SCENE.format(transform=transform, n4=4 + words, n2=2 + words)
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text, origins, directions))


DISTANT_SCENE = """
void brightfunc far
6 EXPR . -rz 90 -s 2
0
0

far glow far_glow
0
0
4 1 1 1 0

far_glow source everywhere
0
0
4 0 0 1 360
"""


@pytest.mark.oracle
def test_distant_source_ray_variables(radiance, tmp_path, monkeypatch):
    """On a distant source P is 0, N is -D, Rdot 1 and T is FHUGE times the scale."""
    expression = "1+.3*Dx+.2*Ny+.1*Nz*Dz+Px+Py+Pz+T*1e-11+Rdot*.05"
    text = DISTANT_SCENE.replace("EXPR", expression)
    directions = unit_directions(500, seed=9)
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text,
                              np.zeros_like(directions), directions))


TEXTURE_SCENE = """
void texfunc bumps
{n} px py pz bumps.cal{transform}
0
1 .3

bumps glow bumpy_glow
0
0
4 1 .5 .25 0

bumpy_glow sphere ball
0
0
4 0 0 0 1

bumpy_glow polygon floor
0
0
12  -4 -4 -2   4 -4 -2   4 4 -2   -4 4 -2
"""

BUMPS_CAL = """
px = arg(1) * sin(4*Px);
py = arg(1) * cos(3*Py) * .5;
pz = .1 * Dx;
"""


def _texture_rays(n=1500):
    rng = np.random.default_rng(4)
    origins = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n),
                               rng.uniform(2.5, 4, n)])
    targets = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n),
                               rng.uniform(-2, 0.5, n)])
    directions = targets - origins
    return origins, directions / np.linalg.norm(directions, axis=1, keepdims=True)


@pytest.mark.oracle
@pytest.mark.parametrize("transform", ["", " -rz 90 -s 3 -t 0 1 0"])
def test_texfunc_perturbation_matches_rtrace_normals(radiance, tmp_path, monkeypatch,
                                                     transform):
    """rtrace -on prints raynormal(): normalize(normal + pert) (turned toward the ray's side
    when the perturbation would flip it). pyrad's texfunc must give the same pert."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bumps.cal").write_text(BUMPS_CAL)
    text = TEXTURE_SCENE.format(transform=transform, n=4 + len(transform.split()))
    origins, directions = _texture_rays()
    expected = rtrace(radiance, tmp_path, text, origins, directions, outputs="-on")
    ctx = pyrad_context(tmp_path, text)
    hits = ctx.tracer.nearest(origins, directions, np.full(len(origins), np.inf))
    hit = hits.hit
    assert hit.mean() > 0.8
    origins, directions, expected = origins[hit], directions[hit], expected[hit]
    shading = Shading(RayBatch.primary(origins, directions), hits.point[hit],
                      hits.normal[hit], hits.t[hit], hits.surface[hit], hits.uv[hit])
    record = next(r for r in ctx.scene.modifiers if r.name == "bumps")
    implementation("texfunc")(record, ctx).apply(ctx, shading)
    normal = shading.normal + shading.pert
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    newdot = -np.einsum("ij,ij->i", normal, directions)
    flip = (newdot > 0) != (shading.rod > 0)
    normal[flip] += 2 * newdot[flip, None] * directions[flip]
    assert np.abs(normal - expected).max() < 1e-5
    # and a glow ignores the perturbation: same values as rtrace
    values = pyrad_values(tmp_path, text, origins, directions)
    assert_close(values, rtrace(radiance, tmp_path, text, origins, directions))


# ----- analytic and unit checks ------------------------------------------------------------------


def test_texfunc_displacement_is_rotated_back_not_scaled():
    """t_func.c: the displacement is multiplied by the forward transform, divided by its
    scale: with -rz 90 -s 5, (1, 0, 0) in function space is (0, 1, 0) in the world."""
    from pyrad.generators.transform import parse_transform
    frame = FunctionFrame.from_transform(parse_transform(["-rz", "90", "-s", "5"]))
    world = frame.to_world(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]))
    assert np.allclose(world, [[0, 1, 0], [0, 0, 2]], atol=1e-12)


def _shading(points, normals, directions, t):
    n = len(points)
    return Shading(RayBatch.primary(np.zeros((n, 3)), directions), np.asarray(points, float),
                   np.asarray(normals, float), np.asarray(t, float), np.zeros(n, np.int64),
                   np.zeros((n, 2)))


def test_ray_variables_in_function_coordinates():
    """A function placed with -t 1 2 3 -s 2 (forward p' = (p + t) 2) sees the world through
    the inverse p = p'/2 - t: lengths halved, S = 1/2, T scaled by S, I = image of x / S."""
    from pyrad.generators.transform import parse_transform
    frame = FunctionFrame.from_transform(parse_transform(["-t", "1", "2", "3", "-s", "2"]))
    # forward: p' = (p + t) * 2, inverse: p = p'/2 - t
    shading = _shading([[4.0, 6.0, 8.0]], [[0, 0, 1.0]], [[0, 0, -1.0]], [3.0])
    v = ray_variables(shading, frame)
    assert np.allclose([v["Px"][0], v["Py"][0], v["Pz"][0]], [1, 1, 1])
    assert v["S"] == pytest.approx(0.5)
    assert v["T"][0] == pytest.approx(1.5)
    assert np.allclose([v["Dx"][0], v["Dy"][0], v["Dz"][0]], [0, 0, -1])
    assert v["Ix"] == pytest.approx(1.0) and v["Tx"] == pytest.approx(-1.0)
    assert v["Rdot"][0] == pytest.approx(1.0)


def test_ray_variables_on_a_distant_source():
    shading = _shading([[1e10, 0, 0]], [[-1.0, 0, 0]], [[1.0, 0, 0]], [np.inf])
    v = ray_variables(shading, FunctionFrame.identity())
    assert (v["Px"][0], v["Py"][0], v["Pz"][0]) == (0.0, 0.0, 0.0)
    assert v["T"][0] == FHUGE and v["Nx"][0] == -1.0


@pytest.mark.parametrize("lookup", [PictureData.lookup, PictureData.lookup_compiled,
                                    PictureData.lookup_numpy],
                         ids=["lookup", "lookup_compiled", "lookup_numpy"])
def test_picture_interpolation_rules(lookup):
    """data.c: pixel k of n at k/(n-1); linear inside and one spacing beyond; harmonic
    taper (2*y1 - y0)/(x - (i-1)) farther out."""
    rgb = np.zeros((2, 3, 3), np.float32)
    rgb[1, :, 0] = [1.0, 2.0, 4.0]       # display row 1 = bottom row of the picture
    rgb[0, :, 0] = [3.0, 3.0, 3.0]       # top row
    data = PictureData.from_picture(rgb, 1.0)
    assert (data.width, data.height) == (1.5, 1.0)
    u = np.array([0.0, 0.75, 1.5, 0.375, 2.25, 3.75, -0.75, -1.5])
    got = lookup(data, u, np.zeros_like(u))[:, 0]
    # x (pixel units) = u / 1.5 * 2: 0, 1, 2, 0.5, 3 (one spacing out: linear), 5 (taper)
    expected = [1.0, 2.0, 4.0, 1.5, 6.0, (2 * 4 - 2) / (5 - 0), 0.0, (2 * 1 - 2) / (0 + 2)]
    assert np.allclose(got, expected)
    top = lookup(data, np.array([0.75]), np.array([1.0]))[0, 0]
    middle = lookup(data, np.array([0.75]), np.array([0.5]))[0, 0]
    assert top == pytest.approx(3.0) and middle == pytest.approx(2.5)


@settings(max_examples=60, deadline=None)
@given(rows=st.integers(1, 7), columns=st.integers(1, 7), aspect=st.floats(0.5, 2.0),
       seed=st.integers(0, 2 ** 32 - 1))
def test_picture_kernel_is_the_numpy_reference(rows, columns, aspect, seed):
    rng = np.random.default_rng(seed)
    data = PictureData.from_picture(rng.random((rows, columns, 3)).astype(np.float32), aspect)
    # inside, on the edges, one spacing beyond and far beyond, on both sides
    u = rng.uniform(-3.0, 3.0, 500) * data.width
    v = rng.uniform(-3.0, 3.0, 500) * data.height
    u[:4], v[:4] = [0.0, data.width, -1e30, 1e30], [data.height, 0.0, 1e30, -1e30]
    # lookup_numpy is the kernel's pure-numpy reference (and is itself held to data.c's
    # rules by test_picture_interpolation_rules)
    np.testing.assert_array_equal(data.lookup_compiled(u, v), data.lookup_numpy(u, v))


def test_picture_lookup_goes_compiled_once_it_pays(monkeypatch):
    """Numpy for the first lookups of a process without compiled kernels (a small picture
    need not import numba), the kernel once enough values were looked up or a kernel module
    is loaded anyway; the same numbers either way."""
    import sys
    from pyrad.patterns import picture as picture_module
    rng = np.random.default_rng(3)
    data = PictureData.from_picture(rng.random((5, 6, 3)).astype(np.float32), 1.0)
    u, v = rng.uniform(-1, 2, 300), rng.uniform(-1, 2, 300)
    calls = []
    monkeypatch.setattr(PictureData, "lookup_compiled",
                        lambda self, a, b: calls.append("compiled") or self.lookup_numpy(a, b))
    for name in picture_module._KERNEL_MODULES:
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.setattr(picture_module, "_numpy_effort", 0)
    monkeypatch.setattr(picture_module, "COMPILED_SWITCH_VALUES", 1000)
    first = data.lookup(u, v)                      # 550 of 1000
    assert calls == []
    second = data.lookup(u, v)                     # 1100: the kernel from now on
    assert calls == ["compiled"]
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first, data.lookup_numpy(u, v))


# ----- bad input ---------------------------------------------------------------------------------


def _glow_scene(modifier_text):
    return modifier_text + """
pat glow g
0
0
4 1 1 1 0

g polygon p
0
0
12 -1 -1 0  1 -1 0  1 1 0  -1 1 0
"""


def _shade_once(tmp_path, text):
    ctx = pyrad_context(tmp_path, text)
    origins = np.array([[0.1, 0.2, 1.0], [0.3, -0.2, 1.0]])
    directions = np.array([[0, 0, -1.0], [0, 0, -1.0]])
    return ctx.trace(RayBatch.primary(origins, directions), slots=2)


@pytest.mark.parametrize("modifier_text,message", [
    ("void brightfunc pat\n2 nothing_here .\n0\n0\n", "undefined"),
    ("void brightfunc pat\n2 Px+ .\n0\n0\n", "bad expression"),
    ("void brightfunc pat\n2 arg(3) .\n0\n2 1 2\n", "missing real argument 3"),
    ("void colorfunc pat\n5 1 1 1 . -rq\n0\n0\n", "bad transform"),
    ("void colorpict pat\n7 red green nofunc pict.hdr . Px Py\n0\n0\n", "nofunc"),
    ("void colorpict pat\n7 red green blue notapicture.hdr . Px Py\n0\n0\n", "bad picture"),
])
def test_bad_modifiers_are_scene_errors_at_the_primitive(tmp_path, monkeypatch, modifier_text,
                                                         message):
    monkeypatch.chdir(tmp_path)
    make_picture(tmp_path / "pict.hdr", 2, 2)
    (tmp_path / "notapicture.hdr").write_text("hello\n")
    text = _glow_scene(modifier_text)
    with pytest.raises(SceneError) as info:
        _shade_once(tmp_path, text)
    assert message in str(info.value)
    assert info.value.file.endswith("scene.rad") and info.value.line == 1


def test_missing_function_file_is_named(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SceneError) as info:
        _shade_once(tmp_path, _glow_scene("void brightfunc pat\n2 x missing.cal\n0\n0\n"))
    assert "missing.cal" in str(info.value)


def test_non_finite_values_leave_the_pattern_out_with_one_warning(tmp_path, monkeypatch,
                                                                  capsys):
    monkeypatch.chdir(tmp_path)
    # overflow outside any library function (those give 0 themselves): inf where Px > .2
    (tmp_path / "bad.cal").write_text("b = 2 + max(Px - .2, 0) * 1e300 * 1e300;\n")
    text = _glow_scene("void brightfunc pat\n2 b bad.cal\n0\n0\n")
    values = _shade_once(tmp_path, text)
    assert np.isfinite(values).all()
    assert np.allclose(values, [[2, 2, 2], [1, 1, 1]])
    err = capsys.readouterr().err
    assert err.count("compute error") == 1


def test_pattern_families_registered():
    load_implementations()
    for name in ("brightfunc", "colorfunc", "texfunc", "colorpict", "brightdata", "colordata"):
        assert implementation(name) is not None
    for name in ("texdata", "colortext", "brighttext"):
        assert implementation(name) is None
    assert math.isfinite(FHUGE)


PLASTIC_SCENE = """
void light sun_light
0
0
3 1000 1000 1000

sun_light source sun
0
0
4 0.3 0.2 1 0.5

void texfunc bumps
{n} px py pz bumps.cal{transform}
0
1 .3

bumps colorfunc tint
4 r g b funcs.cal
0
3 2 3 -4

tint plastic bumpy
0
0
5 .6 .5 .4 {spec} {rough}

bumpy sphere ball
0
0
4 0 0 0 1

bumpy polygon floor
0
0
12  -4 -4 -2   4 -4 -2   4 4 -2   -4 4 -2
"""


@pytest.mark.oracle
@pytest.mark.parametrize("transform,spec,rough", [("", 0, 0), (" -rz 90 -s 3", .04, .1)])
def test_texfunc_and_colorfunc_on_plastic(radiance, tmp_path, monkeypatch, transform, spec,
                                          rough):
    """The perturbation and pattern colour reach pyrad's plastic (pyrad.materials.normal): its
    direct-lit value under a distant source agrees with rtrace."""
    pytest.importorskip("pyrad.materials.normal")
    (tmp_path / "bumps.cal").write_text(BUMPS_CAL)
    (tmp_path / "funcs.cal").write_text(FUNCS_CAL)
    text = PLASTIC_SCENE.format(transform=transform, n=4 + len(transform.split()),
                                spec=spec, rough=rough)
    origins, directions = _texture_rays()
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text, origins, directions))


DATA_SCENE = """
void brightdata bd
5 noop ramp.dat . Px+Py .3{transform}
0
0

void colordata cd
9 red half blue r.dat g.dat b.dat grid.cal gx gy{transform}
0
1 1.5

bd glow bd_glow
0
0
4 1 1 1 0

cd glow cd_glow
0
0
4 1 2 3 0

bd_glow polygon wall
0
0
12  -3 -3 0   3 -3 0   3 3 0   -3 3 0

cd_glow sphere ball
0
0
4 0 0 2 1
"""

GRID_CAL = """
gx = Px * arg(1);
gy = Py - .2;
half(r, g, b) = (r + g) / 2;
"""


def _grid_file(values_seed, uneven):
    rng = np.random.default_rng(values_seed)
    lines = ["# a 2-D grid", "2"]
    lines.append("0 0 4  -1 -.2 .5 1.4" if uneven else "-1.2 1.1 5")
    lines.append("1 -1 3")                      # decreasing, evenly spaced
    count = 4 if uneven else 5
    values = 0.5 + rng.random((count, 3))
    lines += [" ".join(f"{v:.6f}" for v in row) + "  # row" for row in values]
    return "\n".join(lines) + "\n"


@pytest.mark.oracle
@pytest.mark.parametrize("transform", ["", " -rz 30 -s 1.5"])
def test_brightdata_and_colordata(radiance, tmp_path, monkeypatch, transform):
    """1-D (3 dims of expressions: Px+Py and a constant, i.e. 2-D file) and 2-D data files,
    evenly and unevenly spaced, increasing and decreasing, with extrapolation."""
    (tmp_path / "ramp.dat").write_text("2\n-2 2 5\n0 0 3 0 .25 1\n"
                                       + " ".join(str(1 + .1 * k) for k in range(15)) + "\n")
    (tmp_path / "r.dat").write_text(_grid_file(1, uneven=True))
    (tmp_path / "g.dat").write_text(_grid_file(2, uneven=True))
    (tmp_path / "b.dat").write_text(_grid_file(3, uneven=True))
    (tmp_path / "grid.cal").write_text(GRID_CAL)
    words = len(transform.split())
    text = DATA_SCENE.format(transform=transform).replace("\n5 noop", f"\n{5 + words} noop")
    text = text.replace("\n9 red", f"\n{9 + words} red")
    origins, directions = _texture_rays()
    origins[:, 2] += 2
    print(compare_with_rtrace(radiance, tmp_path, monkeypatch, text, origins, directions))


def test_data_file_interpolation_uneven_and_decreasing():
    from pyrad.patterns.data import parse_data_file
    data = parse_data_file("1\n0 0 4  3 2 0 -1\n10 20 40 50 # comment\n", "t.dat")
    got = data.lookup([np.array([3.0, 2.5, 1.0, -0.5, 0.0])])
    assert np.allclose(got, [10, 15, 30, 45, 40])
    with pytest.raises(SceneError, match="unexpected EOF"):
        parse_data_file("1\n0 1 3\n1 2\n", "t.dat")
    with pytest.raises(SceneError, match="not monotonic"):
        parse_data_file("1\n0 0 3 0 2 1\n1 2 3\n", "t.dat")
