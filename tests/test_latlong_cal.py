"""cal/latlong.cal read by colorpict, in pyrad's rtrace and in Radiance's (RAYPATH with pyrad's
cal/ directory, as conftest's Radiance.env sets it), for directions whose (u, v) is known.

The probe is a 2:1 picture whose pixels hold their own colorpict coordinates: red = u / 2,
green = v, with colorpict's u running 0..2 across a 2:1 picture and v 0..1 bottom to top, pixel
k of n at k/(n-1) (Radiance's data.c). colorpict interpolates linearly between pixels, so the
colour a ray sees tells the (u, v) latlong.cal gave its direction.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad

WIDTH, HEIGHT = 256, 128
SIN45 = np.sqrt(0.5)
# direction -> (u, v) from latlong.cal's definition: -z at the centre, +x to its right, +z at
# both edges, +y the top row; elevation e gives v = 0.5 + e/pi, azimuth a from -z towards +x
# gives u = 1 + a/pi
KNOWN = [
    ((0, 0, -1), (1.0, 0.5)), ((1, 0, 0), (1.5, 0.5)), ((-1, 0, 0), (0.5, 0.5)),
    ((SIN45, 0, -SIN45), (1.25, 0.5)), ((-SIN45, 0, -SIN45), (0.75, 0.5)),
    ((0, SIN45, -SIN45), (1.0, 0.75)), ((0, -SIN45, -SIN45), (1.0, 0.25)),
    ((1, 1, 0), (1.5, 0.75)), ((0.2, 0, 0.98), (1.0 + np.arctan2(0.2, -0.98) / np.pi, 0.5)),
    ((-0.2, 0, 0.98), (1.0 + np.arctan2(-0.2, -0.98) / np.pi, 0.5)),
    ((0, 0.97, -0.2), (1.0, 0.5 + np.arctan2(0.97, 0.2) / np.pi)),
]
SCENE = """\
void colorpict coded
7 red green blue coded.hdr latlong.cal u v
0
0
coded glow skyglow
0
0
4 1 1 1 0
skyglow source sky
0
0
4 0 0 1 360
"""


def coded_probe() -> np.ndarray:
    """(HEIGHT, WIDTH, 3), top row first: red u/2, green v, blue 1."""
    u = 2.0 * np.arange(WIDTH) / (WIDTH - 1)
    v = 1.0 - np.arange(HEIGHT) / (HEIGHT - 1)
    rgb = np.ones((HEIGHT, WIDTH, 3), dtype=np.float32)
    rgb[..., 0] = (u / 2)[None, :]
    rgb[..., 1] = v[:, None]
    return rgb


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    from pyrad.image import write_picture

    directory = tmp_path_factory.mktemp("latlong")
    write_picture(directory / "coded.hdr", coded_probe())
    (directory / "scene.rad").write_text(SCENE)
    return directory


def rays() -> bytes:
    unit = [np.asarray(d, float) / np.linalg.norm(d) for d, _ in KNOWN]
    return "".join(f"0 0 0 {d[0]:.9f} {d[1]:.9f} {d[2]:.9f}\n" for d in unit).encode()


def seen_uv(output: bytes) -> np.ndarray:
    values = np.array([[float(w) for w in line.split()] for line in output.decode().splitlines()
                       if line.strip()])
    return np.stack([2 * values[:, 0], values[:, 1]], axis=1)


def expected_uv() -> np.ndarray:
    return np.array([uv for _, uv in KNOWN])


# RGBE keeps 8 bits of mantissa: red (up to 1) within 1/256, so u within 0.008 and v 0.004
TOLERANCE = 0.009


def test_pyrad_rtrace_sees_latlong_cal_coordinates(work):
    octree = run_pyrad("oconv", "scene.rad", cwd=work, check=True).stdout
    (work / "pyrad.oct").write_bytes(octree)
    out = run_pyrad("rtrace", "-h", "-ov", "-w", "pyrad.oct", input=rays(), cwd=work,
                    check=True).stdout
    assert np.abs(seen_uv(out) - expected_uv()).max() < TOLERANCE


@pytest.mark.oracle
def test_radiance_rtrace_sees_latlong_cal_coordinates(radiance, work):
    """Radiance finds latlong.cal through RAYPATH (pyrad's cal/ after its own library)."""
    (work / "radiance.oct").write_bytes(radiance.run("oconv", "scene.rad", cwd=work).stdout)
    out = radiance.run("rtrace", "-h", "-ov", "-w", "radiance.oct", input=rays(),
                       cwd=work).stdout
    assert np.abs(seen_uv(out) - expected_uv()).max() < TOLERANCE


def test_u_runs_to_2_not_1():
    """The trap latlong.cal avoids: a .cal written for u in 0..1 would read only the left
    half of a 2:1 picture. +x is at u = 1.5 (three quarters across), not 0.75."""
    from pyrad.cal import CalContext

    ctx = CalContext()
    ctx.load_file("latlong.cal")
    env = {"Dx": np.array([1.0]), "Dy": np.array([0.0]), "Dz": np.array([0.0])}
    u, v = ctx.value("u", env), ctx.value("v", env)
    assert float(u[0]) == pytest.approx(1.5) and float(v[0]) == pytest.approx(0.5)
