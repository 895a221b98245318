"""Views against Radiance's vwrays (the oracle), Radiance's aspect fitting, and view files."""

from __future__ import annotations

import numpy as np
import pytest

from pyrad.errors import PyradError, UsageError
from pyrad.render.view import View, fit_resolution, parse_view_words

from conftest import SCENES

VIEWS = [
    "-vtv -vp 8 2.5 -1.5 -vd -8 -2.5 1.5 -vu 0 1 0 -vh 60 -vv 40",
    "-vtv -vp 1 2 3 -vd 0 0 -1 -vu 0 1 0 -vh 45 -vv 30 -vs 0.2 -vl -0.1 -vo 0.5",
    "-vtl -vp 0 0 5 -vd 0 0 -1 -vu 0 1 0 -vh 4 -vv 3 -vo 1",
    "-vta -vp 0 1 0 -vd 0 1 0 -vu 0 0 1 -vh 360 -vv 360",
    "-vta -vp 0 0 0 -vd 1 0 0 -vu 0 0 1 -vh 180 -vv 120",
    "-vth -vp 0 0 0 -vd 0 0 1 -vu 0 1 0 -vh 180 -vv 180",
    "-vts -vp 0 0 0 -vd 0 -1 0 -vu 0 0 1 -vh 200 -vv 150",
    "-vtc -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 360 -vv 90",
]


def _pixel_centres(xres: int, yres: int):
    """Image positions in vwrays' order: scanlines from the top, pixels left to right."""
    rows = (yres - 1 - np.arange(yres) + 0.5) / yres
    cols = (np.arange(xres) + 0.5) / xres
    y, x = np.meshgrid(rows, cols, indexing="ij")
    return x.ravel(), y.ravel()


@pytest.mark.oracle
@pytest.mark.parametrize("options", VIEWS)
def test_rays_match_vwrays(radiance, options):
    words = options.split()
    size = radiance.run("vwrays", *words, "-x", "24", "-y", "18", "-d").stdout.split()
    xres, yres = int(size[1]), int(size[3])
    raw = radiance.run("vwrays", *words, "-x", "24", "-y", "18", "-ff").stdout
    expected = np.frombuffer(raw, dtype=np.float32).reshape(-1, 6).astype(np.float64)
    assert expected.shape[0] == xres * yres

    view = parse_view_words(words).prepared()
    origins, directions, maxdist = view.rays(*_pixel_centres(xres, yres))
    valid = maxdist >= 0
    # vwrays writes a zero direction where a fisheye has no ray.
    assert np.array_equal(valid, np.abs(expected[:, 3:]).sum(axis=1) > 0)
    np.testing.assert_allclose(origins[valid], expected[valid, :3], atol=2e-5, rtol=1e-5)
    np.testing.assert_allclose(directions[valid], expected[valid, 3:], atol=2e-6)


@pytest.mark.oracle
@pytest.mark.parametrize("options", VIEWS)
@pytest.mark.parametrize("xres,yres", [(800, 800), (640, 480), (100, 900)])
def test_resolution_fitting_matches_vwrays(radiance, options, xres, yres):
    words = options.split()
    out = radiance.run("vwrays", *words, "-x", str(xres), "-y", str(yres), "-d").stdout.split()
    aspect = parse_view_words(words).prepared().aspect
    assert fit_resolution(aspect, xres, yres, 1.0)[:2] == (int(out[1]), int(out[3]))


def test_tutorial_view_800_gives_800x504():
    view = View()
    view.update_from_file(str(SCENES / "camera.vp"))
    assert fit_resolution(view.prepared().aspect, 800, 800, 1.0)[:2] == (800, 504)


def test_view_file_and_picture_header(tmp_path):
    vf = tmp_path / "v.vp"
    vf.write_text("rpict -vth -vp 1 2 3 -vd 0 1 0 -vh 170 -x 10\n")
    view = View()
    view.update_from_file(str(vf))
    assert view.type == "h" and list(view.vp) == [1, 2, 3] and view.horiz == 170
    pic = tmp_path / "p.hdr"
    pic.write_bytes(b"#?RADIANCE\nVIEW= -vtl -vh 3 -vv 2\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n")
    view = View()
    view.update_from_file(str(pic))
    assert view.type == "l" and view.horiz == 3 and view.vert == 2


def test_option_string_round_trips():
    view = parse_view_words(VIEWS[1].split())
    again = View()
    assert again.update_from_string(view.option_string()) == 10
    assert again.option_string() == view.option_string()


@pytest.mark.parametrize("options,message", [
    ("-vtv -vh 180", "illegal horizontal view size"),
    ("-vtv -vd 0 0 0", "zero view direction"),
    ("-vtv -vd 0 0 1 -vu 0 0 1", "view up parallel to view direction"),
    ("-vth -vv 190", "illegal vertical view size"),
    ("-vtv -vo 2 -va 1", "illegal fore/aft clipping plane"),
])
def test_bad_views_are_rejected_with_radiance_messages(options, message):
    with pytest.raises(PyradError, match=message):
        parse_view_words(options.split()).prepared()


@pytest.mark.parametrize("options", ["-vtx", "-vp 1 2", "-vh abc", "-vf /no/such/file"])
def test_bad_view_options(options):
    with pytest.raises((UsageError, PyradError)):
        parse_view_words(options.split())
