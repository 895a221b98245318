"""pyrad mksource for a probe sequence (issue 16 item 2): the sun seen along the path becomes a
distant source whose strength at a point is a probesource pattern's lookup along the source's
own direction (pyrad/patterns/probesource.py), and the residual sequence lights the rest.

Synthetic sequences first (a sky with a gradient, a point sun of known energy put into the
pixels around its direction, as tests/test_mksource.py does, hidden or half hidden in some
probes), then the probe-sequence ground truth's own yard (scenes/probeseq/make_dataset.py),
whose slatted fence throws bars of sun across the path.
"""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from conftest import SCENES, run_pyrad
from sunny_probe import add_sun
from pyrad.errors import SceneError
from pyrad.image import read_picture, write_picture
from pyrad.probes.extract import AXES, irradiance, pixel_grid
from pyrad.probes.sequence import read_sequence, read_strengths
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

SIZE = 64
SUN = np.array([0.5, -0.8, 0.3]) / np.linalg.norm([0.5, -0.8, 0.3])
ENERGY = 50.0                                  # the sun's radiance x solid angle
XS = np.linspace(-2.0, 2.0, 9)                 # probe positions along x, 0.5 apart
SEEN = np.array([1, 1, 1, 0.5, 0, 0, 1, 1, 0])  # how much of the sun each probe sees


def sky(size=SIZE, gradient=0.5) -> np.ndarray:
    """A sky brighter above (+y), so the irradiance is not pi L on every axis."""
    dirs, omega = pixel_grid(size, size)
    picture = np.ones((size, size, 3)) * (1.0 + gradient * dirs[..., 1:2])
    picture[omega == 0] = 0.0
    return picture


def write_probes(directory, seen=SEEN, energy=ENERGY, name="walk.seq", gradient=0.5):
    """The synthetic sequence: probes along x at y = z = 0, the sun's energy times ``seen``."""
    lines = []
    for k, (x, fraction) in enumerate(zip(XS, seen)):
        picture = sky(gradient=gradient)
        if fraction > 0:
            add_sun(picture, SUN, fraction * energy)
        write_picture(directory / f"{name[:-4]}{k}.hdr", picture.astype(np.float32))
        lines.append(f"{x:g} 0 0 {name[:-4]}{k}.hdr")
    (directory / name).write_text("# a walk under a fence\n" + "\n".join(lines) + "\n")
    return directory / name


def make_walk(directory, *options):
    write_probes(directory)
    result = run_pyrad("mksource", *options, "-o", "rest.seq", "walk.seq", cwd=directory,
                       check=True)
    (directory / "lit.rad").write_text(result.stdout.decode())
    return directory


@pytest.fixture
def walk(tmp_path, monkeypatch):
    """The synthetic walk, its sun pulled out (-t 10: the sun alone; by default the
    brightest 2% of the sky would be pulled out with it, as mksource does)."""
    monkeypatch.chdir(tmp_path)
    return make_walk(tmp_path, "-t", "10")


def written(directory):
    """(the scene's primitives, the residual sequence, its strength files by source)."""
    prims = read_scene_text((directory / "lit.rad").read_text())
    residual = read_sequence(directory / "rest.seq")
    patterns = [p for p in prims if p.type == "probesource"]
    return prims, residual, [read_strengths(directory / p.strings[0]) for p in patterns]


def test_the_sun_is_one_source_and_its_strength_follows_the_probes(walk):
    prims, residual, strengths = written(walk)
    assert [p.type for p in prims] == ["probeseq", "glow", "source", "probesource", "light",
                                       "source"]
    env, _, _, pattern, light, source = prims
    assert env.strings[3] == "rest.seq" and env.reals == (1,)        # projection
    assert np.degrees(np.arccos(np.dot(source.reals[:3], SUN))) < 1.0
    assert pattern.reals == source.reals[:3]                         # its own direction
    assert light.modifier == pattern.name and source.modifier == light.name
    assert len(residual) == len(XS) and len(strengths) == 1
    assert np.array_equal(strengths[0].positions, residual.positions)
    # the strongest probe sees the whole sun; each probe's strength is what it sees of it
    # (plus the sky under the source's cap, a few hundredths of a percent of the sun)
    assert np.allclose(strengths[0].values[:, 1], SEEN, atol=0.002)
    omega = 2 * np.pi * (1 - np.cos(np.radians(source.reals[3]) / 2))
    assert light.reals[1] * omega == pytest.approx(ENERGY, rel=0.01)


def cone_mask(direction, angle, size=SIZE):
    dirs, _ = pixel_grid(size, size)
    return dirs @ np.asarray(direction) >= np.cos(np.radians(angle) / 2)


@pytest.mark.parametrize("options", [["-t", "10"], []])
def test_energy_is_conserved_in_every_probe(tmp_path, options):
    """Per probe: the sources at that probe's strengths plus the residual seen outside the
    sources' cones equal the original probe's irradiance on the six axis normals to 1%
    (the sun alone, and by default the sun with patches of the sky's brightest 2%)."""
    from pyrad.probes.extract import Source
    walk = make_walk(tmp_path, *options)
    prims, residual, strengths = written(walk)
    lights = [p for p in prims if p.type == "light"]
    sources = [p for p in prims if p.type == "source" and p.reals[3] < 180]
    assert len(sources) == len(strengths) == len(lights) >= 1
    assert (len(sources) == 1) == bool(options)
    mask = np.zeros((SIZE, SIZE), bool)
    for source in sources:
        mask |= cone_mask(source.reals[:3], source.reals[3])
    worst = 0.0
    for k in range(len(XS)):
        original = read_picture(walk / f"walk{k}.hdr")[0]
        rest = read_picture(residual.pictures[k])[0]
        seen_sources = []
        for light, source, strength in zip(lights, sources, strengths):
            omega = 2 * np.pi * (1 - np.cos(np.radians(source.reals[3]) / 2))
            seen_sources.append(Source(np.array(source.reals[:3]), omega,
                                       np.asarray(light.reals) * strength.values[k], 0))
        seen = irradiance(AXES, rest, seen_sources, mask=mask)
        truth = irradiance(AXES, original)
        worst = max(worst, float(np.abs(seen / truth - 1).max()))
    assert worst < 0.01


def rtrace_irradiance(directory, points, normals, *options):
    (directory / "lit.oct").write_bytes(run_pyrad("oconv", "lit.rad", cwd=directory,
                                                  check=True).stdout)
    rays = "".join(f"{p[0]:.9g} {p[1]:.9g} {p[2]:.9g} {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}\n"
                   for p, n in zip(points, normals)).encode()
    out = run_pyrad("rtrace", "-h", "-ov", "-I", "-ab", "0", "-av", "0", "0", "0", *options,
                    "lit.oct", input=rays, cwd=directory, check=True).stdout.decode()
    return np.array([[float(w) for w in line.split()] for line in out.splitlines()
                     if line.strip()])[:, 1]


@pytest.mark.parametrize("jitter, tolerance", [("0", 0.002), ("1", 0.01)])
def test_the_written_scene_lights_each_point_with_the_sun_its_line_meets(walk, jitter,
                                                                         tolerance):
    """pyrad rtrace -I -ab 0 (direct light only) at points on the path and 0.6 m off it on
    both sides, facing the source: the sun the probes saw where the line through the point
    toward the sun crosses the path (interpolated between the two probes around it). Shadow
    rays jittered over the source's disc (-dj 1) change only the cosine, not the lookup."""
    prims, _, _ = written(walk)
    direction = np.array(prims[5].reals[:3])
    crossings = np.array([-1.75, -0.75, -0.5, -0.25, 0.25, 0.75, 1.25, 1.75])
    expected = np.interp(crossings, XS, SEEN) * ENERGY
    base = np.column_stack([crossings, np.zeros_like(crossings), np.zeros_like(crossings)])
    points = np.concatenate([base, base + 0.6 * direction, base - 0.6 * direction])
    normals = np.broadcast_to(direction, points.shape)
    got = rtrace_irradiance(walk, points, normals, "-dj", jitter).reshape(3, -1)
    for row in got:
        assert np.allclose(row, expected, rtol=tolerance, atol=0.002 * ENERGY)


def test_the_ambient_rays_see_the_residual_and_not_the_sun(walk):
    """-ab 1 on a surface facing up in a probe's shade: the irradiance is the residual sky's
    (the sun is hidden from ambient rays, Radiance's badcomponent) plus no direct sun."""
    residual = read_sequence(walk / "rest.seq")
    rest = read_picture(residual.pictures[5])[0]
    up = np.array([[0.0, 1.0, 0.0]])
    truth = irradiance(up, rest)[0, 1]
    got = rtrace_irradiance(walk, [[0.5, 0, 0]], up, "-ab", "1", "-aa", "0", "-ad", "4096",
                            "-as", "0", "-lw", "1e-6")
    assert got[0] == pytest.approx(truth, rel=0.03)


def test_a_scene_lit_by_a_sequence_keeps_everything_else(walk):
    scene = ("void plastic grey 0 0 5 .5 .5 .5 0 0\ngrey sphere ball 0 0 4 0 2 0 .3\n"
             "void probeseq env\n7 red green blue walk.seq angmap.cal u v\n0\n1 0\n"
             "env glow env_glow\n0\n0\n4 2 2 2 0\nenv_glow source env_source\n0\n0\n"
             "4 0 1 0 360\n")
    (walk / "scene.rad").write_text(scene)
    out = run_pyrad("mksource", "scene.rad", cwd=walk, check=True).stdout.decode()
    prims = read_scene_text(out)
    env = next(p for p in prims if p.name == "env")
    assert env.type == "probeseq" and env.reals == (0,)              # the scene's method
    assert env.strings[3] == "scene_residual.seq"
    assert [p.name for p in prims].count("ball") == 1
    light = next(p for p in prims if p.type == "light")
    # the glow's colour is in the light; the residual pictures are the probes' own units
    omega = 2 * np.pi * (1 - np.cos(np.radians(next(
        p for p in prims if p.name == "mksource_source1").reals[3]) / 2))
    assert light.reals[0] * omega == pytest.approx(2 * ENERGY, rel=0.01)
    rest = read_picture(read_sequence(walk / "scene_residual.seq").pictures[0])[0]
    assert rest.max() < 1.6


def test_reprojection_shifts_where_each_probe_saw_the_source(walk):
    """Mirror-sphere captures (probeseq method 2): a probe saw the source in direction d
    from its position shifted by o(d) (pyrad.probes.path.reprojection_shift), so that is
    where the strength file puts it."""
    from pyrad.probes.path import reprojection_shift
    text = (walk / "walk.seq").read_text().replace("# a walk", "radius 0.3\ncamera 1 0 0\n#")
    (walk / "ball.seq").write_text(text)
    (walk / "ball.rad").write_text("void probeseq env\n7 red green blue ball.seq angmap.cal "
                                   "u v\n0\n1 2\nenv glow g 0 0 4 1 1 1 0\n"
                                   "g source s 0 0 4 0 1 0 360\n")
    out = run_pyrad("mksource", "-o", "ball_rest.seq", "ball.rad", cwd=walk,
                    check=True).stdout.decode()
    pattern = next(p for p in read_scene_text(out) if p.type == "probesource")
    strengths = read_strengths(walk / pattern.strings[0])
    shift = reprojection_shift(np.array([pattern.reals]), 0.3, np.array([1.0, 0, 0]))
    assert np.allclose(strengths.positions - read_sequence(walk / "walk.seq").positions, shift)
    assert read_sequence(walk / "ball_rest.seq").radius == 0.3


# --- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("args, message", [
    (["cloudy.seq"], "cloudy.seq: no concentrated source in any probe"),
    (["-t", "1e6", "walk.seq"], "walk.seq: no concentrated source in any probe"),
    (["-a", "0", "walk.seq"], "-a expects a positive angle"),
    (["-d", "100", "walk.seq"], "-d is not supported"),
    (["nowhere.seq"], "cannot open nowhere.seq"),
    (["short.seq"], "short.seq: a probe sequence needs at least 2 probes"),
    (["wide.seq"], "an angular map is square"),
    (["missing.seq"], "missing.seq:2: cannot find probe picture"),
    (["ball.rad"], "ball.rad:1: pyrad mksource reads an environment mapped by 'angmap.cal u v'"),
    (["walk.seq", "extra.seq"], "usage"),
    (["-o", "walk.seq", "walk.seq"], "the residual would overwrite"),
    (["-o", "probes.seq", "probes.seq"], "the residual would overwrite"),
])
def test_bad_input_is_one_error_line(tmp_path, args, message):
    write_probes(tmp_path)
    write_probes(tmp_path, seen=np.zeros(len(XS)), name="cloudy.seq", gradient=0.0)
    (tmp_path / "short.seq").write_text("0 0 0 walk0.hdr\n")
    write_picture(tmp_path / "wide.hdr", np.ones((4, 8, 3), np.float32))
    (tmp_path / "wide.seq").write_text("0 0 0 wide.hdr\n1 0 0 wide.hdr\n")
    (tmp_path / "missing.seq").write_text("0 0 0 walk0.hdr\n1 0 0 gone.hdr\n")
    (tmp_path / "probes").mkdir()            # make_dataset's layout: probes/probe_NNN.hdr
    for k in range(2):
        (tmp_path / "probes" / f"probe_{k:03d}.hdr").write_bytes((tmp_path / "walk0.hdr")
                                                                 .read_bytes())
    (tmp_path / "probes.seq").write_text("0 0 0 probes/probe_000.hdr\n"
                                         "1 0 0 probes/probe_001.hdr\n")
    (tmp_path / "ball.rad").write_text("void probeseq env 7 red green blue walk.seq "
                                       "mirrorball.cal u v 0 1 2\nenv glow g 0 0 4 1 1 1 0\n"
                                       "g source s 0 0 4 0 1 0 360\n")
    result = run_pyrad("mksource", *args, cwd=tmp_path)
    err = result.stderr.decode()
    assert result.returncode in (1, 2) and message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


# --- the probesource pattern ---------------------------------------------------------------
PATTERN = """void probesource strength
{strings}
0
{reals}
strength light sun_light 0 0 3 100 100 100
sun_light source sun 0 0 4 {direction} 2
"""


def pattern_values(directory, origins, directions, strings="1 line.txt", reals="3 0 1 0",
                   direction="0 1 0"):
    """What rays from ``origins`` along ``directions`` see of the source (pyrad's tracer)."""
    text = PATTERN.format(strings=strings, reals=reals, direction=direction)
    scene = compile_scene(read_scene_text(text, str(directory / "sun.rad")))
    ctx = RenderContext(scene, RenderParams.for_rtrace())
    directions = np.asarray(directions, np.float64)
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return ctx.trace(RayBatch.primary(np.asarray(origins, np.float64), directions),
                     slots=len(origins))


@pytest.fixture
def line(tmp_path, monkeypatch):
    """Strengths 1 at x = 0, 0 at x = 1, 0.5 (red only 0.25) at x = 3, along y = z = 0."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "line.txt").write_text("# x y z r g b\n0 0 0 1 1 1\n1 0 0 0 0 0\n"
                                       "3 0 0 0.25 0.5 0.5\n")
    return tmp_path


@pytest.mark.parametrize("origin, expected", [
    ((0.25, 2, 0), 0.75),          # the line toward +y through x = 0.25 meets the path there
    ((0.25, -3, 0), 0.75),         # behind the path: the same line
    ((2, 5, 0.4), 0.25),           # 0.4 above the path: its nearest point, x = 2
    ((-4, 1, 0), 1.0),             # beyond the first point: clamped
    ((9, 1, 0), 0.5),              # beyond the last
])
def test_the_strength_is_looked_up_along_the_fixed_direction(line, origin, expected):
    """Whatever the ray's own direction (within the source's cone), the value is the strength
    where the line through the ray's origin along the pattern's direction meets the path."""
    tilted = [(0, 1, 0), (0.01, 1, 0.01), (-0.015, 1, 0)]
    got = pattern_values(line, [origin] * 3, tilted)
    assert np.allclose(got[:, 1], 100 * expected, rtol=1e-9)
    if origin == (9, 1, 0):
        assert got[0, 0] == pytest.approx(25.0)


def test_a_transform_moves_the_path(line):
    got = pattern_values(line, [(5.25, 2, 0)], [(0, 1, 0)], strings="5 line.txt -t 5 0 0")
    assert got[0, 1] == pytest.approx(75.0)


def test_xform_moves_the_source_and_its_lookup_together(line):
    """pyrad xform appends its transform to the pattern (a function type, as Radiance's xform
    does) and turns the source's direction: the moved scene lights the moved point alike."""
    (line / "sun.rad").write_text(PATTERN.format(strings="1 line.txt", reals="3 0 1 0",
                                                 direction="0 1 0"))
    moved = run_pyrad("xform", "-rz", "90", "-t", "1", "2", "3", "sun.rad", cwd=line,
                      check=True).stdout.decode()
    (line / "moved.rad").write_text(moved)
    prims = read_scene_text(moved)
    assert next(p for p in prims if p.type == "probesource").strings[-6:] == (
        "-rz", "90", "-t", "1", "2", "3")
    scene = compile_scene(read_scene_text(moved, str(line / "moved.rad")))
    ctx = RenderContext(scene, RenderParams.for_rtrace())
    # (0.25, 2, 0) looking along +y, turned by 90 degrees about z and moved by (1, 2, 3)
    origin, direction = np.array([[-2 + 1, 0.25 + 2, 3.0]]), np.array([[-1.0, 0, 0]])
    got = ctx.trace(RayBatch.primary(origin, direction), slots=1)
    assert got[0, 1] == pytest.approx(75.0)


@pytest.mark.parametrize("strings, reals, file_text, where, message", [
    ("1 line.txt", "3 0 0 0", None, ("sun.rad", 1), "direction must be finite and not zero"),
    ("1 line.txt", "2 0 1", None, ("sun.rad", 1), "probesource needs 3 real arguments"),
    ("0", "3 0 1 0", None, ("sun.rad", 1), "probesource needs at least 1 string"),
    ("1 gone.txt", "3 0 1 0", None, ("sun.rad", 1), "cannot find strength file 'gone.txt'"),
    ("1 bad.txt", "3 0 1 0", "0 0 0 1 1 1\n1 0 0 1 1\n", ("bad.txt", 2), "expected 'x y z r g b'"),
    ("1 bad.txt", "3 0 1 0", "0 0 0 1 1 1\n1 0 0 1 -1 1\n", ("bad.txt", 2), "not be negative"),
    ("1 bad.txt", "3 0 1 0", "0 0 0 1 1 1\n0 0 0 1 1 1\n", ("bad.txt", 2), "same position"),
    ("1 bad.txt", "3 0 1 0", "0 0 0 1 1 1\n", ("bad.txt", None), "at least 2 points"),
    ("1 bad.txt", "3 0 1 0", "0 0 0 1 1 1\n1 0 nan 1 1 1\n", ("bad.txt", 2), "finite"),
])
def test_bad_probesource_arguments_name_the_file_and_line(line, strings, reals, file_text,
                                                          where, message):
    if file_text is not None:
        (line / "bad.txt").write_text(file_text)
    with pytest.raises(SceneError) as info:
        pattern_values(line, [(0, 1, 0)], [(0, 1, 0)], strings=strings, reals=reals)
    assert message in str(info.value)
    assert (info.value.file.rsplit("/", 1)[-1], info.value.line) == where


def test_oconv_refuses_a_bad_probesource_with_its_file_and_line(line):
    (line / "sun.rad").write_text(PATTERN.format(strings="1 line.txt", reals="3 0 0 0",
                                                 direction="0 1 0"))
    (line / "sun.oct").write_bytes(run_pyrad("oconv", "sun.rad", cwd=line, check=True).stdout)
    result = run_pyrad("rtrace", "-h", "sun.oct", input=b"0 0 0 0 1 0\n", cwd=line)
    err = result.stderr.decode()
    assert result.returncode == 1 and "sun.rad:1: probesource 'strength': the direction" in err
    assert err.count("\n") == 1


# --- the ground truth's yard ---------------------------------------------------------------
def _load_dataset_module():
    spec = importlib.util.spec_from_file_location("probeseq_make_dataset",
                                                  SCENES / "probeseq" / "make_dataset.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def yard(tmp_path_factory):
    """41 probes of 128x128 along the ground truth's straight path (0.1 m apart), and the
    scene mksource writes for them."""
    md = _load_dataset_module()
    out = tmp_path_factory.mktemp("yard")
    md.oconv([md.HERE / "yard.rad"], out / "yard.oct")
    md.make_angular_probes(out, "straight", md.straight_path(41), 128)
    result = run_pyrad("mksource", "-o", "rest.seq", "straight.seq", cwd=out, check=True)
    (out / "lit.rad").write_text(result.stdout.decode())
    return md, out


def test_the_yards_bars_of_sun_are_the_sequences_own_sun(yard):
    """rtrace at points along the path and 0.45 m off it on either side (where the ground
    truth's objects are), in a bar of sun and in a slat's shadow: the direct irradiance
    toward the sun is the yard's own (the fraction of the sun's disc visible past the fence
    from that point, 1024 directions traced in the real yard, times its normal irradiance,
    10) within 2% of the sun's in a bar's middle, and below 1% of it in a shadow's middle."""
    md, out = yard
    prims = read_scene_text((out / "lit.rad").read_text())
    assert sum(p.type == "light" for p in prims) == 1
    direction = np.array(next(p for p in prims if p.type == "probesource").reals)
    # within a quarter of a 128x128 probe's 2.8-degree pixel of the sun's direction
    assert np.degrees(np.arccos(direction @ md.SUN_DIRECTION)) < 0.25 * 360 / 127
    path = md.straight_path(401)
    seen = md.sun_seen(out / "yard.oct", path).mean(axis=1)
    # the middles of the bars of sun and of shade (0.15 m from any change of visibility)
    steady = np.convolve(np.diff(seen) != 0, np.ones(31), "same") == 0
    lit = path[1:][steady & (seen[1:] == 1.0)][::4]
    shade = path[1:][steady & (seen[1:] == 0.0)][::4]
    assert len(lit) >= 8 and len(shade) >= 8
    sun = md.SUN_RADIANCE * md.SUN_SOLID_ANGLE
    # off the path across it (y), where their lines toward the sun cross the path
    points = np.concatenate([np.concatenate([lit, shade]) + offset * direction / abs(direction[1])
                             for offset in (0.0, 0.45, -0.45)])
    fraction = np.tile(np.r_[np.ones(len(lit)), np.zeros(len(shade))], 3)
    truth = md.sun_seen(out / "yard.oct", points).mean(axis=1)
    assert np.array_equal(truth, fraction), "the yard's own sun there"
    got = rtrace_irradiance(out, points, np.broadcast_to(direction, points.shape))
    assert np.allclose(got[fraction == 1], sun, atol=0.02 * sun)
    assert np.allclose(got[fraction == 0], 0.0, atol=0.01 * sun)


def test_energy_is_conserved_in_every_probe_of_the_yard(yard):
    """The yard's probes, per probe: the sun at that probe's strength plus the residual seen
    outside its cone against the probe, irradiance on the six axis normals. In full sun and
    in a slat's shadow within 1% (measured: 0.03% on the ground truth's 81 probes of
    256x256). A probe in the penumbra sees part of the sun, whose centroid is off the
    source's one direction (a distant source has the same direction everywhere; half a
    4-degree disc's centroid is 0.85 degrees off), which moves a little light from one axis
    to another although the energy is the probe's own: within 2% there (measured: 1.5% and
    1.6% at most, on 7 of the 81 probes of each path)."""
    from pyrad.probes.extract import Source
    _, out = yard
    prims = read_scene_text((out / "lit.rad").read_text())
    light = next(p for p in prims if p.type == "light")
    source = next(p for p in prims if p.type == "source" and p.reals[3] < 180)
    strength = read_strengths(out / next(p for p in prims
                                         if p.type == "probesource").strings[0]).values
    original, residual = read_sequence(out / "straight.seq"), read_sequence(out / "rest.seq")
    direction, angle = np.array(source.reals[:3]), source.reals[3]
    omega = 2 * np.pi * (1 - np.cos(np.radians(angle) / 2))
    mask = cone_mask(direction, angle, 128)
    for k in range(len(original)):
        sun = Source(direction, omega, np.asarray(light.reals) * strength[k], 0)
        seen = irradiance(AXES, read_picture(residual.pictures[k])[0], [sun], mask=mask)
        truth = irradiance(AXES, read_picture(original.pictures[k])[0])
        penumbra = 0.01 < strength[k, 1] < 0.99
        assert np.allclose(seen, truth, rtol=0.02 if penumbra else 0.01), (k, strength[k])
