"""RGBE pictures: Radiance's encoding, run-length scanlines, orientations, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import run_pyrad
from pyrad.errors import PyradError
from pyrad.image import ORIENTATIONS, Header, picture_bytes, read_picture, write_picture
from pyrad.image.rgbe import encode_scanlines, float_to_rgbe, rgbe_to_float


def _test_picture(h=23, w=41, seed=1):
    rng = np.random.default_rng(seed)
    rgb = (rng.random((h, w, 3)) * 10).astype(np.float32)
    rgb[3:min(h, 7)] = 0.5  # long runs
    rgb[min(h - 1, 9), ::2] = 2.0  # short runs and literals
    rgb[min(h - 1, 12)] = 0.0
    return rgb


def test_known_pixels_match_setcolr():
    # setcolr by hand: 1.0 -> frexp 0.5*2^1 -> mantissa 128, exponent 129
    pixels = float_to_rgbe(np.array([[1.0, 0.5, 0.25], [0.0, 0.0, 0.0], [1e-40, 0, 0]]))
    assert pixels.tolist() == [[128, 64, 32, 129], [0, 0, 0, 0], [0, 0, 0, 0]]
    assert rgbe_to_float(np.array([128, 64, 32, 129], np.uint8)).tolist() == [
        128.5 / 128, 64.5 / 128, 32.5 / 128]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(min_value=1.0000000031710769e-30, max_value=1.0000000150474662e+30, allow_nan=False, width=32),
                min_size=3, max_size=3))
def test_decode_encode_within_precision_and_idempotent(values):
    x = np.array([values], dtype=np.float32)
    colr = float_to_rgbe(x)
    back = rgbe_to_float(colr)
    peak = x.max()
    # one mantissa step of the largest component
    assert np.all(np.abs(back - x) <= peak / 128.0 + 1e-37)
    assert np.array_equal(float_to_rgbe(back), colr)


def test_byte_exact_round_trip(tmp_path):
    rgb = _test_picture()
    header = Header()
    header.add_command(["rpict", "-vf", "my view.vf"])
    header.add_line("EXPOSURE=2")
    write_picture(tmp_path / "a.hdr", rgb, header)
    first = (tmp_path / "a.hdr").read_bytes()
    back, h2 = read_picture(tmp_path / "a.hdr")
    assert h2.exposure == 2.0 and 'rpict -vf "my view.vf"' in h2.lines
    assert picture_bytes(back, h2) == first


def test_flat_short_scanlines_round_trip(tmp_path):
    rgb = _test_picture(h=5, w=6)  # too short for run-length encoding
    write_picture(tmp_path / "s.hdr", rgb)
    back, _ = read_picture(tmp_path / "s.hdr")
    assert np.array_equal(float_to_rgbe(back), float_to_rgbe(rgb))


def test_old_style_runs_are_read(tmp_path):
    # flat pixels, then "1 1 1 n": repeat the previous pixel n times
    pix = [[10, 20, 30, 130], [1, 1, 1, 3], [5, 6, 7, 128], [1, 1, 1, 1]]
    data = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 6\n" + bytes(sum(pix, []))
    (tmp_path / "o.hdr").write_bytes(data)
    rgb, _ = read_picture(tmp_path / "o.hdr")
    expected = rgbe_to_float(np.array([[10, 20, 30, 130]] * 4 + [[5, 6, 7, 128]] * 2, np.uint8))
    assert np.array_equal(rgb[0], expected)


@pytest.mark.oracle
@pytest.mark.parametrize("orientation", ORIENTATIONS)
def test_radiance_reads_our_orientations(tmp_path, radiance, orientation):
    rgb = _test_picture()
    header = Header()
    header.orientation = orientation
    write_picture(tmp_path / "p.hdr", rgb, header)
    dims = radiance.run("getinfo", "-d", tmp_path / "p.hdr").stdout.decode()
    assert dims.split(":", 1)[1].split() == orientation.replace("X", "X 41").replace(
        "Y", "Y 23").split()
    # Radiance's pflip -c to standard order is not available, so compare values by position:
    out = radiance.run("pvalue", "-h", "-H", "-o", tmp_path / "p.hdr").stdout.decode().split()
    table = np.array(out, dtype=float).reshape(-1, 5)
    expected = rgbe_to_float(float_to_rgbe(rgb))
    rows = 23 - 1 - table[:, 1].astype(int)  # pvalue's y is 0 at the bottom
    cols = table[:, 0].astype(int)
    assert np.allclose(table[:, 2:], expected[rows, cols], rtol=1e-3, atol=1e-6)


@pytest.mark.oracle
@pytest.mark.parametrize("opts", [["-y", "23", "+x", "41"], ["+y", "23", "-x", "41"],
                                  ["-x", "41", "+y", "23"], ["+x", "41", "-y", "23"]])
def test_we_read_radiance_orientations(tmp_path, radiance, opts):
    rgb = _test_picture()
    write_picture(tmp_path / "std.hdr", rgb)
    values = radiance.run("pvalue", "-h", "-H", "-df", tmp_path / "std.hdr").stdout
    made = radiance.run("pvalue", "-r", "-h", "-df", *opts, input=values).stdout
    (tmp_path / "r.hdr").write_bytes(made)
    back, header = read_picture(tmp_path / "r.hdr")
    # Each value went to the file position given by the options; check through pvalue's
    # own positions (x, y with y up) rather than our orientation logic.
    table = np.array(radiance.run("pvalue", "-h", "-H", tmp_path / "r.hdr").stdout.split(),
                     dtype=float).reshape(-1, 5)
    rows = 23 - 1 - table[:, 1].astype(int)
    assert np.allclose(back[rows, table[:, 0].astype(int)], table[:, 2:], rtol=1e-3)
    assert picture_bytes(back, header) == made  # and we write it back byte for byte


@pytest.mark.oracle
def test_encoder_matches_radiance_bytes(tmp_path, radiance):
    rgb = _test_picture(h=30, w=300, seed=3)
    rgb[:, 100:250] = rgb[:, 100:101]  # runs longer than 127
    write_picture(tmp_path / "a.hdr", rgb)
    values = radiance.run("pvalue", "-h", "-H", "-df", tmp_path / "a.hdr").stdout
    theirs = radiance.run("pvalue", "-r", "-h", "-df", "-y", 30, "+x", 300, input=values).stdout
    ours = (tmp_path / "a.hdr").read_bytes()
    body = lambda data: data[data.index(b"\n\n") + 2:]  # noqa: E731
    assert body(ours) == body(theirs)


def test_write_read_large(tmp_path):
    rng = np.random.default_rng(0)
    rgb = rng.random((1000, 1000, 3)).astype(np.float32)
    write_picture(tmp_path / "big.hdr", rgb)
    back, _ = read_picture(tmp_path / "big.hdr")
    assert np.allclose(back, rgb, rtol=1 / 64, atol=1 / 256)


@pytest.mark.parametrize("content, message", [
    (b"", "empty"),
    (b"\x00\x01binary", "no Radiance header"),
    (b"#?RADIANCE\nFORMAT=ascii\n\n-Y 2 +X 2\n", "FORMAT=ascii"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\nnonsense\n", "bad resolution"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 20\n\x02\x02\x00\x14\x85", "truncated"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", "header does not end"),
])
def test_bad_pictures_raise_one_line(tmp_path, content, message):
    path = tmp_path / "bad.hdr"
    path.write_bytes(content)
    with pytest.raises(PyradError) as info:
        read_picture(path)
    assert message in str(info.value) and "bad.hdr" in str(info.value)
    assert "\n" not in str(info.value)


def test_truncated_and_missing_through_cli(tmp_path):
    rgb = _test_picture()
    write_picture(tmp_path / "a.hdr", rgb)
    data = (tmp_path / "a.hdr").read_bytes()
    (tmp_path / "t.hdr").write_bytes(data[: len(data) // 2])
    for args in (["pvalue", tmp_path / "t.hdr"], ["pflip", "-h", tmp_path / "nofile.hdr"],
                 ["pvalue", "-q", tmp_path / "a.hdr"], ["ra_exr", tmp_path / "t.hdr", "x.exr"]):
        result = run_pyrad(*args, cwd=tmp_path)
        err = result.stderr.decode()
        assert result.returncode != 0 and "Traceback" not in err
        assert err.count("\n") == 1 and "error:" in err


def test_exr_round_trip(tmp_path):
    rgb = _test_picture()
    header = Header()
    header.add_line("EXPOSURE=0.5")
    write_picture(tmp_path / "a.exr", rgb, header)
    back, h2 = read_picture(tmp_path / "a.exr")
    assert np.array_equal(back, rgb) and h2.exposure == 0.5
    run_pyrad("ra_exr", "-r", tmp_path / "a.exr", tmp_path / "b.hdr", check=True)
    run_pyrad("ra_exr", "-half", tmp_path / "b.hdr", tmp_path / "c.exr", check=True)
    half, _ = read_picture(tmp_path / "c.exr")
    assert np.allclose(half, rgbe_to_float(float_to_rgbe(rgb)), rtol=1e-3)


def test_png_tiff_exposure_and_gamma(tmp_path):
    import imageio.v3 as iio

    rgb = np.full((4, 9, 3), 0.25, np.float32)
    write_picture(tmp_path / "a.hdr", rgb)
    run_pyrad("ra_png", "-e", "+1", tmp_path / "a.hdr", tmp_path / "a.png", check=True)
    run_pyrad("ra_tiff", "-g", "2.2", tmp_path / "a.hdr", tmp_path / "a.tif", check=True)
    value = rgbe_to_float(float_to_rgbe(rgb))[0, 0, 0]
    srgb = 1.055 * (2 * value) ** (1 / 2.4) - 0.055
    assert abs(int(iio.imread(tmp_path / "a.png")[0, 0, 0]) - srgb * 255) <= 0.5 + 1e-6
    assert abs(int(iio.imread(tmp_path / "a.tif")[0, 0, 0]) - value ** (1 / 2.2) * 255) <= 0.51


# ---- compiled kernels (rgbe_jit) against the numpy reference --------------------------------
def _run_heavy_colrs(rng, h, w):
    """Pixels with long runs, runs of 2-3, runs crossing 127/128 and random literals."""
    colrs = rng.integers(0, 256, (h, w, 4)).astype(np.uint8)
    for s in range(h):
        for plane in range(4):
            for _ in range(int(rng.integers(0, 6))):
                start = int(rng.integers(0, w))
                length = int(rng.choice([2, 3, 4, 5, 126, 127, 128, 129, 300]))
                colrs[s, start:start + length, plane] = rng.integers(0, 256)
    return colrs


# Both production paths: rgbe_jit's kernels (PYRAD_COMPILED_MIN_PIXELS=1: every picture is
# "large") and rgbe_numpy's (a threshold no test picture reaches).
BOTH_PATHS = pytest.mark.parametrize("threshold", ["1", str(10 ** 9)], ids=["jit", "numpy"])


@BOTH_PATHS
@pytest.mark.parametrize("seed", range(6))
def test_compiled_coder_matches_numpy_reference(seed, threshold, monkeypatch):
    from pyrad.image import rgbe_reference
    from pyrad.image.rgbe import ScanlineDecoder

    monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", threshold)
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(1, 12)), int(rng.choice([8, 9, 127, 128, 300, 1000]))
    colrs = _run_heavy_colrs(rng, h, w)
    expected = rgbe_reference.encode_scanlines(colrs)
    assert np.array_equal(rgbe_reference.NumpyScanlineDecoder(expected, 0, w, h, "r").read(h),
                          colrs)
    data = encode_scanlines(colrs)
    assert data == expected
    assert np.array_equal(ScanlineDecoder(data, 0, w, h, "c").read(h), colrs)


@BOTH_PATHS
def test_compiled_decoder_reads_old_style_like_reference(threshold, monkeypatch):
    from pyrad.image.rgbe import ScanlineDecoder
    from pyrad.image.rgbe_reference import NumpyScanlineDecoder

    monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", threshold)
    # flat scanlines of 10 with "1 1 1 n" repeats, two markers in a row (n << 8)
    pix = [[10, 20, 30, 130], [1, 1, 1, 3], [5, 6, 7, 128], [1, 1, 1, 5],
           [9, 9, 9, 140], [1, 1, 1, 9], [1, 1, 1, 0]]
    data = bytes(sum(pix, []))
    results = [decoder(data, 0, 10, 2, "o").read(2)
               for decoder in (NumpyScanlineDecoder, ScanlineDecoder)]
    assert np.array_equal(results[0], results[1])
    assert results[1][0, 9].tolist() == [5, 6, 7, 128] and results[1][1, 0].tolist() == [9] * 3 + [140]


@BOTH_PATHS
@pytest.mark.parametrize("damage, message", [
    (lambda d: d[:-7], "truncated"),
    (lambda d: d[:2] + b"\x00\x09" + d[4:], "length mismatch"),
    (lambda d: d[:4] + b"\xff\x01" + d[6:], "overruns"),
])
def test_compiled_decoder_rejects_damage_like_reference(damage, message, threshold,
                                                          monkeypatch):
    from pyrad.image.rgbe import ScanlineDecoder
    from pyrad.image.rgbe_reference import NumpyScanlineDecoder

    monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", threshold)
    colrs = _run_heavy_colrs(np.random.default_rng(3), 3, 40)
    data = damage(encode_scanlines(colrs))
    for decoder in (NumpyScanlineDecoder, ScanlineDecoder):
        with pytest.raises(PyradError, match=message):
            decoder(data, 0, 40, 3, "bad").read(3)


def test_compiled_decode_to_float_matches_numpy(monkeypatch):
    rng = np.random.default_rng(9)
    colrs = rng.integers(0, 256, (300, 300, 4)).astype(np.uint8)
    colrs[::7, :, 3] = 0
    colrs[1, :, 3] = 1  # denormal scale
    monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", "1")
    fast = rgbe_to_float(colrs)           # compiled: a "large" picture
    # row by row (2-d arrays), rgbe_to_float takes its numpy path
    assert np.array_equal(fast, np.stack([rgbe_to_float(row) for row in colrs]))
    monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", str(10 ** 9))
    assert np.array_equal(fast, rgbe_to_float(colrs))
