"""pyrad mksource (pyrad/commands/mksource.py, pyrad/probes/extract.py): sources pulled out of
an angular-map environment, against analytic truth and against Radiance's own rtrace.

The probes are synthetic: a sky of known radiance with "suns" of known energy put into the
pixels around their directions (bilinear weights, as a supersampled capture spreads a sun
smaller than a pixel). The truth for the irradiance on a normal n is then analytic:
pi x sky (a uniform sphere) plus each sun's energy x max(0, cos).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad
from sunny_probe import add_sun
from pyrad.image import read_picture, write_picture
from pyrad.probes.extract import AXES, brightness, extract_sources, irradiance, pixel_grid
from pyrad.scene.reader import read_scene_text

SIZE = 128
SUN = np.array([-0.6, 0.55, 0.58]) / np.linalg.norm([-0.6, 0.55, 0.58])


def sunny_probe(sky=1.0, suns=((SUN, 50.0),), size=SIZE) -> np.ndarray:
    picture = np.full((size, size, 3), sky, np.float64)
    _, omega = pixel_grid(size, size)
    picture[omega == 0] = 0.0
    for direction, energy in suns:
        add_sun(picture, direction, energy)
    return picture


def analytic_irradiance(sky, suns, normals=AXES) -> np.ndarray:
    total = np.full(len(normals), np.pi * sky)
    for direction, energy in suns:
        total += energy * np.clip(normals @ np.asarray(direction, float), 0, None)
    return total


def cone_mask(result, size) -> np.ndarray:
    """The pixels inside the sources' cones: what a render sees as the sources."""
    dirs, _ = pixel_grid(size, size)
    mask = np.zeros((size, size), bool)
    for src in result.sources:
        mask |= dirs @ src.direction >= np.cos(np.radians(src.angle) / 2)
    return mask


# --- the extraction ------------------------------------------------------------------------
def test_a_sun_becomes_one_source_in_its_direction_with_its_energy():
    result = extract_sources(sunny_probe())
    assert len(result.sources) == 1
    src = result.sources[0]
    spacing = 360.0 / (SIZE - 1)
    assert np.degrees(np.arccos(src.direction @ SUN)) < 0.25 * spacing
    energy = float(brightness(src.radiance) * src.solid_angle)
    assert energy == pytest.approx(50.0 + 1.0 * src.solid_angle, rel=1e-3)  # sun + sky under
    assert src.pixels == 4 and src.angle < 2.5 * spacing
    # the residual is the sky again, where the sun was too
    _, omega = pixel_grid(SIZE, SIZE)
    assert np.abs(result.residual[omega > 0] - 1.0).max() < 1e-6


@pytest.mark.parametrize("size", [64, 128, 256])
def test_energy_is_conserved_on_six_axes(size):
    """Sources plus the residual seen outside their cones: the analytic irradiance to 1%."""
    suns = ((SUN, 50.0), (np.array([0.3, -0.2, -0.93]) / np.linalg.norm([0.3, -0.2, -0.93]),
                          20.0))
    probe = sunny_probe(sky=2.0, suns=suns, size=size)
    dirs, _ = pixel_grid(size, size)
    probe *= (1.0 + 0.5 * dirs[..., 1:2])            # a sky brighter above: E no longer pi L
    result = extract_sources(probe)
    # the suns, and patches of the sky's brightest 2% (the default threshold's)
    strongest = sorted(result.sources, key=lambda s: -s.radiance[1] * s.solid_angle)[:2]
    for src, (direction, _) in zip(strongest, suns):
        assert src.direction @ direction > np.cos(np.radians(360.0 / size))
    truth = irradiance(AXES, probe)[:, 1]
    # the pixel sums themselves against analytic truth for the gradient-free part
    flat = irradiance(AXES, sunny_probe(sky=2.0, suns=suns, size=size))[:, 1]
    assert np.allclose(flat, analytic_irradiance(2.0, suns), rtol=5e-3)
    seen = irradiance(AXES, result.residual, result.sources, mask=cone_mask(result, size))
    assert np.allclose(seen[:, 1], truth, rtol=0.01)


def test_the_threshold_and_the_maximum_angle():
    # a bright cloud 30 degrees across: -a 10 cuts it into sources no wider than 10 degrees
    probe = sunny_probe(suns=())
    dirs, _ = pixel_grid(SIZE, SIZE)
    probe[dirs @ SUN >= np.cos(np.radians(15))] = 30.0
    result = extract_sources(probe, max_angle=10.0)
    assert len(result.sources) >= 8
    assert max(src.angle for src in result.sources) <= 10.0 + 1e-6
    # a threshold above every pixel: no sources, the residual is the probe
    none = extract_sources(probe, threshold=100.0)
    assert none.sources == [] and np.array_equal(none.residual, probe.astype(np.float32))
    # the default threshold: the brightest 2% of the sphere
    assert extract_sources(sunny_probe()).threshold == pytest.approx(1.0)


# --- the command ---------------------------------------------------------------------------
@pytest.fixture
def staged(tmp_path):
    write_picture(tmp_path / "probe.hdr", sunny_probe().astype(np.float32))
    return tmp_path


def test_the_command_prints_sources_and_the_residual_environment(staged):
    result = run_pyrad("mksource", "-o", "rest.hdr", "probe.hdr", cwd=staged, check=True)
    prims = read_scene_text(result.stdout.decode())
    kinds = [(p.type, p.modifier) for p in prims]
    assert {t for t, _ in kinds} == {"colorpict", "glow", "source", "light"}
    picture = next(p for p in prims if p.type == "colorpict")
    assert picture.strings == ("red", "green", "blue", "rest.hdr", "angmap.cal", "u", "v")
    lights = [p for p in prims if p.type == "light"]
    sources = [p for p in prims if p.type == "source" and p.reals[3] < 180]
    assert len(lights) == len(sources) == 1
    assert np.degrees(np.arccos(np.dot(sources[0].reals[:3], SUN))) < 1.0
    rest, _ = read_picture(staged / "rest.hdr")
    assert rest.max() < 1.01


def test_a_scene_keeps_everything_but_its_environment(staged):
    scene = ("void plastic grey 0 0 5 .5 .5 .5 0 0\n"
             "grey sphere ball 0 0 4 0 0 0 1\n"
             "void colorpict env_pic\n7 red green blue probe.hdr angmap.cal u v\n0\n0\n"
             "env_pic glow env_glow\n0\n0\n4 2 2 2 0\n"
             "env_glow source env\n0\n0\n4 0 1 0 360\n")
    (staged / "scene.rad").write_text(scene)
    out = run_pyrad("mksource", "scene.rad", cwd=staged, check=True).stdout.decode()
    prims = read_scene_text(out)
    names = [p.name for p in prims]
    assert names.count("ball") == 1 and names.count("env_pic") == 1
    assert next(p for p in prims if p.name == "env_glow").reals == (2, 2, 2, 0)
    assert next(p for p in prims if p.name == "env_pic").strings[3] == "scene_residual.hdr"
    # the light is the glow's colour times the picture: twice the sun of the bare probe
    light = next(p for p in prims if p.type == "light")
    bare = extract_sources(sunny_probe()).sources[0]
    assert light.reals[0] == pytest.approx(2 * bare.radiance[0], rel=2e-3)   # RGBE file
    assert (staged / "scene_residual.hdr").exists()


@pytest.mark.parametrize("args, message", [
    (["-d", "1000", "probe.hdr"], "-d"),
    (["-a", "0", "probe.hdr"], "-a"),
    (["missing.hdr"], "cannot open missing.hdr"),
    (["wide.hdr"], "square"),
    (["plain.rad"], "expected one environment"),
    ([], "usage"),
])
def test_bad_input_is_one_error_line(staged, args, message):
    write_picture(staged / "wide.hdr", np.ones((4, 8, 3), np.float32))
    (staged / "plain.rad").write_text("void plastic p 0 0 5 1 1 1 0 0\n")
    result = run_pyrad("mksource", *args, cwd=staged)
    err = result.stderr.decode()
    assert result.returncode in (1, 2) and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


# --- renders: Radiance and pyrad see the written scene as the original ----------------------
def rtrace_irradiance(run, work, scene: str, options) -> np.ndarray:
    """Irradiance at the origin on the six axis normals (rtrace -I -h -ov), green channel."""
    (work / "lit.rad").write_text(scene)
    (work / "lit.oct").write_bytes(run("oconv", "lit.rad", cwd=work).stdout)
    rays = "".join(f"0 0 0 {n[0]:g} {n[1]:g} {n[2]:g}\n" for n in AXES).encode()
    out = run("rtrace", "-h", "-ov", "-I", *options, "lit.oct", input=rays, cwd=work).stdout
    return np.array([[float(w) for w in line.split()] for line in out.decode().splitlines()
                     if line.strip()])[:, 1]


def test_radiance_and_pyrad_light_alike_with_the_sources(radiance, staged):
    """A large sun (so that ambient sampling of the original converges): Radiance's irradiance
    from the original environment (sampled only by ambient rays), from the mksource scene
    (sun by shadow rays, residual by ambient rays), and pyrad's from the mksource scene."""
    big_sun = sunny_probe(suns=(), size=64)
    dirs, _ = pixel_grid(64, 64)
    big_sun[dirs @ SUN >= np.cos(np.radians(4))] = 400.0
    write_picture(staged / "probe.hdr", big_sun.astype(np.float32))
    environment = ("void colorpict p\n7 red green blue probe.hdr angmap.cal u v\n0\n0\n"
                   "p glow g\n0\n0\n4 1 1 1 0\ng source s\n0\n0\n4 0 1 0 360\n")
    (staged / "env.rad").write_text(environment)
    scene = run_pyrad("mksource", "env.rad", cwd=staged, check=True).stdout.decode()
    truth = irradiance(AXES, big_sun)[:, 1]
    ambient = ["-ab", "1", "-aa", "0", "-ad", "16384", "-as", "0", "-lw", "1e-6"]
    original = rtrace_irradiance(radiance.run, staged, environment, ambient)
    with_sources = rtrace_irradiance(radiance.run, staged, scene, ambient)
    assert np.allclose(original, truth, rtol=0.03)          # sampling the disc: measured 1%

    def pyrad(program, *args, cwd=None, input=None):
        return run_pyrad(program, *args, cwd=cwd, input=input, check=True)

    pyrad_sources = rtrace_irradiance(pyrad, staged, scene, ambient)
    assert np.allclose(with_sources, truth, rtol=0.01)
    assert np.allclose(pyrad_sources, with_sources, rtol=0.01)
