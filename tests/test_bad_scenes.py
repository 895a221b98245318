"""Bad scenes through `pyrad oconv` + `pyrad rpict` as a user runs them: each gives one clear
error naming file:line, or a defined fallback with a warning; never a traceback, never a
non-finite pixel, never a stray Python warning."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import read_picture

BASE = """void light bright 0 0 3 1000 1000 1000
bright source sun 0 0 4 1 1 1 2
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon floor 0 0 12 -5 -5 0  5 -5 0  5 5 0  -5 5 0
"""
BAD_LINE = BASE.count("\n") + 1            # the first line after BASE
VIEW = ["-vtv", "-vp", "0", "-8", "4", "-vd", "0", "1", "-0.5", "-vh", "50", "-vv", "50",
        "-x", "24", "-y", "24", "-ps", "1"]


def textured_ball(kind: str, args: str) -> str:
    return (f"void {kind} bad {args}\n"
            "bad plastic bumpy 0 0 5 .5 .5 .5 0 0\n"
            "bumpy sphere ball 0 0 4 0 0 1 1\n")


def render(tmp_path, scene_text: str):
    """oconv then rpict in tmp_path: (oconv result, rpict result or None, picture or None)."""
    (tmp_path / "s.rad").write_text(BASE + scene_text)
    oconv = run_pyrad("oconv", "s.rad", cwd=tmp_path)
    assert b"Traceback" not in oconv.stderr, oconv.stderr.decode()
    if oconv.returncode != 0:
        return oconv, None, None
    (tmp_path / "s.oct").write_bytes(oconv.stdout)
    rpict = run_pyrad("rpict", *VIEW, "-o", "s.hdr", "s.oct", cwd=tmp_path)
    assert b"Traceback" not in rpict.stderr, rpict.stderr.decode()
    picture = None
    if rpict.returncode == 0:
        picture, _ = read_picture(tmp_path / "s.hdr")
    else:
        assert not (tmp_path / "s.hdr").exists()          # no half-written picture
    return oconv, rpict, picture


def only_pyrad_messages(*results) -> None:
    """Every stderr line is pyrad's own (no numpy RuntimeWarning, no Python warning text)."""
    for result in results:
        for line in result.stderr.decode(errors="replace").splitlines():
            assert line.startswith("pyrad"), f"stray message: {line!r}"


def finite_picture(picture) -> None:
    assert picture is not None
    assert np.isfinite(picture).all()
    assert picture.max() < 1e30
    assert picture.max() > 0.01                            # the lit floor is there


# ---------------------------------------------------------------------------------------------
# degenerate geometry: dropped with a warning naming file:line
@pytest.mark.parametrize("text, what", [
    ("grey polygon flat 0 0 9 0 0 1  1 1 1  2 2 1\n", "zero area"),
    ("grey sphere ball 0 0 4 0 0 1 0\n", "zero radius"),
])
def test_degenerate_surfaces_are_dropped_with_a_warning(tmp_path, text, what):
    oconv, rpict, picture = render(tmp_path, text)
    assert oconv.returncode == 0 and rpict.returncode == 0
    messages = (oconv.stderr + rpict.stderr).decode()
    assert f"s.rad:{BAD_LINE}" in messages and what in messages
    only_pyrad_messages(oconv, rpict)
    finite_picture(picture)


# ---------------------------------------------------------------------------------------------
# textures whose normal goes bad
def test_perturbation_that_cancels_the_normal_warns_and_keeps_the_normal(tmp_path):
    """Radiance: "illegal normal perturbation" and the unperturbed normal (raynormal)."""
    oconv, rpict, picture = render(tmp_path, textured_ball("texfunc", "4 -Nx -Ny -Nz . 0 0"))
    assert rpict.returncode == 0
    assert "illegal normal perturbation" in rpict.stderr.decode()
    only_pyrad_messages(oconv, rpict)
    finite_picture(picture)
    (tmp_path / "plain").mkdir()
    _, _, plain = render(tmp_path / "plain", textured_ball("texfunc", "4 0 0 0 . 0 0"))
    assert np.array_equal(picture, plain)                  # exactly the untextured ball


def test_infinite_perturbation_is_left_out_with_a_warning(tmp_path):
    oconv, rpict, picture = render(tmp_path, textured_ball("texfunc", "4 1e300*1e300*Nx 0 0 . 0 0"))
    assert rpict.returncode == 0
    message = rpict.stderr.decode()
    assert f"s.rad:{BAD_LINE}" in message and "not finite" in message
    only_pyrad_messages(oconv, rpict)
    finite_picture(picture)


def test_overflowing_perturbation_gives_no_stray_warning(tmp_path):
    oconv, rpict, picture = render(tmp_path, textured_ball("texfunc", "4 exp(1000*Nx) 0 0 . 0 0"))
    assert rpict.returncode == 0
    finite_picture(picture)
    only_pyrad_messages(oconv, rpict)


def test_overflowing_colour_gives_no_stray_warning(tmp_path):
    oconv, rpict, picture = render(tmp_path, textured_ball("colorfunc", "4 exp(1000*Nx) 1 1 . 0 0"))
    assert rpict.returncode == 0
    # Colours beyond what RGBE holds are clamped to its largest value, never Inf or NaN.
    assert picture is not None and np.isfinite(picture).all()
    only_pyrad_messages(oconv, rpict)


@pytest.mark.parametrize("expression", ["(Nx-Nx)/(Nx-Nx)", "sqrt(-1-Nx*Nx)"])
def test_nan_expressions_give_finite_pictures(tmp_path, expression):
    """pyrad.cal maps NaN results to 0 (Radiance's calcomp returns 0 after a domain error)."""
    oconv, rpict, picture = render(tmp_path, textured_ball("texfunc", f"4 {expression} 0 0 . 0 0"))
    assert rpict.returncode == 0
    only_pyrad_messages(oconv, rpict)
    finite_picture(picture)


def test_overflowing_constant_is_an_error_naming_the_line(tmp_path):
    oconv, rpict, picture = render(tmp_path, textured_ball("texfunc", "4 exp(1000) 0 0 . 0 0"))
    failed = rpict if rpict is not None else oconv
    assert failed.returncode == 1
    message = failed.stderr.decode()
    assert f"s.rad:{BAD_LINE}" in message and "error" in message
    assert len(message.strip().splitlines()) == 1
    assert picture is None


# ---------------------------------------------------------------------------------------------
# missing files
@pytest.mark.parametrize("text, missing", [
    ("void colorpict pic 7 red green blue nosuch.hdr picture.cal pic_u pic_v 0 0\n"
     "pic plastic pp 0 0 5 .5 .5 .5 0 0\npp sphere ball 0 0 4 0 0 1 1\n", "nosuch.hdr"),
    ("void brightfunc bf 2 f nosuch.cal 0 0\n"
     "bf plastic pp 0 0 5 .5 .5 .5 0 0\npp sphere ball 0 0 4 0 0 1 1\n", "nosuch.cal"),
    ("void texfunc tf 4 a b c nosuch.cal 0 0\n"
     "tf plastic pp 0 0 5 .5 .5 .5 0 0\npp sphere ball 0 0 4 0 0 1 1\n", "nosuch.cal"),
])
def test_missing_files_are_one_error_naming_file_and_line(tmp_path, text, missing):
    oconv, rpict, _ = render(tmp_path, text)
    assert oconv.returncode == 1 and rpict is None
    message = oconv.stderr.decode().strip()
    assert len(message.splitlines()) == 1
    assert message.startswith("pyrad oconv: error:")
    assert f"s.rad:{BAD_LINE}" in message and missing in message
    assert oconv.stdout == b""
