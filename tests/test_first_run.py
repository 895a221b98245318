"""The README's first run: the light probe's orientation (checked with Radiance's own rtrace
and angmap.cal), `pyrad demo` at small sizes, and (slow) the two Quick start commands run
exactly as printed in a fresh clone."""

from __future__ import annotations

import os
import re
import subprocess

import numpy as np
import pytest

from pyrad.commands.demo import PROBE_FLIP, PROBE_VIEW
from tests.conftest import REPO, run_pyrad

# Four small coloured glows in gensky's world (x east, y north, z up) and where angmap.cal
# must find them in the tutorial's y-up world (tutorial +z = south, +y = zenith, +x = east).
MARKERS = {  # name: (sky direction, colour, tutorial direction)
    "east": ((1, 0, 0), (1, 0, 0), (1, 0, 0)),
    # exactly -z is angmap.cal's singular point (it maps to the centre): look 10 degrees off
    "north": ((0, 1, 0), (0, 1, 0), (0.1736, 0, -0.9848)),
    "zenith": ((0, 0, 1), (0, 0, 1), (0, 1, 0)),
    "south": ((0, -1, 0), (1, 1, 0), (0, 0, 1)),
}
MARKER_SKY = "".join(
    f"void glow {name}_glow\n0\n0\n4 {c[0]} {c[1]} {c[2]} 0\n"
    f"{name}_glow source {name}\n0\n0\n4 {d[0]} {d[1]} {d[2]} 40\n"
    for name, (d, c, _) in MARKERS.items())
ENVIRONMENT = """
void colorpict probe_image
7 red green blue probe.hdr angmap.cal u v
0
0
probe_image glow light_probe
0
0
4 1 1 1 0
light_probe source environment
0
0
4 0 1 0 360
"""
RAYS = "".join(f"0 0 0 {t[0]} {t[1]} {t[2]}\n" for _, _, t in MARKERS.values())


def _check_markers(values: np.ndarray) -> None:
    for (name, (_, colour, _)), value in zip(MARKERS.items(), values):
        assert np.allclose(value, colour, atol=0.05), (name, value)


@pytest.mark.oracle
def test_probe_view_puts_each_direction_where_angmap_reads_it(tmp_path, radiance):
    """Radiance alone: its rpict with the demo's probe view and pflip, read back through
    angmap.cal by its rtrace, finds each marker in the tutorial direction it belongs to."""
    (tmp_path / "markers.rad").write_text(MARKER_SKY)
    (tmp_path / "env.rad").write_text(ENVIRONMENT)
    radiance.shell(f"oconv markers.rad > m.oct && rpict -w {PROBE_VIEW} -x 128 -y 128 -ps 1 "
                   f"m.oct > raw.hdr && pflip {PROBE_FLIP} raw.hdr probe.hdr && "
                   f"oconv env.rad > env.oct", cwd=tmp_path)
    out = radiance.shell("rtrace -h -w -ov env.oct", cwd=tmp_path, input=RAYS.encode())
    _check_markers(np.loadtxt(out.decode().splitlines()))


def test_pyrad_probe_chain_finds_the_markers(tmp_path):
    """The same with pyrad's rpict, pflip, oconv and rtrace (the demo's own commands)."""
    (tmp_path / "markers.rad").write_text(MARKER_SKY)
    (tmp_path / "env.rad").write_text(ENVIRONMENT)
    steps = [("m.oct", ["oconv", "markers.rad"]),
             ("raw.hdr", ["rpict", "-w", *PROBE_VIEW.split(), "-x", "128", "-y", "128",
                          "-ps", "1", "m.oct"]),
             ("probe.hdr", ["pflip", *PROBE_FLIP.split(), "raw.hdr"]),
             ("env.oct", ["oconv", "env.rad"])]
    for output, args in steps:
        (tmp_path / output).write_bytes(run_pyrad(*args, cwd=tmp_path, check=True).stdout)
    out = run_pyrad("rtrace", "-h", "-w", "-ov", "env.oct", cwd=tmp_path,
                    input=RAYS.encode(), check=True).stdout
    _check_markers(np.loadtxt(out.decode().splitlines()))


@pytest.mark.oracle
def test_demo_without_ambient_writes_valid_pictures(tmp_path, radiance):
    result = run_pyrad("demo", "--size", "60", "--ab", "0", "--probe-size", "64",
                       "--dir", str(tmp_path), cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode()
    printed = result.stdout.decode()
    assert "$ pyrad rpict -x 60 -y 60 -t 30 -ab 0" in printed and "done in" in printed
    _assert_valid_outputs(tmp_path, radiance, width=60)


def test_demo_bad_option_is_one_clear_error(tmp_path):
    result = run_pyrad("demo", "--size", "0", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.decode().strip() == "pyrad demo: error: option --size 0: out of range"


def _assert_valid_outputs(directory, radiance, width=None):
    info = radiance.run("getinfo", "-d", directory / "render.hdr").stdout.decode()
    match = re.search(r"-Y\s+(\d+)\s+\+X\s+(\d+)", info)
    assert match, info
    if width is not None:
        assert int(match.group(2)) == width
    values = radiance.run("pvalue", "-h", "-H", "-d", directory / "render.hdr").stdout.split()
    numbers = np.array(values, dtype=float)
    assert np.isfinite(numbers).all() and numbers.max() > 0
    import imageio.v3 as iio
    png = iio.imread(directory / "render.png")
    assert png.shape == (int(match.group(1)), int(match.group(2)), 3) and png.max() > 0


def readme_quick_start_commands() -> list[str]:
    text = (REPO / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 2, commands
    return commands


def test_readme_quick_start_is_setup_plus_demo_then_the_ci_test_command():
    first, second = readme_quick_start_commands()
    assert "python3 -m venv .venv" in first and "pip install -e" in first
    assert first.endswith("pyrad demo")
    assert second in (REPO / ".ci" / "run").read_text()


@pytest.mark.slow
@pytest.mark.oracle
def test_readme_commands_in_a_fresh_clone(tmp_path, radiance):
    clone = tmp_path / "pyrad"
    subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if ".venv" not in p)
    first, second = readme_quick_start_commands()
    result = subprocess.run(["bash", "-c", first], cwd=clone, env=env, timeout=3 * 3600)
    assert result.returncode == 0, "the first README command failed"
    _assert_valid_outputs(clone, radiance)
    result = subprocess.run(["bash", "-c", ". .venv/bin/activate && " + second], cwd=clone,
                            env=env, timeout=3600)
    assert result.returncode == 0, "the README's test command failed in the clone"
