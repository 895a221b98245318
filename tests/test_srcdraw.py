"""Small light sources drawn into rpict's picture (pyrad.render.srcdraw, Radiance's drawsources)
against Radiance's rpict, and the geometry it rests on (viewloc, polygon clipping)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import pyrad.commands.rpict as rpict_command
from pyrad.cli import run_command
from pyrad.image import read_picture
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.srcdraw import (SourceDrawer, clip_box, polygon_area, source_drawer,
                                  view_location)
from pyrad.render.view import parse_view_words
from pyrad.scene.compile import compile_scene
from pyrad.scene.compiled import save
from pyrad.scene.reader import read_scene_file, read_scene_text

from conftest import SCENES

# A 0.5-degree sun in a uniform sky glow (the glow is no source: radius 0 on a 360 source
# makes it a SKIP source that is never drawn, it is 0.05 rad and more).
SUN_SCENE = """
void light sunmat 0 0 3 1000 900 800
sunmat source sun 0 0 4 0.1 1 0.15 0.5
void glow bgm 0 0 4 0.2 0.3 0.4 0
bgm source sky 0 0 4 0 0 1 360
"""

# Small local sources before a glowing wall: a sphere, a square, a sphere hidden by an opaque
# square, and a sphere whose centre is a pixel centre (the pixel sample sees it: Radiance
# then scales the pixel by its coverage instead of blending). View VIEW_V at 80x60.
LOCAL_SCENE = """
void light bulb 0 0 3 500 400 300
bulb sphere ball 0 0 4 0.31 10 0.17 0.05
void light panel 0 0 3 200 300 400
panel polygon square 0 0 12  -1.03 10 -0.52  -0.95 10 -0.52  -0.95 10 -0.44  -1.03 10 -0.44
void glow bgm 0 0 4 0.2 0.3 0.4 0
bgm polygon wall 0 0 12  -50 20 -50  50 20 -50  50 20 50  -50 20 50
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon blocker 0 0 12 0.8 9 0.8  1.0 9 0.8   1.0 9 1.0  0.8 9 1.0
void light bulb2 0 0 3 500 500 500
bulb2 sphere ball2 0 0 4 1 10 1 0.05
void light bulb3 0 0 3 300 600 200
bulb3 sphere ball3 0 0 4 {cx} 10 {cz} 0.035
"""
VIEW_V = "-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 40 -vv 30".split()
SUN_VIEWS = {
    "v": "-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 60 -vv 60",
    "h": "-vth -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 180 -vv 180",
    "a": "-vta -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 360 -vv 360",
    "c": "-vtc -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 360 -vv 100",
    "s": "-vts -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 220 -vv 160",
    "shifted": "-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 60 -vv 60 -vo 0.5 -vs 0.1 -vl -0.2",
}


def _pixel_centre_point(x: int, y: int, hres: int, vres: int) -> tuple[float, float]:
    """World x, z at y = 10 of pixel (x, y)'s centre in VIEW_V (hres x vres)."""
    hn, vn = 2 * math.tan(math.radians(20)), 2 * math.tan(math.radians(15))
    return (10 * hn * ((x + 0.5) / hres - 0.5), 10 * vn * ((y + 0.5) / vres - 0.5))


def _local_scene_text() -> str:
    cx, cz = _pixel_centre_point(20, 40, 80, 60)
    return LOCAL_SCENE.format(cx=f"{cx:.9f}", cz=f"{cz:.9f}")


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    base = tmp_path_factory.mktemp("srcdraw")
    made = {}
    for name, text in (("sun", SUN_SCENE), ("local", _local_scene_text())):
        rad = base / f"{name}.rad"
        rad.write_text(text)
        poct = base / f"{name}.poct"
        save(compile_scene(read_scene_text(text, str(rad))), poct)
        made[name] = (poct, rad)
    return made


def _radiance_rpict(radiance, rad: Path, args: list[str], out: Path) -> np.ndarray:
    octree = rad.with_suffix(".oct")
    if not octree.exists():
        octree.write_bytes(radiance.run("oconv", rad.name, cwd=rad.parent).stdout)
    out.write_bytes(radiance.run("rpict", *args, octree.name, cwd=rad.parent).stdout)
    return read_picture(out)[0]


def _pyrad_rpict(poct: Path, args: list[str], out: Path) -> np.ndarray:
    out.unlink(missing_ok=True)
    assert run_command("rpict", [*args, "-o", str(out), str(poct)]) == 0
    return read_picture(out)[0]


def _bright_window(picture: np.ndarray, level: float, margin: int = 2):
    """The rows and columns around every pixel brighter than level."""
    spots = np.argwhere(picture.max(axis=2) > level)
    assert len(spots), "no source is seen"
    (y0, x0), (y1, x1) = spots.min(axis=0) - margin, spots.max(axis=0) + margin + 1
    return slice(max(y0, 0), y1), slice(max(x0, 0), x1)


def _assert_same_pixels(got: np.ndarray, expected: np.ndarray, rel: float = 0.01) -> None:
    """Every pixel within RGBE precision (1%), and the same total energy."""
    assert got.shape == expected.shape
    tolerance = rel * np.maximum(np.abs(got), np.abs(expected)) + 1e-4
    bad = np.argwhere((np.abs(got - expected) > tolerance).any(axis=2))
    assert len(bad) == 0, f"pixels differ at {bad[:8].tolist()}"
    assert got.sum() == pytest.approx(expected.sum(), rel=1e-3)


def _without_drawing(monkeypatch):
    monkeypatch.setattr(rpict_command, "source_drawer", lambda *args, **kw: None)


# ---------------------------------------------------------------------------------------------
# against Radiance's rpict
@pytest.mark.oracle
@pytest.mark.parametrize("vtype", list(SUN_VIEWS))
@pytest.mark.parametrize("ps", ["1", "4"])
def test_small_distant_source_drawn_as_radiance_draws_it(radiance, scenes, tmp_path, vtype, ps,
                                                         monkeypatch):
    poct, rad = scenes["sun"]
    args = [*SUN_VIEWS[vtype].split(), "-x", "100", "-y", "100", "-u-", "-pj", "0", "-ps", ps]
    expected = _radiance_rpict(radiance, rad, args, tmp_path / "radiance.hdr")
    got = _pyrad_rpict(poct, args, tmp_path / "pyrad.hdr")
    _assert_same_pixels(got, expected)
    rows, cols = _bright_window(expected, 1.0)
    # partial coverage: the sun's pixels are between the sky and the sun's radiance
    assert 1.0 < expected[rows, cols].max() < 1000.0
    _without_drawing(monkeypatch)
    undrawn = _pyrad_rpict(poct, args, tmp_path / "undrawn.hdr")
    window = (slice(None), slice(None))
    assert abs(undrawn[window].sum() - expected[window].sum()) > 10.0     # drawing matters


@pytest.mark.oracle
@pytest.mark.parametrize("ps", ["1", "4"])
def test_small_local_sources_drawn_as_radiance_draws_them(radiance, scenes, tmp_path, ps):
    """Sphere and polygon lights, one occluded, one hit by its pixel's sample; also -z."""
    poct, rad = scenes["local"]
    args = [*VIEW_V, "-x", "80", "-y", "60", "-u-", "-pj", "0", "-ps", ps]
    expected = _radiance_rpict(radiance, rad, [*args, "-z", "radiance.z"],
                               tmp_path / "radiance.hdr")
    got = _pyrad_rpict(poct, [*args, "-z", str(tmp_path / "pyrad.z")], tmp_path / "pyrad.hdr")
    _assert_same_pixels(got, expected)
    z_expected = np.fromfile(rad.parent / "radiance.z", np.float32)
    z_got = np.fromfile(tmp_path / "pyrad.z", np.float32)
    drawn = z_expected < 19.0                       # the wall is 20 away: drawn sources
    # with -ps 4 Radiance's sampler interpolates distances from drawn ones (see srcdraw)
    np.testing.assert_allclose(z_got[drawn], z_expected[drawn], rtol=1e-5 if ps == "1" else 2e-3)
    np.testing.assert_allclose(z_got, z_expected, rtol=1e-2)   # -ps 4 interpolates the rest
    (rad.parent / "radiance.z").unlink()
    assert drawn.sum() >= 4                         # drawn sources set their distance
    # the pixel whose sample sees the small sphere keeps its colour, scaled by coverage
    pixel = expected[60 - 1 - 40, 20]               # rows run top first
    assert 30.0 < pixel[1] < 600.0 * 0.99 and pixel[1] / pixel[0] == pytest.approx(2, rel=0.02)
    # the sphere behind the blocker is not drawn: its pixels are the blocker's
    hidden = _pixel_of(1.0, 1.0, 80, 60)
    assert expected[hidden].max() < 1.0 and got[hidden].max() < 1.0


def _pixel_of(x: float, z: float, hres: int, vres: int) -> tuple[int, int]:
    hn, vn = 2 * math.tan(math.radians(20)), 2 * math.tan(math.radians(15))
    px = int((x / 10 / hn + 0.5) * hres)
    py = int((z / 10 / vn + 0.5) * vres)
    return vres - 1 - py, px


@pytest.mark.oracle
def test_jittered_default_sampling_gives_radiances_energy_near_sources(radiance, scenes,
                                                                       tmp_path):
    """Default -pj 0.67 -ps 4: the energy in a window around each source agrees."""
    poct, rad = scenes["local"]
    args = [*VIEW_V, "-x", "160", "-y", "120", "-u-"]
    expected = _radiance_rpict(radiance, rad, args, tmp_path / "radiance.hdr")
    got = _pyrad_rpict(poct, args, tmp_path / "pyrad.hdr")
    for x, z in ((0.31, 0.17), (-0.99, -0.48)):
        row, col = _pixel_of(x, z, 160, 120)
        window = (slice(row - 3, row + 4), slice(col - 3, col + 4))
        assert expected[window].max() > 20.0
        assert got[window].sum() == pytest.approx(expected[window].sum(), rel=0.02)


@pytest.mark.oracle
def test_no_source_drawn_with_dv_off(radiance, scenes, tmp_path, monkeypatch):
    """-dv-: Radiance draws nothing, and sources are black to the eye rays."""
    poct, rad = scenes["local"]
    args = [*VIEW_V, "-x", "80", "-y", "60", "-u-", "-pj", "0", "-ps", "1", "-dv-"]
    expected = _radiance_rpict(radiance, rad, args, tmp_path / "radiance.hdr")
    got = _pyrad_rpict(poct, args, tmp_path / "pyrad.hdr")
    _assert_same_pixels(got, expected)
    assert expected.max() < 1.0                     # only the wall's glow and black sources
    _without_drawing(monkeypatch)
    undrawn = _pyrad_rpict(poct, args, tmp_path / "undrawn.hdr")
    np.testing.assert_array_equal(undrawn, got)


def test_first_computed_scanline_is_never_drawn(scenes):
    """Radiance draws each bar below a sampled scanline: the top scanline never gets drawn."""
    poct, _ = scenes["sun"]
    from pyrad.scene.compiled import load
    ctx = RenderContext(load(poct), RenderParams.for_rpict())
    # the sun in the top row of a 60-degree view 40 pixels high: 29.4 degrees above its axis
    sun = np.array([0.1, 1.0, 0.15]) / np.linalg.norm([0.1, 1.0, 0.15])
    level = np.array([sun[0], sun[1], 0.0]) / np.linalg.norm(sun[:2])
    below = math.atan2(sun[2], np.linalg.norm(sun[:2])) - math.radians(29.4)
    vd = math.cos(below) * level + math.sin(below) * np.array([0.0, 0.0, 1.0])
    view = parse_view_words(["-vtv", "-vp", "0", "0", "0", "-vu", "0", "0", "1", "-vh", "60",
                             "-vv", "60", "-vd", *map(str, vd)])
    drawer = SourceDrawer(ctx, view.prepared(), 40, 40, 1)
    assert len(drawer.sources) == 1 and drawer.sources[0].outline[:, 1].min() > 0.975
    rgb = np.ones((40, 40, 3))
    drawer.draw(rgb, 0)
    np.testing.assert_array_equal(rgb, 1.0)
    drawer = SourceDrawer(ctx, view.prepared(), 40, 40, 1, first_row=-1)    # one row more
    drawer.draw(rgb, 0)
    assert rgb.max() > 1.5                   # drawn once the row is below the first one
    drawer_recovering = SourceDrawer(ctx, view.prepared(), 100, 100, 1, first_row=5)
    assert list(drawer_recovering._bands(0, 93))[0] == (93, 1)
    assert list(drawer_recovering._bands(0, 99)) == []      # rows from the first one up


# ---------------------------------------------------------------------------------------------
# the tutorial scene
@pytest.fixture(scope="module")
def tutorial(tmp_path_factory):
    poct = tmp_path_factory.mktemp("tutorial") / "scene.poct"
    save(compile_scene(read_scene_file(SCENES / "scene.rad")), poct)
    return poct


def test_tutorial_view_draws_nothing(tutorial):
    """camera.vp looks away from the 2-degree sun, so drawsources draws nothing there: the
    steel ball's reflection of the sun is the metal's own (mirror ray, direct highlight);
    Radiance draws sources seen directly or as virtual sources of mirror/prism relays only."""
    from pyrad.scene.compiled import load
    ctx = RenderContext(load(tutorial), RenderParams.for_rpict())
    view = parse_view_words(["-vf", str(SCENES / "camera.vp")]).prepared()
    sun = ctx.sources.sources[0].shape
    assert sun.sloc @ view.vdir < 0.0               # behind the camera
    for ps in (1, 4, 16):
        assert SourceDrawer(ctx, view, 800, 533, ps).sources == []


@pytest.mark.oracle
def test_tutorial_sun_seen_directly_matches_radiance(radiance, tutorial, tmp_path):
    """Looking at the tutorial's 2-degree sun (about 2 pixels wide): drawn with -ps 4."""
    args = "-vtv -vp 0 3 0 -vd 1 1 1 -vu 0 1 0 -vh 60 -vv 60 -x 64 -y 64 -pj 0 -ps 4".split()
    octree = tmp_path / "scene.oct"
    octree.write_bytes(radiance.run("oconv", "scene.rad", cwd=SCENES).stdout)
    out = tmp_path / "radiance.hdr"
    out.write_bytes(radiance.run("rpict", *args, str(octree), cwd=SCENES).stdout)
    expected = read_picture(out)[0]
    got = _pyrad_rpict(tutorial, args, tmp_path / "pyrad.hdr")
    rows, cols = _bright_window(expected, 100.0)
    assert expected[rows, cols].max() < 10000.0     # partly covered pixels: drawn
    np.testing.assert_allclose(got[rows, cols], expected[rows, cols], rtol=0.01, atol=1e-3)


# ---------------------------------------------------------------------------------------------
# geometry
@settings(max_examples=40, deadline=None)
@given(vtype=st.sampled_from(["v", "l", "h", "a", "c", "s"]),
       x=st.floats(0.05, 0.95), y=st.floats(0.05, 0.95), t=st.floats(0.5, 30.0))
def test_view_location_inverts_view_rays(vtype, x, y, t):
    view = parse_view_words(
        f"-vt{vtype} -vp 1 2 3 -vd 0.3 1 -0.2 -vu 0 0 1 -vh {60 if vtype in 'vl' else 170}"
        f" -vv {50 if vtype in 'vl' else 150} -vs 0.05 -vl -0.03".split()).prepared()
    origin, direction, maxdist = view.rays(np.array([x]), np.array([y]))
    if maxdist[0] < 0:
        return                                       # a fisheye corner: no ray
    ip, good = view_location(view, origin + t * direction)
    assert good[0]
    assert ip[0, 0] == pytest.approx(x, abs=1e-7) and ip[0, 1] == pytest.approx(y, abs=1e-7)


def test_view_location_rejects_points_behind_and_outside():
    view = parse_view_words("-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 40 -vv 30".split()).prepared()
    _, good = view_location(view, np.array([[0, -5, 0], [0, 5, 0], [10, 5, 0], [0, 0, 0]]))
    assert good.tolist() == [False, True, False, False]


@settings(max_examples=60, deadline=None)
@given(angle=st.floats(0, math.pi), cx=st.floats(0.3, 0.7), cy=st.floats(0.3, 0.7),
       size=st.floats(0.01, 0.14))
def test_pixel_pieces_add_up_to_the_polygon(angle, cx, cy, size):
    """A rotated square clipped to every pixel of a 20x20 grid: the pieces' areas sum to its
    area, and a pixel fully inside gets area 1/400."""
    c, s = math.cos(angle), math.sin(angle)
    corners = np.array([[cx + size * (c * a - s * b), cy + size * (s * a + c * b)]
                        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    xs, ys = np.meshgrid(np.arange(20), np.arange(20))
    xs, ys = xs.ravel(), ys.ravel()
    n = len(xs)
    pieces, count = clip_box(np.broadcast_to(corners, (n, 4, 2)).copy(), np.full(n, 4),
                             xs / 20, (xs + 1) / 20, ys / 20, (ys + 1) / 20)
    area = polygon_area(pieces, count)
    assert area.sum() == pytest.approx(4 * size * size, rel=1e-9)
    assert area.max() <= 1 / 400 + 1e-12


def test_dv_off_makes_no_drawer(scenes):
    from pyrad.scene.compiled import load
    params = RenderParams.for_rpict()
    params.direct_visible = False
    ctx = RenderContext(load(scenes["sun"][0]), params)
    view = parse_view_words(SUN_VIEWS["v"].split()).prepared()
    assert source_drawer(ctx, view, 100, 100, 4) is None


def test_bars_are_radiances(scenes):
    """_bands gives render()'s bars: ypos = top - k*ystep, the last one ending at row 0."""
    from pyrad.scene.compiled import load
    ctx = RenderContext(load(scenes["sun"][0]), RenderParams.for_rpict())
    view = parse_view_words(SUN_VIEWS["v"].split()).prepared()
    for vres, ps in ((100, 4), (37, 7), (10, 1), (5, 16)):
        drawer = SourceDrawer(ctx, view, 100, vres, ps)
        step = (ps * 99 + 70) // 140
        expected = []                           # rpict.c's loop, step by step
        ypos = vres - 1 - step
        while ypos > -step:
            if ypos < 0:
                step += ypos
                ypos = 0
            expected.append((ypos, step))
            ypos -= step
        assert list(drawer._bands(0, vres - 2)) == expected
