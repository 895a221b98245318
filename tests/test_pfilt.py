"""pyrad pfilt against Radiance's pfilt, on pictures the tests make with Radiance's pcomb.

Agreement rule (per pixel, grey value and largest channel): relative difference
|a-b| / max((|a|+|b|)/2, 0.007*mean); RMS under 0.5 %, maximum under 3 %; same resolution and
the same EXPOSURE/PIXASPECT header values.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import read_picture
from pyrad.image.pfilt import CIE_RGB_BRIGHT, PfiltSettings, PictureInfo, output_size
from pyrad.image.pfilt_stars import lrand48_sequence

# gradient + noise + one very bright spot (hot: star patterns, excluded from the average)
SPOT = ("ro=x/301+.1;go=y/203*3;bo=rand(x*7+y*13)*2"
        "+if(1-((x-150)^2+(y-100)^2)/9,5000,0)")
NOISE = "ro=rand(x+y*1000)*10;go=rand(x*3+y*77)*5+y/50;bo=1+x/100"


@pytest.fixture(scope="module")
def pictures(radiance, tmp_path_factory):
    folder = tmp_path_factory.mktemp("pfilt")
    made = {}
    for name, expr, size in (("spot", SPOT, (301, 203)), ("noise", NOISE, (211, 157))):
        path = folder / f"{name}.hdr"
        data = radiance.run("pcomb", "-x", size[0], "-y", size[1], "-e", expr).stdout
        path.write_bytes(data)
        made[name] = path
    return made


def _grey(rgb):
    return rgb @ np.array(CIE_RGB_BRIGHT, dtype=np.float64)


def _agreement(ours: bytes, theirs: bytes):
    a, ha = read_picture(io.BytesIO(ours))
    b, hb = read_picture(io.BytesIO(theirs))
    assert a.shape == b.shape, f"resolution {a.shape} != Radiance's {b.shape}"
    assert ha.exposure == pytest.approx(hb.exposure, rel=1e-9), "EXPOSURE differs"
    assert ha.pixaspect == pytest.approx(hb.pixaspect, rel=1e-9), "PIXASPECT differs"
    worst = np.zeros(a.shape[:2])
    for fa, fb in ((_grey(a), _grey(b)), (a.max(-1), b.max(-1))):
        floor = 0.007 * max(float(fb.mean()), 1e-30)
        rel = np.abs(fa - fb) / np.maximum((np.abs(fa) + np.abs(fb)) / 2, floor)
        worst = np.maximum(worst, rel)
    return float(np.sqrt((worst ** 2).mean())), float(worst.max())


CASES = [
    ("spot", "-1 -x /3 -y /3 -r 1"),
    ("noise", "-1 -x /3 -y /3 -r 1"),
    ("spot", "-x 128 -y 128 -pa 1 -1 -r 1"),
    ("noise", "-x 128 -y 128 -pa 1 -1 -r 1"),
    ("spot", "-x /2 -y /2"),
    ("noise", "-x /2 -y /2"),
    ("spot", "-e +2"),
    ("spot", "-1 -e 0.5 -x /4 -y /4"),
    ("noise", "-1 -e 0.5 -x /4 -y /4"),
    ("spot", "-x /2 -y /2 -a"),
    ("spot", "-x /2 -y /2 -n 8 -h 50"),
    ("spot", "-x /2 -y /2 -n 6 -h 20 -s 0.01 -r 0.6"),
    ("spot", "-x /3 -y /3 -m 0.3"),
    ("noise", "-x /3 -y /3 -r 0.8 -m 0.2"),
    ("noise", "-x 400 -y 300 -r 0.6"),  # enlarging: radius scaled, PIXASPECT written
    ("noise", "-x 420 -y 314"),
    ("spot", "-1 -x /3 -p 2 -er 2 -eb 0.5 -e -1"),
    ("noise", "-x /2 -y /2 -c -p 1.5 -r 0.5"),
]


@pytest.mark.oracle
@pytest.mark.parametrize("name,options", CASES)
def test_agrees_with_radiance(radiance, pictures, name, options):
    path = pictures[name]
    theirs = radiance.run("pfilt", *options.split(), path).stdout
    ours = run_pyrad("pfilt", *options.split(), path, check=True).stdout
    rms, peak = _agreement(ours, theirs)
    assert rms < 0.005 and peak < 0.03, f"rms {rms:.4f} max {peak:.4f}"


@pytest.mark.oracle
def test_header_lines_like_radiance(radiance, pictures):
    options = "-1 -x /3 -p 2 -er 2 -eb 0.5".split()
    theirs = radiance.run("pfilt", *options, pictures["spot"]).stdout
    ours = run_pyrad("pfilt", *options, pictures["spot"], check=True).stdout

    def added(data):
        lines = data.split(b"\n\n", 1)[0].decode().splitlines()
        start = next(i for i, ln in enumerate(lines) if ln.startswith("pfilt"))
        return lines[start:]

    def format_position(data):
        lines = data.split(b"\n\n", 1)[0].decode().splitlines()
        return [i for i, ln in enumerate(lines) if ln.startswith("FORMAT=")]

    # pfilt copies the input header as it is: its FORMAT line stays before pfilt's own lines
    assert added(ours) == added(theirs)
    assert format_position(ours) == format_position(theirs)


@pytest.mark.oracle
def test_reads_standard_input(radiance, pictures):
    data = pictures["noise"].read_bytes()
    theirs = radiance.run("pfilt", "-x", "/2", "-y", "/2", input=data).stdout
    ours = run_pyrad("pfilt", "-x", "/2", "-y", "/2", input=data, check=True).stdout
    rms, peak = _agreement(ours, theirs)
    assert rms < 0.005 and peak < 0.03


def test_lrand48_matches_posix_definition():
    # X' = (0x5DEECE66D X + 11) mod 2**48 from X = 0, top 31 bits: computed step by step here.
    x, expected = 0, []
    for _ in range(5000):
        x = (0x5DEECE66D * x + 11) % (1 << 48)
        expected.append(x >> 17)
    assert lrand48_sequence(5000).tolist() == expected


@pytest.mark.parametrize("settings,xres,yres,aspect,expected", [
    (dict(x_ratio=1 / 3, y_ratio=1 / 3), 301, 203, 1.0, (100, 68)),
    (dict(ncols=128, nrows=128, out_aspect=1.0), 301, 203, 1.0, (128, 86)),
    (dict(ncols=128, nrows=128, out_aspect=1.0), 203, 301, 1.0, (86, 128)),
    (dict(ncols=100, nrows=100, out_aspect=1.0), 200, 200, 2.0, (50, 100)),
])
def test_output_size_fits_the_aspect(settings, xres, yres, aspect, expected):
    info = PictureInfo(xres=xres, yres=yres, pixaspect=aspect)
    assert output_size(PfiltSettings(**settings), info) == expected


@pytest.mark.parametrize("args,word", [
    (["-x", "/0"], "-x"),
    (["-x", "abc"], "-x"),
    (["-y", "/-2"], "-y"),
    (["-r", "wide"], "-r"),
    (["-e", "0"], "-e"),
    (["-ex", "2"], "-ex"),
    (["-n", "-4"], "-n"),
    (["-t", "fluorescent"], "-t"),
    (["-f", "lamp.tab"], "-f"),
    (["-q"], "-q"),
    (["-h"], "-h"),
])
def test_bad_options_are_usage_errors(args, word, tmp_path):
    result = run_pyrad("pfilt", *args, tmp_path / "missing.hdr")
    message = result.stderr.decode()
    assert result.returncode == 2, message
    assert word in message and "Traceback" not in message
    assert result.stdout == b""


def test_missing_and_bad_input(tmp_path):
    result = run_pyrad("pfilt", tmp_path / "missing.hdr")
    assert result.returncode == 1 and "missing.hdr" in result.stderr.decode()
    junk = tmp_path / "junk.hdr"
    junk.write_bytes(b"not a picture at all\n")
    result = run_pyrad("pfilt", junk)
    assert result.returncode == 1 and "Traceback" not in result.stderr.decode()
    result = run_pyrad("pfilt", "a.hdr", "b.hdr")
    assert result.returncode == 2


def test_black_picture_cannot_be_exposed(tmp_path):
    from pyrad.image import write_picture

    path = tmp_path / "black.hdr"
    write_picture(path, np.zeros((8, 8, 3), np.float32))
    result = run_pyrad("pfilt", path)
    assert result.returncode == 1 and "too dark" in result.stderr.decode()
    assert run_pyrad("pfilt", "-1", path).returncode == 0


# ---- compiled, band-streaming filters against the numpy reference filters -------------------
@pytest.mark.parametrize("options", [
    dict(ncols=40, nrows=30),                       # box, shrinking by 3 and 4
    dict(ncols=37, nrows=29),                       # box, no exact ratio
    dict(ncols=300, nrows=200),                     # box, enlarging
    dict(ncols=40, nrows=30, radius=0.6),           # Gaussian, regular taps
    dict(ncols=37, nrows=29, radius=0.8),           # Gaussian, per-pixel weights
    dict(ncols=300, nrows=200, radius=0.6),         # Gaussian, enlarging
    dict(ncols=37, nrows=29, radius=0.6, single_pass=True),
])
@pytest.mark.parametrize("wrap", [False, True])
@pytest.mark.parametrize("threshold", ["1", str(10 ** 9)], ids=["jit", "numpy"])
def test_compiled_filters_match_numpy_reference(options, wrap, threshold, monkeypatch):
    """Both streaming paths (pfilt_jit's kernels and pfilt_numpy's, chosen by the picture's
    size) against the whole-picture numpy filters of pfilt_filters.py."""
    from pyrad.image.pfilt import pfilt, pfilt_colrs
    from pyrad.image.rgbe import float_to_rgbe, rgbe_to_float

    monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", threshold)
    rng = np.random.default_rng(5)
    rgb = (rng.random((120, 160, 3)) * 4).astype(np.float32)
    rgb[40:44, 70:75] = 300.0  # hot: left out of the average
    colrs = float_to_rgbe(rgb)
    info = PictureInfo(xres=160, yres=120, wrap=wrap)
    settings = PfiltSettings(**options)
    fast = pfilt_colrs(colrs, settings, info)
    reference = pfilt(rgbe_to_float(colrs), settings, info)
    assert fast.pixels.shape == reference.pixels.shape
    assert np.array_equal(fast.exposure, reference.exposure)
    assert fast.header_lines == reference.header_lines
    # Only the order of the single-precision sums differs.
    np.testing.assert_allclose(fast.pixels, reference.pixels, rtol=2e-6, atol=1e-9)
