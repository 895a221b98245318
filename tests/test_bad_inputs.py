"""Issue 12 items 8, 11, 18 and 19: damaged pictures and wrong files named as inputs give
one error line, never a traceback or an allocation the file cannot back."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.cli import run_command
from pyrad.image import least_scanline_bytes, write_picture
from pyrad.image.rgbe import encode_scanlines, float_to_rgbe

HUGE = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 999999 +X 999999\n\x01\x01\x01\x80"


def single_error(capfd, status) -> str:
    out, err = capfd.readouterr()
    assert status == 1, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("command", [
    ["pfilt", "huge.hdr"], ["pflip", "-h", "huge.hdr"], ["pvalue", "huge.hdr"],
    ["ra_png", "huge.hdr", "o.png"], ["ra_tiff", "huge.hdr", "o.tif"],
    ["ra_exr", "huge.hdr", "o.exr"], ["ximage", "--png", "o.png", "huge.hdr"],
])
def test_picture_declaring_more_pixels_than_it_holds(tmp_path, monkeypatch, capfd, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "huge.hdr").write_bytes(HUGE)
    err = single_error(capfd, run_command(command[0], command[1:]))
    assert "999999 x 999999" in err and "huge.hdr" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.hdr"]


def test_colorpict_of_a_damaged_picture_is_one_error(tmp_path):
    (tmp_path / "huge.hdr").write_bytes(HUGE)
    (tmp_path / "s.rad").write_text("void colorpict pic\n7 red green blue huge.hdr . Px Pz\n"
                                    "0\n0\npic plastic pp\n0\n0\n5 1 1 1 0 0\n"
                                    "pp sphere s\n0\n0\n4 0 0 0 1\n")
    (tmp_path / "s.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    result = run_pyrad("rpict", "-x", "8", "-y", "8", "-av", "1", "1", "1", "-vp", "0", "-3",
                       "0", "-vd", "0", "1", "0", "-o", "p.hdr", "s.oct", cwd=tmp_path)
    assert result.returncode == 1 and b"Traceback" not in result.stderr
    assert b"999999 x 999999" in result.stderr and not (tmp_path / "p.hdr").exists()


@pytest.mark.parametrize("width", [1, 2, 7, 8, 127, 128, 255, 256, 1000, 70000])
def test_the_size_bound_admits_the_most_compressed_pictures(tmp_path, width):
    """A uniform picture compresses best; its real encoding is never below the bound."""
    rgb = np.full((3, width, 3), 0.5, np.float32)
    encoded = encode_scanlines(float_to_rgbe(rgb))
    assert len(encoded) >= 3 * least_scanline_bytes(width)
    write_picture(tmp_path / "u.hdr", rgb)
    from pyrad.image import read_picture
    assert read_picture(tmp_path / "u.hdr")[0].shape == (3, width, 3)


def test_old_style_run_lengths_at_the_bound_are_read():
    """Radiance's old run-length records (1,1,1,count) multiply by 256 each: one pixel and
    two records make a 300-pixel scanline in 12 bytes; records alone (repeating the scanline
    before) would take 8, the bound for 300."""
    from pyrad.image import PictureFile
    data = (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 300\n"
            + bytes([128, 64, 32, 129]) + bytes([1, 1, 1, 43]) + bytes([1, 1, 1, 1]))
    assert least_scanline_bytes(300) == 8
    picture = PictureFile(data, "old.hdr")
    colrs = picture.read_colrs()
    assert colrs.shape == (1, 300, 4) and (colrs == [128, 64, 32, 129]).all()


def test_ambient_file_naming_a_directory(tmp_path, capfd):
    (tmp_path / "s.rad").write_text("void plastic p\n0\n0\n5 .5 .5 .5 0 0\n"
                                    "p sphere s\n0\n0\n4 0 0 0 1\n")
    (tmp_path / "s.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    (tmp_path / "amb").mkdir()
    for program, extra in (("rpict", ["-x", "4", "-y", "4", "-vp", "0", "-3", "0", "-vd", "0",
                                      "1", "0"]), ("rtrace", [])):
        result = run_pyrad(program, "-ab", "1", "-af", "amb", *extra, "s.oct",
                           input=b"0 0 -3 0 1 0\n", cwd=tmp_path)
        assert result.returncode == 1 and b"Traceback" not in result.stderr
        assert b'ambient file "amb": not a regular file' in result.stderr


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "junk"])
def test_unusable_exposure_is_named_as_written(tmp_path, monkeypatch, capfd, value):
    monkeypatch.chdir(tmp_path)
    write_picture(tmp_path / "p.hdr", np.ones((2, 2, 3), np.float32))
    data = (tmp_path / "p.hdr").read_bytes().replace(b"\n\n", f"\nEXPOSURE={value}\n\n".encode(),
                                                      1)
    (tmp_path / "e.hdr").write_bytes(data)
    err = single_error(capfd, run_command("pvalue", ["-o", "-h", "-H", "e.hdr"]))
    assert f"EXPOSURE={value}," in err


def test_truncated_exr_is_one_error_line_and_nothing_on_stdout(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    write_picture(tmp_path / "p.hdr", np.random.default_rng(1).random((8, 8, 3),
                                                                        ).astype(np.float32))
    assert run_command("ra_exr", ["p.hdr", "p.exr"]) == 0
    whole = (tmp_path / "p.exr").read_bytes()
    capfd.readouterr()
    for size in range(8, len(whole) - 1, 7):
        (tmp_path / "t.exr").write_bytes(whole[:size])
        status = run_command("ra_exr", ["-r", "t.exr"])
        out, err = capfd.readouterr()
        assert status == 1 and out == "", (size, out)
        assert err.count("\n") == 1 and "0 parts" not in err, (size, err)


def test_many_spheres_reaching_past_the_float_range_compile_and_render(tmp_path):
    """Their boxes reach infinity, so every split cost of the quadric tree is NaN (found by
    tests/test_fuzz_end_to_end.py): the tree splits at the median instead of failing."""
    spheres = "".join(f"p sphere s{i}\n0\n0\n4 {i} 0 -1e308 1e308\n" for i in range(12))
    (tmp_path / "s.rad").write_text("void plastic p\n0\n0\n5 .5 .5 .5 0 0\n" + spheres)
    (tmp_path / "s.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    result = run_pyrad("rpict", "-x", "4", "-y", "4", "-av", "1", "1", "1", "-vp", "0", "0",
                       "1", "-vd", "0", "0", "-1", "-vu", "0", "1", "0", "-o", "p.hdr", "s.oct",
                       cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    from pyrad.image import read_picture
    assert np.isfinite(read_picture(tmp_path / "p.hdr")[0]).all()


@pytest.mark.parametrize("material", ["glow g\n0\n0\n4 1 1 1 0",
                                      "plastic g\n0\n0\n5 .5 .5 .5 0 0"])
@pytest.mark.parametrize("centre", ["0 0 0", "0 0 -1e308"])
def test_spheres_of_radius_1e308_trace_as_in_radiance(tmp_path, radiance, material, centre):
    """Issue 12 item 25 said Radiance renders such spheres where pyrad loses them; Radiance
    6's rtrace gives 0 for these rays (inside, and just above the top of one centred at
    -1e308), and so does pyrad: the test pins the agreement and that nothing fails."""
    (tmp_path / "b.rad").write_text(f"void {material}\ng sphere big\n0\n0\n4 {centre} 1e308\n")
    (tmp_path / "b.oct").write_bytes(run_pyrad("oconv", "b.rad", cwd=tmp_path,
                                               check=True).stdout)
    radiance_octree = radiance.run("oconv", "b.rad", cwd=tmp_path).stdout
    (tmp_path / "r.oct").write_bytes(radiance_octree)
    rays = b"0 0 1 0 0 -1\n0 0 1 0 0 1\n0 0 0 1 0 0\n"
    ours = run_pyrad("rtrace", "-h", "-w", "-av", "1", "1", "1", "-ov", "b.oct", input=rays,
                     cwd=tmp_path, check=True).stdout.split()
    theirs = radiance.run("rtrace", "-h", "-w", "-av", "1", "1", "1", "-ov", "r.oct",
                          input=rays, cwd=tmp_path).stdout.split()
    assert [float(v) for v in ours] == [float(v) for v in theirs]
