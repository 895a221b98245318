"""Every picture command reads OpenEXR (issue 17), through pyrad.image's one reader.

The EXR files here are written by the OpenEXR library itself (not by pyrad's writer), as half
and as float pixels; the .hdr holds the same pixels. The pixels are Radiance RGBE values that
half floats hold exactly, so each command must give the same numbers from either file: the
same pixel bytes, the same printed values, the same PNG.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyrad.cli import run_command
from pyrad.image import Header, read_picture, write_picture

H, W = 23, 37


def _rgbe_values(rng) -> np.ndarray:
    """Pixels that are exact RGBE values ((m + 0.5) * 2**(e - 136), the largest mantissa of a
    pixel at least 128) and exact half floats too (9 significant bits, 2**-15 to 256)."""
    e = rng.integers(122, 137, (H, W, 1))
    m = rng.integers(0, 256, (H, W, 3))
    top = rng.integers(0, 3, (H, W))
    np.put_along_axis(m, top[..., None], rng.integers(128, 256, (H, W, 1)), axis=2)
    rgb = ((m + 0.5) * np.exp2(e - 136.0)).astype(np.float32)
    rgb[5:8, 3:30] = rgb[5, 3]                  # runs
    rgb[12, 10:14] = 0.0                        # black pixels
    rgb[15, 20] = [249.5, 180.5, 255.5]         # hot
    return rgb


def _write_exr_with_library(path, rgb, half: bool) -> None:
    import OpenEXR

    pixels = rgb.astype(np.float16) if half else rgb
    assert np.array_equal(pixels.astype(np.float32), rgb)
    header = {"compression": OpenEXR.PIZ_COMPRESSION if half else OpenEXR.ZIP_COMPRESSION,
              "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": pixels}).write(str(path))


@pytest.fixture(scope="module")
def pictures(tmp_path_factory):
    folder = tmp_path_factory.mktemp("exr_input")
    rgb = _rgbe_values(np.random.default_rng(17))
    write_picture(folder / "p.hdr", rgb)
    back, _ = read_picture(folder / "p.hdr")
    assert np.array_equal(back, rgb)             # the .hdr holds exactly these pixels
    _write_exr_with_library(folder / "half.exr", rgb, half=True)
    _write_exr_with_library(folder / "float.exr", rgb, half=False)
    return folder


def _run(args, capfdbinary) -> bytes:
    status = run_command(args[0], args[1:])
    out = capfdbinary.readouterr()
    assert status == 0, out.err.decode(errors="replace")
    return out.out


def _header_and_body(data: bytes) -> tuple[list[bytes], bytes]:
    end = data.index(b"\n\n")
    return data[:end].split(b"\n"), data[end + 2:]


EXR_NAMES = ["half.exr", "float.exr"]

# commands whose output is a Radiance picture: the pixels (resolution line on) must be equal
PICTURE_CASES = [
    ["pflip", "-h", "-v"],
    ["pflip", "-h", "-c"],
    ["pfilt"],
    ["pfilt", "-x", "/2", "-y", "/2", "-r", "0.6"],
    ["pfilt", "-1", "-e", "+1", "-x", "20", "-y", "12"],
    ["pfilt", "-x", "/2", "-y", "/2", "-n", "6", "-h", "100"],
    ["pfilt", "-x", "/3", "-y", "/3", "-m", "0.3"],
]


@pytest.mark.parametrize("exr", EXR_NAMES)
@pytest.mark.parametrize("args", PICTURE_CASES, ids=" ".join)
def test_picture_commands_read_exr_as_the_hdr(pictures, exr, args, capfdbinary, monkeypatch):
    monkeypatch.chdir(pictures)
    lines_hdr, body_hdr = _header_and_body(_run([*args, "p.hdr"], capfdbinary))
    lines_exr, body_exr = _header_and_body(_run([*args, exr], capfdbinary))
    assert body_exr == body_hdr
    def values(lines):      # where FORMAT goes follows the input's header; not its value
        return sorted(ln for ln in lines if ln.startswith((b"EXPOSURE=", b"PIXASPECT=",
                                                           b"FORMAT=")))

    assert values(lines_exr) == values(lines_hdr)


@pytest.mark.parametrize("exr", EXR_NAMES)
@pytest.mark.parametrize("args", [
    ["pvalue", "-h"], ["pvalue", "-h", "-H", "-df"], ["pvalue", "-h", "-H", "-b", "-d"],
    ["pvalue", "-h", "-u", "-o", "-e", "+1"], ["ra_png"], ["ra_png", "-e", "-2", "-g", "2.2"],
    ["ra_tiff"], ["getinfo", "-d"],
], ids=" ".join)
def test_value_and_ldr_commands_read_exr_as_the_hdr(pictures, exr, args, capfdbinary,
                                                    monkeypatch):
    monkeypatch.chdir(pictures)
    ours = _run([*args, "p.hdr"], capfdbinary)
    theirs = _run([*args, exr], capfdbinary)
    if args[0] == "getinfo":
        ours, theirs = ours.split(b": ", 1)[1], theirs.split(b": ", 1)[1]
    assert theirs == ours and len(ours) > 10


@pytest.mark.parametrize("exr", EXR_NAMES)
def test_standard_input_and_other_readers(pictures, exr, capfdbinary, monkeypatch):
    """An EXR on standard input is known by its magic number; ximage, ra_exr -r and
    read_picture give the .hdr's pixels too."""
    import io
    import sys

    monkeypatch.chdir(pictures)
    data = (pictures / exr).read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    _, body = _header_and_body(_run(["pflip", "-v"], capfdbinary))
    _, expected = _header_and_body(_run(["pflip", "-v", "p.hdr"], capfdbinary))
    assert body == expected
    for name in ("p.hdr", exr):
        _run(["ximage", "--no-window", "--png", f"{name}.png", name], capfdbinary)
    assert (pictures / f"{exr}.png").read_bytes() == (pictures / "p.hdr.png").read_bytes()
    _run(["ra_exr", "-r", exr, f"{exr}.hdr"], capfdbinary)
    rgb, _ = read_picture(pictures / "p.hdr")
    assert np.array_equal(read_picture(pictures / f"{exr}.hdr")[0], rgb)
    assert np.array_equal(read_picture(pictures / exr)[0], rgb)


def test_getinfo_prints_the_header_an_exr_carries(pictures, capfdbinary, monkeypatch):
    monkeypatch.chdir(pictures)
    header = Header()
    header.add_command(["rpict", "-vf", "camera.vp", "scene.oct"])
    header.add_line("EXPOSURE=0.5")
    rgb, _ = read_picture(pictures / "p.hdr")
    write_picture(pictures / "with_header.exr", rgb, header)
    out = _run(["getinfo", "with_header.exr", "float.exr"], capfdbinary).decode()
    assert out == ("with_header.exr:\n\t#?RADIANCE\n\trpict -vf camera.vp scene.oct\n"
                   "\tEXPOSURE=0.5\n\t\nfloat.exr:\n\t#?RADIANCE\n\t\n")
    out = _run(["getinfo", "+d", "float.exr"], capfdbinary).decode()
    assert out == f"float.exr:\n\t#?RADIANCE\n\t\n\t-Y {H:8d} +X {W:8d}\n"
    # what the picture commands see is what getinfo shows: pvalue -o undoes that EXPOSURE
    assert b"EXPOSURE=0.5" in _run(["pvalue", "-H", "with_header.exr"], capfdbinary)
    assert _run(["pvalue", "-h", "-H", "-o", "with_header.exr"], capfdbinary) == \
        _run(["pvalue", "-h", "-H", "-e", "2", "p.hdr"], capfdbinary)


def test_getinfo_knows_the_exr_magic_number():
    from pyrad.commands import getinfo
    from pyrad.image import EXR_MAGIC

    assert getinfo._EXR_MAGIC == EXR_MAGIC
