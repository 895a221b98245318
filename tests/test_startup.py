"""Start-up (issue 17): commands that do not need numba, Embree, lark, OpenEXR or imageio do not
import them, and the numpy paths small pictures take give exactly what the numba paths give.

The laziness is checked deterministically, not by timing: each command runs in a fresh process
under ``python -X importtime`` and the modules it imported are read from that report.
benchmarks/bench_startup.py measures the times.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from pyrad.cli import run_command
from pyrad.image import write_picture

TINY_SCENE = """\
void plastic red 0 0 5 .7 .1 .1 0 0
void light bright 0 0 3 100 100 100
bright sphere lamp 0 0 4 0 0 4 .5
red sphere ball 0 0 4 0 0 0 1
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon floor 0 0 12 -5 -5 -1 5 -5 -1 5 5 -1 -5 5 -1
"""
HEAVY = ("numba", "llvmlite", "embreex", "lark", "OpenEXR", "imageio", "PIL")
RENDERER = ("pyrad.render.trace", "pyrad.render.integrator", "pyrad.render.sources")


def _picture(rng, h=24, w=40):
    rgb = (rng.random((h, w, 3)) ** 3 * 8).astype(np.float32)
    rgb[4:8] = 0.5                        # runs
    rgb[h // 2, ::3] = 300.0               # hot pixels
    return rgb


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("startup")
    write_picture(folder / "p.hdr", _picture(np.random.default_rng(4)))
    (folder / "scene.rad").write_text(TINY_SCENE)
    subprocess.run([sys.executable, "-m", "pyrad", "oconv", "scene.rad"], cwd=folder,
                   stdout=open(folder / "scene.oct", "wb"), check=True)
    return folder


def imported_modules(args, cwd, env=None, stdin=None) -> set[str]:
    """The modules `python -X importtime -m pyrad ARGS` imports (from its import report)."""
    full_env = dict(os.environ)
    full_env.pop("PYRAD_COMPILED_MIN_PIXELS", None)
    full_env.update(env or {})
    result = subprocess.run([sys.executable, "-X", "importtime", "-m", "pyrad", *args],
                            cwd=cwd, env=full_env, input=stdin, capture_output=True,
                            timeout=300)
    report = result.stderr.decode(errors="replace")
    assert result.returncode == 0, report[-2000:]
    return set(re.findall(r"^import time:\s+\d+ \|\s+\d+ \|\s*(\S+)", report, re.M))


def _top(modules: set[str]) -> set[str]:
    return {name.split(".")[0] for name in modules}


# command words -> heavy packages it may import (all others of HEAVY must stay out)
PICTURE_COMMANDS = [
    (["pflip", "-h", "p.hdr"], ()),
    (["pfilt", "-x", "/2", "-y", "/2", "p.hdr"], ()),
    (["pfilt", "-x", "/3", "-y", "/3", "-r", "0.6", "p.hdr"], ()),
    (["pfilt", "-1", "-e", "+1", "p.hdr"], ()),
    (["pvalue", "-h", "-H", "p.hdr"], ()),
    (["ra_png", "p.hdr", "o.png"], ("PIL",)),
    (["ra_tiff", "p.hdr", "o.tif"], ("PIL",)),
    (["ra_exr", "p.hdr", "o.exr"], ("OpenEXR",)),
    (["ximage", "--no-window", "--png", "x.png", "p.hdr"], ("PIL",)),
]


@pytest.mark.parametrize("args, allowed", PICTURE_COMMANDS, ids=lambda a: " ".join(a)
                         if isinstance(a, list) else "")
def test_picture_commands_import_no_numba_nor_renderer(inputs, args, allowed):
    modules = imported_modules(args, inputs)
    unwanted = (_top(modules) & set(HEAVY)) - set(allowed)
    assert not unwanted, f"pyrad {' '.join(args)} imported {sorted(unwanted)}"
    assert not modules & set(RENDERER), sorted(modules & set(RENDERER))


@pytest.mark.parametrize("args", [["getinfo", "p.hdr"], ["getinfo", "-d", "p.hdr"],
                                  ["--version"]])
def test_header_commands_do_not_even_import_numpy(inputs, args):
    modules = imported_modules(args, inputs)
    assert "numpy" not in modules and not _top(modules) & set(HEAVY), sorted(modules)


@pytest.mark.parametrize("args", [["oconv", "scene.rad"], ["xform", "-rz", "30", "scene.rad"],
                                  ["genbox", "m", "b", "1", "2", "3"],
                                  ["gensky", "3", "21", "12"]])
def test_scene_commands_import_no_lark_numba_or_embree(inputs, args):
    modules = imported_modules(args, inputs)
    assert not _top(modules) & set(HEAVY), sorted(_top(modules) & set(HEAVY))


def test_small_render_imports_no_numba_or_lark(inputs):
    modules = imported_modules(["rpict", "-vp", "0", "-8", "2", "-vd", "0", "1", "-0.2",
                                "-x", "16", "-y", "16", "-ab", "0", "scene.oct"], inputs)
    assert not _top(modules) & {"numba", "llvmlite", "lark", "imageio", "PIL"}, \
        sorted(_top(modules) & set(HEAVY))


def test_large_pictures_still_take_the_compiled_path(inputs):
    """The threshold is what keeps numba out: lowered, the same command loads the kernels."""
    modules = imported_modules(["pflip", "-h", "p.hdr"], inputs,
                               env={"PYRAD_COMPILED_MIN_PIXELS": "1"})
    assert "pyrad.image.rgbe_jit" in modules and "numba" in modules


# ---- the numpy paths give the numba paths' bytes ---------------------------------------------
CLI_CASES = [
    ["pflip", "-h", "-v", "p.hdr"],
    ["pfilt", "p.hdr"],
    ["pfilt", "-x", "/2", "-y", "/2", "p.hdr"],
    ["pfilt", "-1", "-x", "/3", "-y", "/3", "-r", "1", "p.hdr"],
    ["pfilt", "-x", "37", "-y", "29", "-r", "0.6", "-a", "p.hdr"],
    ["pfilt", "-x", "100", "-y", "61", "p.hdr"],
    ["pvalue", "-o", "-u", "p.hdr"],
    ["pvalue", "-h", "-H", "-b", "-df", "p.hdr"],
    ["ra_png", "p.hdr"],
    ["ra_exr", "p.hdr"],
]


@pytest.mark.parametrize("args", CLI_CASES, ids=" ".join)
def test_numpy_and_numba_paths_write_the_same_bytes(inputs, args, capfdbinary, monkeypatch):
    monkeypatch.chdir(inputs)
    outputs = []
    for threshold in ("1", str(10 ** 9)):
        monkeypatch.setenv("PYRAD_COMPILED_MIN_PIXELS", threshold)
        assert run_command(args[0], args[1:]) == 0
        outputs.append(capfdbinary.readouterr().out)
    assert outputs[0] == outputs[1] and len(outputs[0]) > 100


def _heavy_colrs(rng, h, w):
    colrs = rng.integers(0, 256, (h, w, 4)).astype(np.uint8)
    for s in range(h):
        for plane in range(4):
            for _ in range(int(rng.integers(0, 6))):
                start = int(rng.integers(0, w))
                length = int(rng.choice([2, 3, 4, 5, 126, 127, 128, 129, 300]))
                colrs[s, start:start + length, plane] = rng.integers(0, 256)
    return colrs


def test_python_decoder_matches_compiled_on_good_and_damaged_data():
    """rgbe_numpy.decode_scanlines against rgbe_jit's: same pixels, end position, scanlines
    done, error code and last pixel, on valid, truncated, corrupted and flat data."""
    from pyrad.image import rgbe_jit, rgbe_numpy

    rng = np.random.default_rng(0)
    for trial in range(240):
        h, w = int(rng.integers(1, 6)), int(rng.choice([1, 3, 7, 8, 9, 127, 128, 300]))
        colrs = _heavy_colrs(rng, h, w)
        data = bytearray(rgbe_numpy.encode_scanlines(colrs))
        kind = trial % 4
        if kind == 1:
            data = data[:int(rng.integers(0, len(data)))]
        elif kind == 2:
            for _ in range(3):
                data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
        elif kind == 3:              # flat pixels with old-style "1 1 1 n" repeats
            data = bytearray(colrs.tobytes())
            for _ in range(4):
                k = int(rng.integers(0, h * w)) * 4
                data[k:k + 4] = bytes([1, 1, 1, int(rng.integers(0, 4))])
            if rng.random() < 0.3:
                data = data[:int(rng.integers(0, len(data)))]
        data = bytes(data)
        results = []
        for module, buf in ((rgbe_jit, np.frombuffer(data, np.uint8)), (rgbe_numpy, data)):
            out = np.zeros((h, w, 4), np.uint8)
            last = np.array([5, 6, 7, 8], np.uint8)
            pos, done, error = module.decode_scanlines(buf, 0, out, last)
            results.append((pos, done, error, out[:done].tolist(),
                            last.tolist() if error == 0 else None))
        assert results[0] == results[1], (trial, kind, results[0][:3], results[1][:3])


@pytest.mark.parametrize("size", [(120, 160), (7, 9), (1, 8)])
def test_numpy_filter_kernels_are_bit_identical_to_compiled(size):
    """pfilt_numpy's box and Gaussian bands and first pass against pfilt_jit's, whole
    pictures through pfilt_colrs (wrapping, XYZ, enlarging, a filter wider than the
    picture)."""
    from pyrad.image.pfilt import PfiltSettings, PictureInfo, pfilt_colrs
    from pyrad.image.rgbe import float_to_rgbe

    h, w = size
    colrs = float_to_rgbe(_picture(np.random.default_rng(5), h, w))
    cases = [dict(ncols=40, nrows=30), dict(ncols=37, nrows=29), dict(ncols=300, nrows=200),
             dict(ncols=40, nrows=30, radius=0.6), dict(ncols=37, nrows=29, radius=0.8),
             dict(ncols=300, nrows=200, radius=0.6), dict(ncols=5, nrows=4, radius=2),
             dict(ncols=53, nrows=120, radius=1.3), dict(ncols=161, nrows=119, radius=0.6,
                                                          average_hot=True),
             dict(ncols=37, nrows=29, radius=0.6, single_pass=True)]
    for options in cases:
        for wrap in (False, True):
            for xyz in (False, True):
                info = PictureInfo(xres=w, yres=h, wrap=wrap, xyz=xyz)
                results = []
                for threshold in ("1", str(10 ** 9)):
                    os.environ["PYRAD_COMPILED_MIN_PIXELS"] = threshold
                    try:
                        results.append(pfilt_colrs(colrs, PfiltSettings(**options), info))
                    finally:
                        del os.environ["PYRAD_COMPILED_MIN_PIXELS"]
                fast, plain = results
                assert np.array_equal(fast.exposure, plain.exposure), options
                assert fast.header_lines == plain.header_lines
                assert np.array_equal(fast.pixels, plain.pixels), (options, wrap, xyz)


def test_pvalue_fixed_width_lines_match_printf_formatting():
    """pvalue's assembled "%15.3e" lines against Python's own formatting of each value,
    negative zero, infinities, NaN and extremes included."""
    from pyrad.commands.pvalue import Settings, _format_ascii

    rng = np.random.default_rng(2)
    values = (rng.random((500, 3)) * 10.0 ** rng.integers(-44, 38, (500, 3))).astype(np.float32)
    values[:3] = [[-0.0, 0.0, np.inf], [np.nan, -np.inf, 3.4e38], [1e-45, 0.5, 9.9995]]
    values[3:10] = values[10:17]          # repeated values share their text
    xs, ys = rng.integers(0, 10 ** 7, 500), rng.integers(0, 99, 500)
    for dataonly in (False, True):
        s = Settings()
        s.dataonly = dataonly
        expected = "".join(("" if dataonly else "%7d %7d " % (x, y))
                           + "%15.3e %15.3e %15.3e\n" % tuple(map(float, row))
                           for x, y, row in zip(xs, ys, values))
        assert _format_ascii(values, xs, ys, s) == expected.encode()
        one = values[:, :1]
        expected = "".join(("" if dataonly else "%7d %7d " % (x, y)) + "%15.3e\n" % float(v)
                           for x, y, v in zip(xs, ys, one[:, 0]))
        assert _format_ascii(one, xs, ys, s) == expected.encode()
    s = Settings()
    big = np.array([10 ** 7, 3])            # wider than "%7d": the general path
    assert _format_ascii(values[:2], big, big, s) == "".join(
        "%7d %7d %15.3e %15.3e %15.3e\n" % (x, x, *map(float, row))
        for x, row in zip(big, values[:2])).encode()


def test_scene_terminals_copy_is_current():
    """rad_terminals.py keeps lark's compilation of rad.lark; after editing the grammar run
    `python -m pyrad.scene.rad_terminals`."""
    from pyrad.scene import rad_terminals

    text = rad_terminals.GRAMMAR_PATH.read_text()
    assert rad_terminals.grammar_digest(text) == rad_terminals.GRAMMAR_SHA256, \
        "rad.lark changed: run python -m pyrad.scene.rad_terminals"
    assert rad_terminals.TERMINALS == rad_terminals.compile_terminals(text)
    assert rad_terminals.terminals() == rad_terminals.TERMINALS


# ---- --version --------------------------------------------------------------------------------
def test_version(inputs):
    from pyrad.version import __version__

    for args in (["--version"], ["-version"], ["rpict", "-version"], ["rview", "-version"]):
        result = subprocess.run([sys.executable, "-m", "pyrad", *args], capture_output=True,
                                cwd=inputs, timeout=300)
        assert result.returncode == 0, result.stderr
        assert result.stdout.decode().split()[:2] == ["pyrad", __version__], args
    result = subprocess.run([sys.executable, "-m", "pyrad", "rtrace", "-version"],
                            capture_output=True, cwd=inputs, input=b"", timeout=300)
    assert result.returncode == 0 and __version__ in result.stdout.decode()
    assert "--version" in subprocess.run([sys.executable, "-m", "pyrad", "--help"],
                                         capture_output=True).stdout.decode()
