"""The Python API: README's example as a doctest, render() against Radiance's rpict and against
pyrad's own command line (the same program two ways), filter_picture() against Radiance's
pfilt, option translation and refusals."""

from __future__ import annotations

import doctest
import re

import numpy as np
import pytest

import pyrad
from pyrad.api import option_words
from pyrad.errors import PyradError, UsageError
from pyrad.image import read_picture, write_picture
from tests.conftest import REPO, run_pyrad

SIMPLE_SCENE = """
void light sun_light
0
0
3 1000 1000 1000
sun_light source sun
0
0
4 0.3 -0.5 0.8 0.5
void plastic red
0
0
5 .7 .1 .1 0 0
void plastic grey
0
0
5 .4 .4 .4 0 0
red sphere ball
0
0
4 0 0 1 1
grey polygon floor
0
0
12 -4 -4 0  4 -4 0  4 4 0  -4 4 0
"""
VIEW = "-vp 0 -6 2.5 -vd 0 1 -0.3 -vu 0 0 1 -vh 50 -vv 40"


def readme_python_blocks() -> list[tuple[int, str]]:
    """(line, text) of every python block of the README."""
    text = (REPO / "README.md").read_text()
    return [(text.count("\n", 0, match.start()) + 2, match.group(1))
            for match in re.finditer(r"```python\n(.*?)```", text, re.S)]


def test_readme_python_examples_run_as_doctests(monkeypatch, tmp_path):
    """Every python block of the README is a doctest, run from the checkout (scenes/...), in
    order and in one session (a block uses the names the ones before it made), writing what
    it writes into a scratch directory (the examples name files in ``out``)."""
    monkeypatch.chdir(REPO)
    blocks = readme_python_blocks()
    assert len(blocks) >= 2
    api_section = (REPO / "README.md").read_text().split("## Python API", 1)[1]
    assert "```python" in api_section.split("\n## ", 1)[0]
    session = {"out": tmp_path}
    for line, block in blocks:
        test = doctest.DocTestParser().get_doctest(block, session, "README.md", "README.md",
                                                   line)
        assert test.examples, f"README.md line {line}: a python block without examples"
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
        runner.run(test, clear_globs=False)
        assert runner.failures == 0, f"README.md line {line}: doctest failed"
        session = test.globs                  # (a DocTest copies the names it is given)


@pytest.fixture(scope="module")
def simple(tmp_path_factory):
    root = tmp_path_factory.mktemp("api")
    (root / "simple.rad").write_text(SIMPLE_SCENE)
    return root


@pytest.mark.oracle
def test_render_agrees_with_radiance_rpict(simple, radiance):
    rgb, header = pyrad.render(pyrad.load_scene(simple / "simple.rad"), VIEW,
                               x=96, y=96, ps=1, pj=0, dj=0)
    radiance.shell("oconv simple.rad > simple.oct", cwd=simple)
    picture = radiance.shell(f"rpict {VIEW} -x 96 -y 96 -ps 1 -pj 0 -dj 0 simple.oct",
                             cwd=simple)
    (simple / "radiance.hdr").write_bytes(picture)
    expected, _ = read_picture(simple / "radiance.hdr")
    assert rgb.shape == expected.shape and rgb.dtype == np.float32
    # relative to each pixel's brightest channel (RGBE rounds all three with one exponent)
    pixel_scale = np.maximum(expected.max(axis=-1), 0.02 * expected.max())
    difference = np.abs(rgb - expected).max(axis=-1) / pixel_scale
    assert np.mean(difference < 0.01) > 0.99          # a few silhouette pixels may differ
    assert abs(rgb.mean() / expected.mean() - 1) < 0.005
    assert "-vp 0 -6 2.5 -vd 0 1 -0.3" in header.view


def test_render_equals_the_rpict_command(simple):
    run_pyrad("oconv", "simple.rad", cwd=simple, check=True)
    compiled = run_pyrad("oconv", "simple.rad", cwd=simple, check=True).stdout
    (simple / "pyrad.oct").write_bytes(compiled)
    words = ["-vp", "0", "-6", "2.5", "-vd", "0", "1", "-0.3", "-vh", "50", "-vv", "40",
             "-x", "64", "-y", "48", "-ps", "2"]
    out = run_pyrad("rpict", *words, "pyrad.oct", cwd=simple, check=True).stdout
    (simple / "cli.hdr").write_bytes(out)
    cli, _ = read_picture(simple / "cli.hdr")
    rgb, _ = pyrad.render(simple / "pyrad.oct", vp=(0, -6, 2.5), vd=(0, 1, -0.3), vh=50,
                          vv=40, x=64, y=48, ps=2)
    assert rgb.shape == cli.shape and rgb.shape[0] == 48
    # the command's picture is the same values rounded to RGBE (8-bit mantissas)
    assert np.all(np.abs(rgb - cli) <= np.max(rgb, axis=-1, keepdims=True) / 128 + 1e-7)


@pytest.mark.oracle
def test_filter_picture_agrees_with_radiance_pfilt(tmp_path, radiance):
    rng = np.random.default_rng(3)
    rgb = (rng.random((60, 90, 3)) ** 3 * 5).astype(np.float32)
    write_picture(tmp_path / "in.hdr", rgb)
    stored, header = read_picture(tmp_path / "in.hdr")
    radiance.shell("pfilt -x /3 -y /2 -r 0.6 in.hdr > out.hdr", cwd=tmp_path)
    expected, _ = read_picture(tmp_path / "out.hdr")
    ours, out_header = pyrad.filter_picture(stored, header, x="/3", y="/2", r=0.6)
    assert ours.shape == expected.shape == (30, 30, 3)
    assert rgbe_close(ours, expected)
    assert any(ln.startswith("EXPOSURE=") for ln in out_header.lines)
    one_pass, _ = pyrad.filter_picture(tmp_path / "in.hdr", x=45, y=30, passes=1, e="+1")
    radiance.shell("pfilt -1 -x 45 -y 30 -e +1 in.hdr > one.hdr", cwd=tmp_path)
    assert rgbe_close(one_pass, read_picture(tmp_path / "one.hdr")[0])


def rgbe_close(ours, radiance_picture, tolerance=0.01) -> bool:
    """Equal within RGBE's rounding: relative to each pixel's brightest channel."""
    scale = np.maximum(radiance_picture.max(axis=-1, keepdims=True), 1e-6)
    return bool(np.all(np.abs(ours - radiance_picture) <= tolerance * scale))


def test_option_words_spell_options_as_typed():
    assert option_words({"x": 400, "as_": 64, "vp": (8, 2.5, -1.5), "i": True, "u": False,
                         "vt": "a", "av": np.array([0.1, 0.2, 0.3])}) == [
        "-x", "400", "-as", "64", "-vp", "8", "2.5", "-1.5", "-i+", "-u-", "-vta",
        "-av", "0.1", "0.2", "0.3"]


@pytest.mark.parametrize("options, message", [
    ({"o": "x.hdr"}, "-o (output file)"),
    ({"ro": "x.hdr"}, "-ro"),
    ({"pd": 0.1}, "-pd 0.1"),
    ({"nonsense": 1}, "-nonsense"),
    ({"x": {"a": 1}}, "x="),
])
def test_render_refuses_what_rpict_refuses(simple, options, message):
    scene = pyrad.load_scene([simple / "simple.rad"])
    with pytest.raises(PyradError) as info:
        pyrad.render(scene, VIEW, **options)
    assert message in str(info.value)


def test_bad_inputs_are_clear_errors(tmp_path):
    with pytest.raises(UsageError, match="at least one"):
        pyrad.load_scene([])
    (tmp_path / "bad.rad").write_text("void plastic red\n0\n0\n2 1 1\n")
    with pytest.raises(PyradError, match="bad.rad"):
        pyrad.load_scene(tmp_path / "bad.rad")
    with pytest.raises(PyradError, match="shape"):
        pyrad.filter_picture(np.zeros((4, 4)))
    with pytest.raises(UsageError, match="passes"):
        pyrad.filter_picture(np.zeros((4, 4, 3), np.float32), passes=3)


def test_render_package_still_imports():
    # pyrad.render is both the function and the renderer's package
    from pyrad.render.view import View
    import pyrad.render.picture_sampler as sampler

    assert callable(pyrad.render) and pyrad.render.view.View is View is pyrad.View
    assert hasattr(sampler, "render_rows")


# ---------------------------------------------------------------------------------------------
# vectors, pictures by their name, exposure, scenes from text, Picture, keywords by name
def test_a_view_takes_any_three_numbers_and_radiance_option_names(simple):
    scene = pyrad.load_scene(simple / "simple.rad")
    by_words, _ = pyrad.render(scene, VIEW, x=32, y=24, ps=1)
    for vp in [(0, -6, 2.5), [0, -6, 2.5], np.array([0, -6, 2.5])]:
        view = pyrad.View(vp=vp, vd=(0, 1, -0.3), vu=[0, 0, 1], vh=50, vv=40)
        rgb, header = pyrad.render(scene, view, x=32, y=24, ps=1)
        np.testing.assert_array_equal(rgb, by_words)
    view.vp = (0, -6, 2.5)                       # set later: still a vector
    assert view.vp.dtype == np.float64
    with pytest.raises(UsageError, match="vp needs 3 numbers"):
        pyrad.View(vp=(1, 2))
    with pytest.raises(UsageError, match="'vq'"):
        pyrad.View(vq=1)


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A picture as a Radiance file holds it (RGBE-rounded), and that file."""
    root = tmp_path_factory.mktemp("pictures")
    rng = np.random.default_rng(5)
    rgb = (rng.random((20, 30, 3)) ** 2 * 0.8).astype(np.float32)
    write_picture(root / "in.hdr", rgb)
    return read_picture(root / "in.hdr")[0], root


def test_write_picture_writes_the_format_its_name_says(stored, tmp_path):
    rgb, root = stored
    pyrad.write_picture(tmp_path / "a.hdr", rgb)
    assert (tmp_path / "a.hdr").read_bytes().startswith(b"#?RADIANCE")
    np.testing.assert_array_equal(pyrad.read_picture(tmp_path / "a.hdr").rgb, rgb)
    pyrad.write_picture(tmp_path / "a.exr", rgb)
    assert (tmp_path / "a.exr").read_bytes()[:4] == b"\x76\x2f\x31\x01"      # OpenEXR magic
    np.testing.assert_allclose(pyrad.read_picture(tmp_path / "a.exr").rgb, rgb, rtol=1e-6)
    # 8-bit pictures are ra_png's and ra_tiff's, byte for byte
    for ending, command in ((".png", "ra_png"), (".tif", "ra_tiff"), (".tiff", "ra_tiff")):
        pyrad.write_picture(tmp_path / f"a{ending}", rgb, exposure="+1")
        made = run_pyrad(command, "-e", "+1", str(root / "in.hdr"), check=True).stdout
        assert (tmp_path / f"a{ending}").read_bytes() == made, ending
    with pytest.raises(UsageError, match="'.jpg'"):
        pyrad.write_picture(tmp_path / "a.jpg", rgb)
    with pytest.raises(UsageError, match="exposure="):
        pyrad.write_picture(tmp_path / "b.hdr", rgb, exposure="+1")
    assert not (tmp_path / "a.jpg").exists() and not (tmp_path / "b.hdr").exists()


def test_auto_exposure_brings_the_mean_brightness_to_a_half(stored, tmp_path):
    rgb, root = stored
    from pyrad.image.ldr import srgb_decode
    from pyrad.image.pfilt_base import brightness
    shown = pyrad.expose(rgb, "auto")
    assert shown.dtype == np.float32 and shown.shape == rgb.shape
    assert 0 <= shown.min() and shown.max() <= 1
    linear = srgb_decode(shown.astype(np.float64))
    unclipped = shown.max(axis=-1) < 1
    factor = 0.5 / brightness(rgb.reshape(-1, 3).astype(np.float64), False).mean()
    np.testing.assert_allclose(linear[unclipped], rgb[unclipped] * factor, rtol=1e-5,
                               atol=1e-7)
    np.testing.assert_allclose(pyrad.expose(rgb, "+1"), pyrad.expose(rgb, 2.0))
    # ra_png -e auto is ximage -e auto and the API's exposure
    png = run_pyrad("ra_png", "-e", "auto", str(root / "in.hdr"), check=True).stdout
    run_pyrad("ximage", "-e", "auto", "--no-window", "--png", str(tmp_path / "x.png"),
              str(root / "in.hdr"), check=True)
    assert png == (tmp_path / "x.png").read_bytes()
    pyrad.write_picture(tmp_path / "api.png", rgb, exposure="auto")
    assert png == (tmp_path / "api.png").read_bytes()
    assert np.array_equal(np.round(shown * 255), _png_pixels(png).astype(np.float32))
    refused = run_pyrad("ra_png", "-r", "-e", "auto", str(tmp_path / "x.png"))
    assert refused.returncode != 0 and b"auto" in refused.stderr


def _png_pixels(data: bytes) -> np.ndarray:
    import io

    import imageio.v3 as iio
    return iio.imread(io.BytesIO(data))


def test_scenes_from_text_render_as_files_do_and_name_their_lines(simple):
    from_file, _ = pyrad.render(pyrad.load_scene(simple / "simple.rad"), VIEW, x=24, y=18)
    from_text, _ = pyrad.render(pyrad.load_scene(text=SIMPLE_SCENE), VIEW, x=24, y=18)
    np.testing.assert_array_equal(from_text, from_file)
    with pytest.raises(PyradError, match=r"^<text>:2: plastic needs 5 real arguments"):
        pyrad.load_scene(text="# a scene\nvoid plastic red\n0\n0\n4 .7 .1 .1 0\n")
    with pytest.raises(PyradError, match=r"^room:1: undefined modifier 'red'"):
        pyrad.load_scene(text="red sphere ball 0 0 4 0 0 0 1", name="room")
    with pytest.raises(UsageError, match="text="):
        pyrad.load_scene()


def test_a_picture_unpacks_converts_to_an_array_and_shows_in_a_notebook(simple):
    picture = pyrad.render(pyrad.load_scene(text=SIMPLE_SCENE), VIEW, x=40, y=30)
    rgb, header = picture
    assert picture.rgb is rgb and picture.header is header
    assert np.asarray(picture) is rgb or np.array_equal(np.asarray(picture), rgb)
    assert picture.shape == rgb.shape and float(np.mean(picture)) == float(rgb.mean())
    shown = _png_pixels(picture._repr_png_())
    assert shown.shape == rgb.shape and shown.dtype == np.uint8
    small, _ = pyrad.filter_picture(picture, x="/2", y="/2")     # a Picture is a picture
    np.testing.assert_array_equal(small, pyrad.filter_picture(rgb, header, x="/2", y="/2").rgb)


@pytest.mark.parametrize("call, message", [
    (lambda s: pyrad.render(s, VIEW, x=8, bogus=1), "render(): bogus=1: unknown option"),
    (lambda s: pyrad.render(s, VIEW, x=8, ab=True), "render(): ab=True: unknown option"),
    (lambda s: pyrad.render(s, VIEW, x="abc"), "render(): x='abc': option -x"),
    (lambda s: pyrad.render(s, VIEW, vp=(1, 2)), "render(): vp=(1, 2): option -vp needs 3"),
    (lambda s: pyrad.render(s, VIEW, progress="yes"), "progress='yes'"),
    (lambda s: pyrad.filter_picture(np.ones((4, 4, 3)), q=3), "filter_picture(): q=3"),
    (lambda s: pyrad.filter_picture(np.ones((4, 4, 3)), zz=True), "filter_picture(): zz=True"),
])
def test_every_keyword_is_accepted_or_refused_by_name(simple, call, message):
    scene = pyrad.load_scene(text=SIMPLE_SCENE)
    with pytest.raises(UsageError) as info:
        call(scene)
    assert message in str(info.value)
