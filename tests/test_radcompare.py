"""`pyrad radcompare` against Radiance's radcompare.

pyradiance ships no radcompare binary, so Radiance's reports are recorded here: RECORDED holds
what Radiance's radcompare (radcompare.c 2.28, built from Radiance's source) printed and its exit
status for each case, on Radiance's own px test picture (tests/data/radiance_px/test.hdr) and
pictures and data that Radiance's deterministic pcomb, pfilt and pvalue make from it (made by the
oracle here, as they were for the recording), text and binary files. When a radcompare binary is
at hand (PYRAD_RADCOMPARE=/path/to/radcompare, or on PATH) the cases run against it live too.

Pictures pyrad makes (renders, pfilt) are checked against an independent computation of the
measure from the oracle's pvalue decoding, and the test suite's own measure
(tests/picture_compare.py) is checked to be radcompare's verdict.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import picture_compare as pc
from conftest import run_pyrad

PX = Path(__file__).parent / "data" / "radiance_px"

# (arguments, Radiance's exit status, Radiance's standard output) — recorded from Radiance's
# radcompare on the files build_inputs makes.
RECORDED = [
    ('test.hdr test24.hdr', 1,
     'radcompare: warning - headers are different lengths\n'
     'radcompare: relative difference between 1.2851562 and 0.99414062 exceeds epsilon of 0.25\n'
     'radcompare: pixels at scanline 150 offset 192 differ'),
    ('-h -rms 0.03 -rel 0.007 -max 0.2 test.hdr test24.hdr', 1,
     'radcompare: relative difference between 1.2226562 and 0.99414062 exceeds epsilon of 0.2\n'
     'radcompare: pixels at scanline 145 offset 202 differ'),
    ('-v -h -rms 0.03 -rel 0.007 -max 0.2 test.hdr test24.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     'radcompare: relative difference between 1.2226562 and 0.99414062 exceeds epsilon of 0.2\n'
     'radcompare: pixels at scanline 145 offset 202 differ\n'
     'test.hdr: (R,G,B)=(1.01953,1.00391,1.22266)\n'
     'test24.hdr: (R,G,B)=(0.994141,0.994141,0.994141)'),
    ('-h -rms 0.07 -rel 1e-6 -max 0.2 test.hdr t101.hdr', 0,
     ""),
    ('-v -h -rms 0.07 -rel 1e-6 -max 0.2 test.hdr t101.hdr', 0,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: relative RMS difference of reals in 'test.hdr' and 't101.hdr' is 0.0067659"),
    ('-v -h -rms 0.001 -rel 1e-6 -max 0.2 test.hdr t101.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: relative RMS difference between 'test.hdr' and 't101.hdr' of 0.0067659 exceeds limit of 0.001"),
    ('-h -max -1 -rms 0.001 test.hdr t130.hdr', 1,
     "radcompare: relative RMS difference between 'test.hdr' and 't130.hdr' of 0.18555 exceeds limit of 0.001"),
    ('-h -max 0.5 -rms 0.1 test.hdr t130.hdr', 1,
     "radcompare: relative RMS difference between 'test.hdr' and 't130.hdr' of 0.18555 exceeds limit of 0.1"),
    ('-v -max 0.5 -rms 0.1 test.hdr t130.hdr', 1,
     "radcompare: variable 'EXPOSURE' missing in 't130.hdr'"),
    ('-v test.hdr false.hdr', 1,
     "radcompare: variable 'EXPOSURE' missing in 'false.hdr'"),
    ('-v -h test.hdr false.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: HDR images 'test.hdr' and 'false.hdr' are different sizes"),
    ('test.hdr half.hdr', 1,
     'radcompare: warning - headers are different lengths\n'
     "radcompare: HDR images 'test.hdr' and 'half.hdr' are different sizes"),
    ('-v -h test.hdr half.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: HDR images 'test.hdr' and 'half.hdr' are different sizes"),
    ('-v test.hdr exp2.hdr', 1,
     'radcompare: relative difference between 1.272428 and 2.544856 exceeds epsilon of 0.25\n'
     "radcompare: header variable 'EXPOSURE' has different values\n"
     'test.hdr: EXPOSURE=1.272428e+00\n'
     'exp2.hdr: EXPOSURE=2.544856e+00'),
    ('-v -rel 0 -max 1 -rms 1 -h test.hdr exp2.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     'radcompare: difference between 1.0117188 and 2.0234375 exceeds epsilon of 1\n'
     'radcompare: pixels at scanline 127 offset 195 differ\n'
     'test.hdr: (R,G,B)=(0.800781,0.800781,1.01172)\n'
     'exp2.hdr: (R,G,B)=(1.60156,1.60156,2.02344)'),
    ('-v -h test.hdr exp2.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     'radcompare: relative difference between 0.0080871582 and 0.016174316 exceeds epsilon of 0.25\n'
     'radcompare: pixels at scanline 0 offset 0 differ\n'
     'test.hdr: (R,G,B)=(0.0122375,0.00619507,0.00582886)\n'
     'exp2.hdr: (R,G,B)=(0.0244751,0.0123901,0.0116577)'),
    ('-v -h -rel 0.007 -max 2 -rms 1 test.hdr small.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: HDR images 'test.hdr' and 'small.hdr' are different sizes"),
    ('-s test.hdr t130.hdr', 1,
     ""),
    ('-w -v test.hdr t101.hdr', 1,
     "radcompare: variable 'EXPOSURE' missing in 't101.hdr'"),
    ('-v test.f t101.f', 1,
     'radcompare: data format is BINARY_unknown\n'
     'radcompare: comparing inputs as binary\n'
     "radcompare: binary files 'test.f' and 't101.f' differ at byte offset 3|3\n"
     "radcompare: byte in 'test.f' is 0x48, byte in 't101.f' is 0x4A"),
    ('-v -max 1 test.f t101.f', 1,
     'radcompare: data format is BINARY_unknown\n'
     'radcompare: comparing inputs as binary\n'
     "radcompare: binary files 'test.f' and 't101.f' differ at byte offset 3|3\n"
     "radcompare: byte in 'test.f' is 0x48, byte in 't101.f' is 0x4A"),
    ('-v -max 1 test.f test.d', 1,
     'radcompare: data format is BINARY_unknown\n'
     'radcompare: comparing inputs as binary\n'
     "radcompare: binary files 'test.f' and 'test.d' differ at byte offset 2|2\n"
     "radcompare: byte in 'test.f' is 0x80, byte in 'test.d' is 0x0"),
    ('-v hf.f hf2.f', 1,
     'radcompare: data format is float\n'
     'radcompare: comparing inputs as 32-bit IEEE floats\n'
     'radcompare: relative difference between 0.25 and 0.5 exceeds epsilon of 0.25\n'
     'radcompare: 449433rd float values differ'),
    ('-v -rms 1 hf.f hf2.f', 1,
     'radcompare: data format is float\n'
     'radcompare: comparing inputs as 32-bit IEEE floats\n'
     'radcompare: relative difference between 0.25 and 0.5 exceeds epsilon of 0.25\n'
     'radcompare: 449433rd float values differ'),
    ('-v t1.txt t2.txt', 1,
     'radcompare: data format is TEXT_generic\n'
     'radcompare: comparing inputs as ASCII text\n'
     't2.txt: unexpected end-of-file'),
    ('-v -c# t1.txt t2.txt', 0,
     'radcompare: data format is TEXT_generic\n'
     "radcompare: comparing inputs as ASCII text, ignoring comments starting with '#'\n"
     "radcompare: relative RMS difference of reals in 't1.txt' and 't2.txt' is 0.0009995"),
    ('-v -c# -rel 0.01 t1.txt t2.txt', 0,
     'radcompare: data format is TEXT_generic\n'
     "radcompare: comparing inputs as ASCII text, ignoring comments starting with '#'\n"
     "radcompare: relative RMS difference of reals in 't1.txt' and 't2.txt' is 0.0009995"),
    ('-v t1.txt t3.txt', 1,
     'radcompare: data format is TEXT_generic\n'
     'radcompare: comparing inputs as ASCII text\n'
     'radcompare: relative difference between 1 and 1.5 exceeds epsilon of 0.25\n'
     "radcompare: inputs 't1.txt' and 't3.txt' differ at line 1|1\n"
     '------------- Mismatch -------------\n'
     't1.txt@1:\ta 1.0 2 "q x"\n'
     't3.txt@1:\ta 1.5 2 "q x"'),
    ('-v -max 1 -rms 1 t1.txt t3.txt', 1,
     'radcompare: data format is TEXT_generic\n'
     'radcompare: comparing inputs as ASCII text\n'
     't3.txt: unexpected end-of-file'),
    ('-v t1.txt t4.txt', 1,
     'radcompare: data format is TEXT_generic\n'
     'radcompare: comparing inputs as ASCII text\n'
     "radcompare: inputs 't1.txt' and 't4.txt' differ at line 1|1\n"
     '------------- Mismatch -------------\n'
     't1.txt@1:\ta 1.0 2 "q x"\n'
     't4.txt@1:\ta 1.0 2 "q y"'),
    ('-v t5.txt t6.txt', 0,
     'radcompare: data format is TEXT_generic\n'
     'radcompare: comparing inputs as ASCII text\n'
     "radcompare: relative RMS difference of reals in 't5.txt' and 't6.txt' is 0"),
    ('-v t1.txt test.hdr', 1,
     "radcompare: 't1.txt' format is TEXT_generic and 'test.hdr' is 32-bit_rle_rgbe"),
    ('-v test.hdr trunc.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     'radcompare: unexpected end-of-file'),
    ('-v bytes1.bin bytes2.bin', 1,
     'radcompare: data format is BINARY_unknown\n'
     'radcompare: comparing inputs as binary\n'
     "radcompare: binary files 'bytes1.bin' and 'bytes2.bin' differ at byte offset 513|513\n"
     "radcompare: byte in 'bytes1.bin' is 0x0, byte in 'bytes2.bin' is 0x7"),
    ('bytes1.bin bytes1.bin', 0,
     'radcompare: warning - identical inputs given'),
    ('-v -h test24.hdr test24.hdr', 0,
     'radcompare: warning - identical inputs given'),
    ('-v -h -rel 0.007 -rms 0.1 -max 1.5 r_test.hdr r_small.hdr', 0,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: relative RMS difference of reals in 'r_test.hdr' and 'r_small.hdr' is 0.016457"),
    ('-v -h -rel 0.007 -rms 0.01 -max 1.5 r_test.hdr r_small.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: relative RMS difference between 'r_test.hdr' and 'r_small.hdr' of 0.016457 exceeds limit of 0.01"),
    ('-v -h -rel 0.007 -rms 0.1 -max 0.05 r_test.hdr r_small.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     'radcompare: relative difference between 0.015319824 and 0.016377767 exceeds epsilon of 0.05\n'
     'radcompare: pixels at scanline 0 offset 47 differ\n'
     'r_test.hdr: (R,G,B)=(0.019104,0.0117798,0.0150757)\n'
     'r_small.hdr: (R,G,B)=(0.0198364,0.0125122,0.0167847)'),
    ('-v -h -rel 0.007 -rms 0.1 -max 1.5 r_test.hdr r_t130.hdr', 1,
     'radcompare: data format is 32-bit_rle_rgbe\n'
     'radcompare: comparing inputs as HDR images\n'
     "radcompare: relative RMS difference between 'r_test.hdr' and 'r_t130.hdr' of 0.18483 exceeds limit of 0.1"),
]


def build_inputs(radiance, work: Path) -> None:
    """The files the cases compare, made in ``work`` the way they were for the recording."""
    shutil.copy(PX / "test.hdr", work / "test.hdr")
    shutil.copy(PX / "false.hdr", work / "false.hdr")

    def sh(command: str) -> None:
        radiance.shell(command, cwd=work)

    sh("pvalue -g 2.2 -db test.hdr | pvalue -r -g 2.2 -db > test24.hdr")   # Radiance's recipe
    sh("pcomb -e 'ro=ri(1)*1.01;go=gi(1);bo=bi(1)' test.hdr > t101.hdr")
    sh("pcomb -e 'ro=ri(1)*1.3;go=gi(1);bo=bi(1)' test.hdr > t130.hdr")
    sh("pfilt -1 -x /2 -y /2 test.hdr > half.hdr")
    sh("pfilt -1 -e 2 test.hdr > exp2.hdr")
    sh("pfilt -1 -x 200 -y 200 -r .6 test.hdr > small.hdr")
    for name in ("test", "small", "t130"):      # the test suite's reduction, by Radiance's pfilt
        sh(f"pfilt -1 -r 1 -x 128 -y 128 -pa 1 {name}.hdr > r_{name}.hdr")
    sh("pvalue -h -H -df test.hdr > test.f")
    sh("pvalue -h -H -df t101.hdr > t101.f")
    sh("pvalue -h -H -dd test.hdr > test.d")
    for name, data in (("hf.f", "test.f"), ("hf2.f", "t101.f")):
        (work / name).write_bytes(b"#?RADIANCE\nFORMAT=float\n\n" + (work / data).read_bytes())
    (work / "t1.txt").write_text('a 1.0 2 "q x"\nb 3\n\n# c\n')
    (work / "t2.txt").write_text('a 1.001 2 "q x"\n\nb 3\n')
    (work / "t3.txt").write_text('a 1.5 2 "q x"\nb 3\n')
    (work / "t4.txt").write_text('a 1.0 2 "q y"\nb 3\n')
    (work / "t5.txt").write_text("x 1e3 7\n")
    (work / "t6.txt").write_text("x 1000 7.0\n")
    (work / "trunc.hdr").write_bytes((work / "test.hdr").read_bytes()[:100000])
    (work / "bytes1.bin").write_bytes(bytes(range(256)) * 4)
    (work / "bytes2.bin").write_bytes(bytes(range(256)) * 2 + b"\x07" + bytes(range(1, 256))
                                      + bytes(range(256)))


@pytest.fixture(scope="module")
def inputs(radiance, tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("radcompare")
    build_inputs(radiance, work)
    return work


def pyrad_radcompare(args: str, cwd: Path) -> tuple[int, str, str]:
    """`pyrad radcompare ARGS` in a fresh process: (exit status, stdout, stderr)."""
    result = run_pyrad("radcompare", *args.split(), cwd=cwd)
    return result.returncode, result.stdout.decode().rstrip("\n"), result.stderr.decode()


def radcompare_in_process(args: str, cwd: Path) -> tuple[int, str, str]:
    """The same through pyrad.cli.run_command in this process (the many recorded cases would
    pay pyrad's start-up each)."""
    from pyrad.cli import run_command

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = run_command("radcompare", args.split())
    finally:
        os.chdir(here)
    return status, out.getvalue().rstrip("\n"), err.getvalue()


def radiance_radcompare() -> str | None:
    return os.environ.get("PYRAD_RADCOMPARE") or shutil.which("radcompare")


@pytest.mark.oracle
@pytest.mark.parametrize("args, status, report", RECORDED, ids=[c[0] for c in RECORDED])
def test_reports_and_exit_status_are_radcompares(inputs, args, status, report):
    got_status, got_report, errors = radcompare_in_process(args, inputs)
    assert (got_status, got_report) == (status, report), errors


@pytest.mark.oracle
@pytest.mark.skipif(radiance_radcompare() is None, reason="no radcompare binary at hand "
                    "(pyradiance has none; set PYRAD_RADCOMPARE)")
def test_live_radcompare_agrees(inputs):
    """Every recorded case again, against a live radcompare (one test: it runs only where
    someone built Radiance's radcompare, never in CI)."""
    binary = radiance_radcompare()
    for args in [c[0] for c in RECORDED]:
        live = subprocess.run([binary, *args.split()], cwd=inputs, capture_output=True)
        report = live.stdout.decode().rstrip("\n").replace(binary + ":", "radcompare:")
        assert radcompare_in_process(args, inputs)[:2] == (live.returncode, report), args


@pytest.mark.oracle
@pytest.mark.parametrize("limits", ["-rel 0.007 -rms 0.1 -max 1.5", "-rel 0.007 -rms 0.01 -max 1.5",
                                    "-rel 0.007 -rms 0.1 -max 0.05"])
def test_reduce_reports_what_radcompare_says_of_radiances_reductions(inputs, limits):
    """--reduce on the full pictures reports what Radiance's radcompare says of the pictures
    Radiance's pfilt -1 -r 1 -x 128 -y 128 -pa 1 made of them (recorded above)."""
    recorded = {args: (status, report) for args, status, report in RECORDED}
    status, report = recorded[f"-v -h {limits} r_test.hdr r_small.hdr"]
    got = radcompare_in_process(f"-v -h {limits} --reduce test.hdr small.hdr", inputs)
    expected = report.replace("r_test.hdr", "test.hdr").replace("r_small.hdr", "small.hdr")
    assert got[:2] == (status, expected), got[2]


# ---------------------------------------------------------------------------------------------
def independent_measure(ref: np.ndarray, tst: np.ndarray, rel_min: float) -> tuple[float, float]:
    """radcompare's largest and RMS relative difference, written out plainly from
    radcompare.c's color_check/real_check (not pyrad's code)."""
    values = []
    for a, b in ((ref.astype(np.float64), tst.astype(np.float64)),):
        grey_a, grey_b = a.sum(axis=2) / 3.0, b.sum(axis=2) / 3.0
        r, g, bl = a[..., 0], a[..., 1], a[..., 2]
        pick = np.where(g > r, 1, 0)
        pick = np.where(bl > np.where(pick == 1, g, r), 2, pick)
        rows, cols = np.indices(pick.shape)
        for x, y in ((grey_a, grey_b), (a[rows, cols, pick], b[rows, cols, pick])):
            diff2 = (x - y) ** 2
            av2 = np.maximum(0.25 * (x * x + 2 * np.abs(x * y) + y * y), rel_min * rel_min)
            values.append(diff2 / av2)
    d2 = np.concatenate([v.ravel() for v in values])
    return float(np.sqrt(d2.max())), float(np.sqrt(d2.mean()))


@pytest.fixture(scope="module")
def pyrad_pictures(tmp_path_factory) -> Path:
    """Two pyrad renders of the tutorial-like box scene at different sizes and sampling, and
    pyrad's pfilt of one (pictures pyrad makes)."""
    work = tmp_path_factory.mktemp("radcompare_pyrad")
    scene = work / "scene.rad"
    scene.write_text("void plastic white 0 0 5 .7 .7 .7 0 0\n"
                     "void light bright 0 0 3 50 50 50\n"
                     "!genbox white room 4 3 3 -i\n"
                     "bright sphere lamp 0 0 4 2 1.5 2.5 .2\n"
                     "white sphere ball 0 0 4 2 .5 1.5 .5\n")
    octree = work / "scene.oct"
    octree.write_bytes(pc.pyrad_checked("oconv", scene.name, cwd=work))
    view = ["-vp", "2", "1.5", "0.2", "-vd", "0", "0", "1", "-vu", "0", "1", "0", "-vh", "70",
            "-vv", "45"]
    for name, size, extra in (("a.hdr", "96", []), ("b.hdr", "64", ["-ps", "2"])):
        (work / name).write_bytes(pc.pyrad_checked("rpict", *view, "-x", size, "-y", size,
                                                   *extra, octree.name, cwd=work))
    pc.pyrad_pfilt(work / "a.hdr", ["-1", "-x", "/2", "-y", "/2"], work / "a_half.hdr")
    return work


@pytest.mark.oracle
def test_numbers_on_pyrad_pictures_are_the_measure(radiance, pyrad_pictures):
    """--reduce --stats on a render pair of different sizes reports the measure computed
    independently from the oracle's pfilt reduction and pvalue decoding; the verdict follows
    the limits."""
    work = pyrad_pictures
    ref = pc.reduce_picture(radiance, work / "a.hdr", work)
    tst = pc.reduce_picture(radiance, work / "b.hdr", work)
    largest, rms = independent_measure(ref, tst, 0.007)
    status, report, errors = pyrad_radcompare(
        "-h -rel 0.007 -rms 10 -max -1 --reduce --stats a.hdr b.hdr", work)
    assert status == 0, errors
    assert f"largest {largest:.5g}, RMS {rms:.5g}" in report
    limit = rms * 0.9
    status, report, _ = pyrad_radcompare(f"-h -rel 0.007 -rms {limit} -max -1 --reduce a.hdr "
                                         f"b.hdr", work)
    assert status == 1
    assert report == (f"radcompare: relative RMS difference between 'a.hdr' and 'b.hdr' of "
                      f"{rms:.5g} exceeds limit of {limit:.5g}")


@pytest.mark.oracle
def test_pyrad_pfilt_output_compares_with_radiances(radiance, pyrad_pictures):
    """pyrad's pfilt and Radiance's pfilt of one render: within Radiance's own px-test
    limits, and pyrad radcompare's RMS is the independent one."""
    work = pyrad_pictures
    pc.radiance_pfilt(radiance, work / "a.hdr", ["-1", "-x", "/2", "-y", "/2"],
                      work / "r_half.hdr")
    status, report, errors = pyrad_radcompare("-v -h -rms 0.07 -rel 1e-6 -max 0.2 r_half.hdr "
                                              "a_half.hdr", work)
    assert status == 0, report + errors
    rms = independent_measure(pc.picture_values(radiance, work / "r_half.hdr"),
                              pc.picture_values(radiance, work / "a_half.hdr"), 1e-6)[1]
    assert report.splitlines()[-1] == ("radcompare: relative RMS difference of reals in "
                                       f"'r_half.hdr' and 'a_half.hdr' is {rms:.5g}")


@pytest.mark.oracle
def test_the_suites_measure_is_radcompares_verdict(radiance, pyrad_pictures):
    """picture_compare's Comparison passes exactly when pyrad radcompare -rel 0.007 -rms 0.1
    -max 1.5 --reduce exits 0: one comparison for tests and users."""
    work = pyrad_pictures
    comparison = pc.compare_pictures(radiance, work / "a.hdr", work / "b.hdr", work)
    status = pyrad_radcompare("-h -rel 0.007 -rms 0.1 -max 1.5 --reduce a.hdr b.hdr", work)[0]
    assert status == (0 if comparison.passes() else 1)
    largest, rms = independent_measure(pc.reduce_picture(radiance, work / "a.hdr", work),
                                       pc.reduce_picture(radiance, work / "b.hdr", work), 0.007)
    assert comparison.max == pytest.approx(largest, rel=1e-12)
    assert comparison.rms == pytest.approx(rms, rel=1e-12)


def test_reduce_is_radiances_pfilt(radiance, tmp_path):
    """--reduce's in-process reduction gives the very values Radiance's pfilt -1 -r 1 -x 128
    -y 128 -pa 1 writes, on Radiance's px picture and a 2:1 crop of it."""
    from pyrad.image import read_picture
    from pyrad.image.compare import reduce_128

    shutil.copy(PX / "test.hdr", tmp_path / "test.hdr")
    radiance.shell("pcompos -x 544 -y 272 test.hdr 0 -136 > wide.hdr", cwd=tmp_path)
    for name in ("test.hdr", "wide.hdr"):
        rgb, header = read_picture(tmp_path / name)
        ours = reduce_128(rgb, header)
        theirs = pc.reduce_picture(radiance, tmp_path / name, tmp_path)
        assert ours.shape == theirs.shape
        assert np.array_equal(ours, theirs)


def test_outputs_heatmap_and_difference_picture(tmp_path):
    from pyrad.image import read_picture, write_picture

    ref = np.full((20, 30, 3), 0.5, dtype=np.float32)
    tst = ref.copy()
    tst[5, 7] = (1.0, 0.5, 0.5)
    write_picture(tmp_path / "r.hdr", ref)
    write_picture(tmp_path / "t.hdr", tst)
    status, report, errors = pyrad_radcompare("-h --diff d.hdr --heatmap h.png r.hdr t.hdr",
                                              tmp_path)
    assert status == 1, errors
    assert "pixels at scanline 5 offset 7 differ" in report
    diff, _ = read_picture(tmp_path / "d.hdr")
    assert diff[5, 7, 0] == pytest.approx(0.5, rel=0.02)          # RGBE rounding of both
    assert np.argwhere(diff.max(axis=2) > 0).tolist() == [[5, 7]]
    import imageio.v3 as iio

    heat = iio.imread(tmp_path / "h.png")
    assert heat.shape[1] == 100 + 30              # the legend, then the picture
    picture = heat[-20:, 100:]
    marked = np.argwhere(np.any(picture != picture[0, 0], axis=2))
    assert marked.tolist() == [[5, 7]]


def test_usage_errors_exit_2(tmp_path):
    for args in ("", "only_one.hdr", "-q a b", "--nonsense a b", "-rel"):
        status, _, errors = pyrad_radcompare(args, tmp_path)
        assert status == 2, args
        assert "Traceback" not in errors
    status, _, errors = pyrad_radcompare("missing1.hdr missing2.hdr", tmp_path)
    assert status == 2 and "cannot open for reading" in errors
