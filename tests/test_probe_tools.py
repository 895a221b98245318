"""The probe-sequence tools (pyrad probeseq; pyrad.probes.angular_pixels, sh, voronoi,
simplify, diffuse) against independent truth: analytic irradiance integrals, brute-force
cosine integration (over the probe's pixels and over a fine Fibonacci sphere of the analytic
environment), and renders that must not change by a bit."""

from __future__ import annotations


import numpy as np
import pytest

from pyrad.cli import run_command
from pyrad.image import read_picture, write_picture
from pyrad.probes import sh, simplify, voronoi
from pyrad.probes.angular_pixels import angular_pixel_grid
from pyrad.probes.diffuse import DiffuseData, data_path
from pyrad.probes.sequence import ProbeStack, read_sequence

from test_probe_sequence import environment_values, smooth_probe, write_sequence

LOBE_AXIS = np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])
AXES = np.concatenate([np.eye(3), -np.eye(3)])


def fibonacci_sphere(count: int) -> np.ndarray:
    """Near-uniform unit directions, each standing for 4 pi / count steradians."""
    i = np.arange(count) + 0.5
    z = 1 - 2 * i / count
    phi = np.pi * (1 + 5 ** 0.5) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)


def normals_to_test(count=60, seed=3):
    rng = np.random.default_rng(seed)
    random = rng.normal(size=(count, 3))
    return np.concatenate([AXES, random / np.linalg.norm(random, axis=1, keepdims=True)])


def probe_of(function, size=64):
    """A probe (rows from the bottom, as ProbeStack keeps them) of a grey environment
    function of direction, sampled where the renderer's interpolation puts each pixel."""
    grid = angular_pixel_grid(size, size)
    return np.repeat(function(grid.directions)[..., None], 3, -1), grid


def brute_force_over_probe(probe, grid, normals):
    """E(n) = sum over pixels of L max(n.w, 0) dw: the probe's own cosine integral."""
    cosine = np.maximum(normals @ grid.flat_directions().T, 0) * grid.flat_solid_angle()
    return cosine @ grid.flat_pixels(probe)


def brute_force_analytic(function, normals, count=100_000):
    """E(n) of the environment function itself, independent of the angular map."""
    d = fibonacci_sphere(count)
    return (np.maximum(normals @ d.T, 0) @ function(d)) * (4 * np.pi / count)


SMOOTH = {
    "constant": lambda d: np.full(d.shape[:-1], 2.0),
    "linear in z": lambda d: 1.0 + 0.8 * d[..., 2],
    "lobe": lambda d: 0.2 + np.exp(3.0 * (d @ LOBE_AXIS - 1.0)),
}


# ----- the pixels ------------------------------------------------------------------------------

def test_pixel_directions_are_where_angmap_cal_looks_and_solid_angles_sum_to_4pi():
    grid = angular_pixel_grid(33, 33)
    d = grid.directions.reshape(-1, 3)
    inside = grid.solid_angle.ravel() > 0
    # angmap.cal: u = 0.5 + Dx r, v = 0.5 + Dy r, r = acos(Dz) / (2 pi sqrt(Dx^2 + Dy^2))
    across = np.hypot(d[:, 0], d[:, 1])
    r = np.where(across > 0, np.arccos(np.clip(d[:, 2], -1, 1)) / (2 * np.pi * np.where(
        across > 0, across, 1)), 0)
    u, v = np.meshgrid(np.arange(33) / 32, np.arange(33) / 32)
    near_rim = across < 1e-6       # -z: every rim pixel, any (u, v) on the circle
    ok = inside & ~near_rim
    assert np.allclose(0.5 + d[ok, 0] * r[ok], u.ravel()[ok], atol=1e-9)
    assert np.allclose(0.5 + d[ok, 1] * r[ok], v.ravel()[ok], atol=1e-9)
    assert grid.solid_angle.sum() == pytest.approx(4 * np.pi, rel=1e-12)
    # the centre pixel: 4 pi^2 times its cell's area; the corners see nothing
    assert grid.solid_angle[16, 16] == pytest.approx(4 * np.pi ** 2 / 32 ** 2, rel=2e-3)
    assert grid.solid_angle[0, 0] == 0


# ----- spherical harmonics --------------------------------------------------------------------

@pytest.mark.parametrize("name", list(SMOOTH))
def test_sh_irradiance_matches_brute_force_for_smooth_environments(name):
    function = SMOOTH[name]
    probe, grid = probe_of(function)
    normals = normals_to_test()
    coefficients = sh.project_stack(probe[None], grid)[0]
    got = sh.irradiance(coefficients, normals)
    over_probe = brute_force_over_probe(probe, grid, normals)
    analytic = brute_force_analytic(function, normals)
    assert np.max(np.abs(got - over_probe) / over_probe) < 0.03
    assert np.max(np.abs(got - analytic[:, None]) / analytic[:, None]) < 0.03
    # and the probe's pixels themselves integrate like the function (solid angles right)
    assert np.max(np.abs(over_probe - analytic[:, None]) / analytic[:, None]) < 0.003


def test_sh_is_exact_for_constant_and_linear_environments():
    """l <= 1 environments have no band the truncation drops: E = pi a + (2 pi / 3) b n_z for
    L = a + b z (exact, up to the basis' 6-digit constants and the pixel quadrature)."""
    probe, grid = probe_of(lambda d: 1.0 + 0.8 * d[..., 2])
    normals = normals_to_test()
    got = sh.irradiance(sh.project_stack(probe[None], grid)[0], normals)[:, 0]
    expected = np.pi + 2 * np.pi / 3 * 0.8 * normals[:, 2]
    assert np.max(np.abs(got - expected) / expected) < 5e-4


def test_sh_error_for_a_sun_like_spot_is_stated():
    """A disc of 3 degrees radius 5000 times brighter than the sky: l <= 2 cannot hold it.
    Measured (64x64 probe): the largest error is 0.083 of the irradiance facing the sun (near
    the shadow line, where the true value is the sky's alone); facing the sun, 6% over (the
    truncated clamped cosine's 1/4 + 1/2 + 5/16 = 1.0625)."""
    sun = np.cos(np.radians(3.0))
    function = lambda d: 0.1 + 5000.0 * (d @ LOBE_AXIS > sun)     # noqa: E731
    probe, grid = probe_of(function, size=128)
    normals = np.concatenate([normals_to_test(200), LOBE_AXIS[None]])
    got = sh.irradiance(sh.project_stack(probe[None], grid)[0], normals)[:, 0]
    truth = brute_force_over_probe(probe, grid, normals)[:, 0]
    peak = truth[-1]
    assert np.max(np.abs(got - truth)) / peak < 0.09
    assert got[-1] / peak == pytest.approx(1.0625, abs=0.01)


# ----- Voronoi down-sampling ------------------------------------------------------------------

def test_icosphere_sizes_and_unit_length():
    for level, count in ((0, 12), (1, 42), (2, 162), (3, 642)):
        points = voronoi.icosphere(level)
        assert points.shape == (count, 3)
        assert np.allclose(np.linalg.norm(points, axis=1), 1)


@pytest.mark.parametrize("name", list(SMOOTH))
def test_voronoi_conserves_the_total_and_the_axis_irradiance(name):
    probe, grid = probe_of(SMOOTH[name])
    samples = voronoi.icosphere(3)
    radiance, area = voronoi.downsample_stack(probe[None], grid, samples)
    total = (grid.flat_pixels(probe) * grid.flat_solid_angle()[:, None]).sum(axis=0)
    assert (radiance[0] * area[:, None]).sum(axis=0) == pytest.approx(total, rel=1e-12)
    assert area.sum() == pytest.approx(4 * np.pi, rel=1e-12)
    got = voronoi.irradiance(radiance[0], area, samples, AXES)
    expected = brute_force_over_probe(probe, grid, AXES)
    assert np.max(np.abs(got - expected) / expected) < 0.01


# ----- simplify -------------------------------------------------------------------------------

def test_linear_blends_collapse_to_their_ends_with_uneven_spacing():
    rng = np.random.default_rng(4)
    a, b = rng.random((2, 16, 16, 3)) + 0.1
    x = np.array([0.0, 0.1, 0.5, 0.6, 2.0])
    t = x / x[-1]
    pixels = (a + t[:, None, None, None] * (b - a)).astype(np.float32)
    positions = np.column_stack([x, np.zeros(5), np.zeros(5)])
    result = simplify.simplify(pixels, positions, tolerance=1e-4)
    assert result.kept.tolist() == [0, 4]
    assert result.error.max() < 1e-5
    # with the positions evenly spaced instead, the same pictures are not blends: kept
    even = np.column_stack([np.linspace(0, 2, 5), np.zeros(5), np.zeros(5)])
    assert len(simplify.simplify(pixels, even, tolerance=1e-3).kept) > 2


def test_varying_probes_are_all_kept_and_the_error_bounds_what_is_removed():
    rng = np.random.default_rng(5)
    pixels = (rng.random((9, 8, 8, 3)) + 0.1).astype(np.float32)
    positions = np.column_stack([np.arange(9.0), np.zeros(9), np.zeros(9)])
    assert simplify.simplify(pixels, positions, tolerance=0.01).kept.tolist() == list(range(9))
    loose = simplify.simplify(pixels, positions, tolerance=3.0)
    assert loose.kept.tolist() == [0, 8] and loose.error.max() <= 3.0


def test_relative_error_is_radcompares():
    ref = np.array([[[1.0, 2.0, 1.0], [0.001, 0.001, 0.001]]])
    tst = np.array([[[1.0, 2.2, 1.0], [0.002, 0.002, 0.002]]])
    # pixel 1: largest channel 2 vs 2.2 -> 0.2 / 2.1; pixel 2: 0.001 / 0.007 (the floor)
    assert simplify.relative_error(ref, tst) == pytest.approx(0.001 / 0.007)
    assert simplify.relative_error(ref[:, :1], tst[:, :1]) == pytest.approx(0.2 / 2.1)


@pytest.fixture
def stretch(tmp_path, monkeypatch):
    """Seven probes on a straight, unevenly spaced path; probes 1 to 4 are the same picture."""
    monkeypatch.chdir(tmp_path)
    names = ["p0.hdr", "same.hdr", "same.hdr", "same.hdr", "same.hdr", "p5.hdr", "p6.hdr"]
    for seed, name in enumerate(sorted(set(names))):
        smooth_probe(tmp_path / name, seed=seed + 10)
    xs = [0, 0.5, 0.7, 1.6, 2.0, 2.3, 3.1]
    write_sequence(tmp_path, [f"{x} 1 0 {name}" for x, name in zip(xs, names)])
    return tmp_path


def test_an_identical_stretch_collapses_and_renders_bit_for_bit(stretch, run):
    status, out, err = run(["simplify", "-t", "0.001", "-o", "short.seq", "path.seq"])
    assert status == 0, err
    assert "5 of 7 probes kept" in out and "largest error of a removed probe 0" in out
    short = read_sequence(stretch / "short.seq")
    assert short.positions[:, 0].tolist() == [0, 0.5, 2.0, 2.3, 3.1]     # the stretch's ends
    assert [p.name for p in short.pictures] == ["p0.hdr", "same.hdr", "same.hdr", "p5.hdr",
                                                "p6.hdr"]
    rng = np.random.default_rng(9)
    origin = rng.uniform(-1, 4, (500, 3))
    direction = rng.normal(size=(500, 3))
    for method in (0, 1):
        before = environment_values(stretch, "probeseq", "path.seq", f"1 {method}", origin,
                                    direction)
        after = environment_values(stretch, "probeseq", "short.seq", f"1 {method}", origin,
                                   direction)
        assert np.array_equal(before, after)


# ----- the command: build, check, precompute, bad input ----------------------------------------

@pytest.fixture
def run(capsys, monkeypatch):
    def run_in_process(args):
        status = run_command("probeseq", list(args))
        captured = capsys.readouterr()
        return status, captured.out, captured.err
    return run_in_process


def test_build_from_a_glob_and_positions_then_check(tmp_path, monkeypatch, run):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "probes").mkdir()
    for k in range(3):
        smooth_probe(tmp_path / "probes" / f"probe_{k:03d}.hdr", seed=k)
    (tmp_path / "positions.txt").write_text("# x y z\n0 1 0\n0.25 1 0\n\n0.5 1.2 0.1\n")
    status, out, err = run(["build", "-p", "positions.txt", "-radius", "0.05", "-camera", "0",
                            "0", "2", "-o", "probes/walk.seq", "probes/probe_*.hdr"])
    assert status == 0, err
    assert "3 probes of 32x32" in out and "radius 0.05" in out
    sequence = read_sequence(tmp_path / "probes" / "walk.seq")
    assert [p.name for p in sequence.pictures] == ["probe_000.hdr", "probe_001.hdr",
                                                   "probe_002.hdr"]
    assert sequence.pictures[0].parent == tmp_path / "probes"          # relative to the file
    assert sequence.positions[2].tolist() == [0.5, 1.2, 0.1]
    assert sequence.radius == 0.05 and sequence.camera.tolist() == [0, 0, 1]
    status, out, _ = run(["check", "probes/walk.seq"])
    assert status == 0 and "path length" in out


@pytest.mark.parametrize("positions, pictures, where, message", [
    ("0 0 0\n1 0 nan\n", ["a.hdr", "a.hdr"], "positions.txt:2:", "finite numbers"),
    ("0 0 0\n1 0\n", ["a.hdr", "a.hdr"], "positions.txt:2:", "expected a position"),
    ("0 0 0\n1 0 0\n2 0 0\n", ["a.hdr", "a.hdr"], "positions.txt:3:", "3 positions for 2"),
    ("0 0 0\n1 0 0\n", ["a.hdr", "missing.hdr"], "out.seq:3:", "cannot find probe picture"),
    ("0 0 0\n1 0 0\n", ["a.hdr", "small.hdr"], "out.seq:3:", "same size"),
    ("0 0 0\n0 0 0\n", ["a.hdr", "a.hdr"], "out.seq:3:", "same position"),
    ("0 0 0\n", ["a.hdr"], "out.seq:", "at least 2 probes"),
])
def test_bad_input_is_one_error_naming_the_file_and_line(tmp_path, monkeypatch, run, positions,
                                                          pictures, where, message):
    monkeypatch.chdir(tmp_path)
    smooth_probe(tmp_path / "a.hdr", seed=1)
    smooth_probe(tmp_path / "small.hdr", seed=1, size=16)
    (tmp_path / "positions.txt").write_text(positions)
    status, out, err = run(["build", "-p", "positions.txt", "-o", "out.seq", *pictures])
    assert status == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and where in lines[0] and message in lines[0], err
    assert lines[0].startswith("pyrad probeseq: error: ")


def test_check_of_a_malformed_sequence_names_its_line(tmp_path, monkeypatch, run):
    monkeypatch.chdir(tmp_path)
    smooth_probe(tmp_path / "a.hdr", seed=1)
    write_sequence(tmp_path, ["0 0 0 a.hdr", "# fine", "1 0 a.hdr"])
    status, _, err = run(["check", "path.seq"])
    assert status == 1 and "path.seq:3: expected" in err and len(err.splitlines()) == 1


def test_usage_errors(run):
    assert run([])[0] == 2
    status, _, err = run(["shrink", "x.seq"])
    assert status == 2 and "unknown subcommand 'shrink'" in err
    status, _, err = run(["simplify", "-q", "x.seq"])
    assert status == 2 and "unknown option '-q'" in err


def test_precompute_writes_the_documented_file(stretch, run):
    status, out, err = run(["precompute", "-n", "1", "path.seq"])
    assert status == 0, err
    path = data_path(stretch / "path.seq")
    assert path.name == "path.diffuse.npz" and "42 down-sampled directions" in out
    with np.load(path) as z:
        assert str(z["format"]) == "pyrad probeseq diffuse 1"
        assert z["sh"].shape == (7, 9, 3) and z["radiance"].shape == (7, 42, 3)
        assert z["directions"].shape == (42, 3) and z["solid_angle"].sum() == pytest.approx(
            4 * np.pi)
    data = DiffuseData.load(path)
    sequence = read_sequence(stretch / "path.seq")
    stack = ProbeStack.load(sequence, read_picture)
    grid = angular_pixel_grid(32, 32)
    assert np.allclose(data.sh, sh.project_stack(stack.pixels, grid))
    assert data.positions.tolist() == sequence.positions.tolist()


# ----- the diffuse preview --------------------------------------------------------------------

FLOOR_SCENE = """
void probeseq env
7 red green blue path.seq angmap.cal u v
0
1 {method}
env glow env_glow 0 0 4 1 1 1 0
env_glow source sky 0 0 4 0 1 0 360
void plastic grey 0 0 5 0.6 0.5 0.4 0 0
grey polygon floor 0 0 12  -50 0 -50  -50 0 50  50 0 50  50 0 -50
"""


def lobe_probe(path, axis, size=48):
    """An angular-map probe of a smooth lobe around ``axis`` over a dim sky."""
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    grid = angular_pixel_grid(size, size)
    grey = 0.3 + 2.0 * np.exp(2.0 * (grid.directions @ axis - 1.0))
    rgb = grey[..., None] * np.array([1.0, 0.8, 0.6])
    write_picture(path, rgb[::-1].astype(np.float32))      # top row first in the file


@pytest.fixture
def lobes(tmp_path, monkeypatch):
    """Three probes along x at height 1, their lobes turning from +x through +y to -x."""
    monkeypatch.chdir(tmp_path)
    axes = [(1, 0.5, 0), (0, 1, 0.3), (-1, 0.5, 0)]
    for k, axis in enumerate(axes):
        lobe_probe(tmp_path / f"lobe{k}.hdr", axis)
    write_sequence(tmp_path, [f"{x} 1 0 lobe{k}.hdr" for k, x in enumerate((-2, 0, 3))])
    return tmp_path


def floor_values(directory, params, points):
    from pyrad.render.integrator import RenderContext
    from pyrad.render.rays import RayBatch
    from pyrad.scene.compile import compile_scene
    from pyrad.scene.reader import read_scene_text
    scene = compile_scene(read_scene_text(FLOOR_SCENE.format(method=0),
                                          str(directory / "floor.rad")))
    ctx = RenderContext(scene, params)
    origin = points + np.array([0.0, 1.0, 0.0])
    direction = np.tile([0.0, -1.0, 0.0], (len(points), 1))
    return ctx.trace(RayBatch.primary(origin, direction), slots=len(points))


@pytest.mark.parametrize("mode, bound", [("sh", 0.02), ("voronoi", 0.02)])
def test_the_preview_matches_the_full_ambient_calculation_on_an_open_floor(lobes, mode, bound):
    """Nothing occludes an infinite floor's hemisphere, so the full calculation (-aa 0, many
    divisions) and the preview see the same light; they differ by the preview's truncation
    and the full calculation's noise (the probes are nearest's, as the preview's are).
    Measured: sh 0.22%, voronoi (162 directions) 0.38%; the full calculation's own spread
    between two seeds 0.09%."""
    from pyrad.render.params import RenderParams
    points = np.column_stack([np.linspace(-3, 4, 8), np.zeros(8), np.linspace(-1, 1, 8)])
    full = RenderParams.for_rtrace()
    full.ambient_bounces, full.ambient_accuracy, full.ambient_divisions = 1, 0.0, 4096
    full.ambient_supersamples = 0
    full.seed = 7
    reference = floor_values(lobes, full, points)
    preview = RenderParams.for_rtrace()
    preview.ambient_bounces, preview.diffuse_preview = 1, mode
    got = floor_values(lobes, preview, points)
    assert np.max(np.abs(got - reference) / reference) < bound


def test_the_preview_uses_precomputed_data_and_refuses_what_it_cannot_do(lobes, run, capsys):
    from pyrad.errors import UsageError
    from pyrad.render.params import RenderParams
    params = RenderParams.for_rtrace()
    params.ambient_bounces, params.diffuse_preview = 1, "sh"
    points = np.array([[0.5, 0.0, 0.2]])
    computed = floor_values(lobes, params, points)
    assert "no diffuse data" in capsys.readouterr().err
    assert run(["precompute", "path.seq"])[0] == 0
    assert np.array_equal(floor_values(lobes, params, points), computed)
    assert "diffuse data" not in capsys.readouterr().err
    params.ambient_file = "x.amb"
    with pytest.raises(UsageError, match="-af"):
        params.check()
    params.ambient_file, params.diffuse_preview = None, "spline"
    with pytest.raises(UsageError, match="one of sh, voronoi"):
        params.check()
