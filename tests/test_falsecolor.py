"""`pyrad falsecolor` and pyrad.falsecolor against Radiance's falsecolor.

The independent truth is Radiance's own px test output, tests/data/radiance_px/false.hdr: its
`falsecolor -s 2e5 -log 5 -i test.hdr`. pyrad's picture area must give every pixel the same
colour within 8-bit rounding, and the legend strip the same size, position and colours (its text
is drawn with pyrad's own font, so text pixels are left out). Other options are checked against
the palette formulas and contour definitions of falsecolor.pl, evaluated here independently.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import run_pyrad

PX = Path(__file__).parent / "data" / "radiance_px"
LEGEND_WIDTH = 100


def display_levels(rgb: np.ndarray) -> np.ndarray:
    """8-bit display values (gamma 2.2, as ximage shows falsecolor's output)."""
    return np.round(np.clip(rgb, 0, 1) ** (1 / 2.2) * 255)


def is_text(rgb: np.ndarray) -> np.ndarray:
    """Pixels of legend text or its shadow: white or black."""
    return (rgb.min(axis=-1) > 0.9) | (rgb.max(axis=-1) < 0.02)


@pytest.fixture(scope="module")
def radiance_false():
    from pyrad.image import read_picture

    return read_picture(PX / "false.hdr")[0]


@pytest.fixture(scope="module")
def pyrad_false(tmp_path_factory):
    from pyrad.image import read_picture

    out = tmp_path_factory.mktemp("falsecolor") / "false.hdr"
    result = run_pyrad("falsecolor", "-s", "2e5", "-log", "5", "-i", PX / "test.hdr", "-o", out)
    assert result.returncode == 0, result.stderr.decode()
    return read_picture(out)[0]


def test_size_is_radiances(radiance_false, pyrad_false):
    assert pyrad_false.shape == radiance_false.shape == (544, 644, 3)


def test_picture_area_is_radiances_colour_for_colour(radiance_false, pyrad_false):
    ours, theirs = pyrad_false[:, LEGEND_WIDTH:], radiance_false[:, LEGEND_WIDTH:]
    assert np.abs(display_levels(ours) - display_levels(theirs)).max() <= 1
    # in fact bit for bit: both are the palette's value rounded to RGBE
    assert np.array_equal(ours, theirs)


def test_legend_strip_has_radiances_extent_and_colours(radiance_false, pyrad_false):
    ours, theirs = pyrad_false[:, :LEGEND_WIDTH], radiance_false[:, :LEGEND_WIDTH]
    column = LEGEND_WIDTH - 1

    def extent(legend):
        rows = np.flatnonzero(legend[:, column].max(axis=1) > 0.02)
        return rows.min(), rows.max()

    assert extent(ours) == extent(theirs) == (318, 543)

    def dominant(legend):
        """Each row's most common colour (the strip's; text covers less of a row)."""
        levels = display_levels(legend).astype(np.int64)
        keys = levels[..., 0] * 65536 + levels[..., 1] * 256 + levels[..., 2]
        return np.array([np.bincount(row).argmax() for row in keys])

    strip = slice(318, 544)
    mine, radiances = dominant(ours[strip]), dominant(theirs[strip])
    text_keys = {0, 255 * 65536 + 255 * 256 + 255}
    rows = [k for k in range(len(mine)) if mine[k] not in text_keys and
            radiances[k] not in text_keys]
    assert len(rows) > 200
    differing = [k for k in rows if mine[k] != radiances[k]]
    # rows where a long label covers most of the strip (the fonts differ) may differ
    assert len(differing) <= 6, differing


def test_legend_numbers_are_falsecolors():
    from pyrad.image.falsecolor import FalseColorSettings, legend_values

    # the labels of Radiance's false.hdr (-s 2e5 -log 5), and falsecolor's defaults
    assert legend_values(FalseColorSettings(scale=2e5, decades=5)) == [
        "200000", "47427.474", "11246.826", "2667.042", "632.455", "149.978", "35.565",
        "8.433", "2"]
    assert legend_values(FalseColorSettings()) == ["1000", "875", "750", "625", "500", "375",
                                                   "250", "125", "0"]
    assert legend_values(FalseColorSettings(contour="lines", ndivs=4, scale=10)) == [
        "10", "7.5", "5", "2.5"]


def _def_palette(x: float) -> tuple[float, float, float]:
    """falsecolor.pl's def_red/grn/blu written out for one value: 23 samples 0.0454545 apart."""
    from pyrad.image import falsecolor as fc

    tables = (fc._DEF_RED, fc._DEF_GRN, fc._DEF_BLU)
    pos = x / 0.0454545 + 1
    out = []
    for table in tables:
        if pos <= 1:
            out.append(table[0])
        elif pos >= 23:
            out.append(table[22])
        else:
            i = int(np.floor(pos))
            out.append((i + 1 - pos) * table[i - 1] + (pos - i) * table[i])
    return tuple(min(max(c, 0.0), 1.0) for c in out)


def test_linear_mapping_and_multiplier_follow_the_formula():
    import pyrad

    luminance = np.array([0.0, 0.5, 2.0, 5.0, 9.0, 20.0])      # W/sr/m2 in a grey picture
    picture = np.repeat(luminance[None, :, None], 3, axis=2).astype(np.float32)
    mapped = pyrad.falsecolor(picture, scale=10, mult=1.0, legend=False)
    for k, value in enumerate(luminance):
        assert mapped[0, k] == pytest.approx(_def_palette(value / 10), abs=1e-6)


def test_exposure_is_divided_out():
    import pyrad
    from pyrad.image.header import Header

    picture = np.full((4, 4, 3), 2.0, dtype=np.float32)
    header = Header()
    header.add_line("EXPOSURE=4")
    exposed = pyrad.falsecolor(picture, header, scale=1, mult=1, legend=False)
    plain = pyrad.falsecolor(picture / 4, scale=1, mult=1, legend=False)
    assert np.array_equal(exposed, plain)


def test_contour_lines_mark_division_boundaries():
    import pyrad

    ramp = np.linspace(0.0013, 1.2013, 241)     # rising left to right, clear of boundaries
    picture = np.repeat(np.repeat(ramp[None, :, None], 5, axis=0), 3, axis=2)
    lines = pyrad.falsecolor(picture.astype(np.float32), scale=1, mult=1, ndivs=4,
                             contour="lines", legend=False)
    lit = np.flatnonzero(lines[2].max(axis=1) > 0)
    n = 4
    v = ramp
    floor = np.floor(n * v)
    left, right = np.r_[floor[0], floor[:-1]], np.r_[floor[1:], floor[-1]]
    expected = np.flatnonzero((left != right) & (v > 1 / n / 2) & (v < 1 + 1 / n / 2))
    assert lit.tolist() == expected.tolist()
    # a line's colour is the palette at (v - 1/n) n/(n - 1)
    k = expected[0]
    assert lines[2, k] == pytest.approx(_def_palette((v[k] - 1 / n) * n / (n - 1)), abs=2e-6)


def test_contour_bands_and_posterize():
    import pyrad

    ramp = np.linspace(0.0013, 1.0013, 201)
    picture = np.repeat(np.repeat(ramp[None, :, None], 3, axis=0), 3, axis=2).astype(np.float32)
    bands = pyrad.falsecolor(picture, scale=1, mult=1, ndivs=5, contour="bands", legend=False)
    frac = 5 * ramp - np.floor(5 * ramp)
    shown = (ramp > 0.1) & (ramp < 1.1) & ((frac < 0.1) | (frac > 0.9))
    assert (bands[1].max(axis=1) > 0).tolist() == shown.tolist()
    poster = pyrad.falsecolor(picture, scale=1, mult=1, ndivs=5, posterize=True, legend=False)
    assert len(np.unique(poster[1], axis=0)) == 6        # five divisions and v = 1 itself


def test_background_shows_between_contours():
    import pyrad

    picture = np.full((6, 6, 3), 0.3, dtype=np.float32)
    picture[:, 3:] = 0.6
    back = np.full((6, 6, 3), 0.25, dtype=np.float32)
    out = pyrad.falsecolor(picture, scale=1, mult=1, ndivs=4, contour="lines", legend=False,
                           background=back)
    assert np.all(out[:, 0] == 0.25) and np.all(out[:, 5] == 0.25)
    assert np.all(out[:, 2] != 0.25) and np.all(out[:, 3] != 0.25)


def test_legend_layout_for_other_sizes():
    from pyrad.image.falsecolor import FalseColorSettings, legend_layout

    # falsecolor.pl's arithmetic: -lh 300 -lw 60: 37 px a division, text min(37, 12) high
    layout = legend_layout(FalseColorSettings(legend_width=60, legend_height=300))
    assert (layout.step, layout.text_height, layout.strip_height, layout.strip_bottom) == \
        (37, 12, 352, -18)
    contour = legend_layout(FalseColorSettings(contour="lines"))
    assert contour.strip_bottom == -37 and len(contour.label_centres) == 9


def test_png_output_and_refusals(tmp_path):
    from pyrad.image import write_picture

    write_picture(tmp_path / "p.hdr", np.full((30, 40, 3), 1.0, dtype=np.float32))
    result = run_pyrad("falsecolor", "-i", "p.hdr", "-o", "p.png", cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode()
    import imageio.v3 as iio

    png = iio.imread(tmp_path / "p.png")
    assert png.dtype == np.uint8 and png.shape[1] == LEGEND_WIDTH + 40
    for args, named in ((["-r", "v"], "-r"), (["-pal", "tbo"], "-pal tbo"),
                        (["-s", "auto"], "-s auto"), (["-palettes"], "-palettes"),
                        (["-q"], "-q")):
        result = run_pyrad("falsecolor", *args, "-i", "p.hdr", cwd=tmp_path)
        assert result.returncode == 2 and named in result.stderr.decode()
        assert b"Traceback" not in result.stderr


def test_extrema_are_marked():
    import pyrad

    picture = np.full((60, 80, 3), 1.0, dtype=np.float32)
    picture[40, 10] = 0.01
    picture[20, 60] = 5.0
    out = pyrad.falsecolor(picture, scale=1000, extrema=True, legend=False)
    plain = pyrad.falsecolor(picture, scale=1000, legend=False)
    changed = np.argwhere(np.any(out != plain, axis=2))
    # labels start at the extreme pixels and grow up and to the right
    assert changed[:, 0].max() <= 40 and changed[:, 1].min() >= 10
    assert np.any(np.all(changed == [40, 10], axis=1)) or np.any(np.all(out[40, 10] == 1.0))


# README's notebook section (render, show, falsecolour) runs as a doctest with every other
# python block of the README: tests/test_api.py::test_readme_python_examples_run_as_doctests
