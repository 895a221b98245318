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


def readme_api_block() -> str:
    text = (REPO / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1, "README's Python API section should have one python block"
    return blocks[0]


def test_readme_python_api_example_runs_as_doctest(monkeypatch):
    monkeypatch.chdir(REPO)
    test = doctest.DocTestParser().get_doctest(readme_api_block(), {}, "README.md", None, 0)
    assert len(test.examples) >= 5
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.failures == 0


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
