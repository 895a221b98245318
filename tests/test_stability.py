"""Stability where rendering methods fail (issue 16, item 4): each case checks that nothing is
NaN or Inf, that nothing crashes, and a stated bound on error or noise, derived from an
analytic value, from Radiance's own output at the same settings, or from an invariant.

The scenes are built so that the truth is known exactly:

- the furnace: a closed diffuse sphere (radius 10, reflectance rho = 0.5) with a small light
  sphere at its centre. The direct irradiance E_d = pi L_s (r/R)^2 is the same everywhere on
  the wall, so by symmetry the wall's radiance is uniform after every bounce, and a point of
  the wall sees that uniform radiance over its whole hemisphere: bounce k adds rho^k E_d, and
  with -ab N the wall's radiance is rho/pi E_d (1 + rho + ... + rho^N) whatever the sampling
  (the ambient integrand is constant, so even one ambient ray is exact);
- the open plane under a uniform sky of radiance L: irradiance pi L, a diffuse plane's
  radiance rho L, again exact for any number of ambient rays;
- the same plane beside an unbounded black wall: the wall fills exactly the half of the
  hemisphere facing it, whatever the distance, so the irradiance is pi L / 2.

Rays are traced by `pyrad rtrace` / `pyrad rpict` as a user runs them; pyrad's sampling is
seeded, so every number below is the same on every run.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import run_pyrad
from pyrad.image import read_picture
from seed_statistics import compare_means

# ---------------------------------------------------------------------------------------------
# the furnace
RHO = 0.5
WALL_RADIUS = 10.0
BULB_RADIUS = 0.1
BULB_RADIANCE = 1000.0
DIRECT_IRRADIANCE = math.pi * BULB_RADIANCE * (BULB_RADIUS / WALL_RADIUS) ** 2

FURNACE = f"""
void plastic grey 0 0 5 {RHO} {RHO} {RHO} 0 0
grey sphere wall 0 0 4 0 0 0 {WALL_RADIUS}
void light lamp 0 0 3 {BULB_RADIANCE} {BULB_RADIANCE} {BULB_RADIANCE}
lamp sphere bulb 0 0 4 0 0 0 {BULB_RADIUS}
"""


def furnace_radiance(bounces: int) -> float:
    """The wall's radiance with -ab bounces (see the module text)."""
    return RHO / math.pi * DIRECT_IRRADIANCE * sum(RHO ** k for k in range(bounces + 1))


def write_octree(work: Path, text: str, name: str = "scene") -> Path:
    (work / f"{name}.rad").write_text(text)
    result = run_pyrad("oconv", f"{name}.rad", cwd=work)
    assert result.returncode == 0, result.stderr.decode()
    octree = work / f"{name}.oct"
    octree.write_bytes(result.stdout)
    return octree


def rtrace_values(octree: Path, rays: np.ndarray, *options) -> np.ndarray:
    """pyrad rtrace -u- -h -ov OPTIONS: the grey value (green channel) of each ray (origin,
    direction rows); the run must succeed and give one finite value per ray. -u-: rtrace's
    default -u+ draws a fresh seed per run (as Radiance's does); -u- keeps the numbers fixed.
    The rays come from a file, not a pipe: pyrad's rtrace traces what one read returns as one
    batch, and a batch's random numbers depend on where it starts, so rays fed through a
    pipe get numbers that depend on the pipe's timing (not reproducible)."""
    rays_file = octree.parent / "rays.txt"
    rays_file.write_text("\n".join(" ".join(f"{v:.17g}" for v in row) for row in rays) + "\n")
    with rays_file.open("rb") as stdin:
        result = subprocess.run([sys.executable, "-m", "pyrad", "rtrace", "-u-", "-h", "-ov",
                                 *options, octree.name], stdin=stdin, capture_output=True,
                                cwd=octree.parent, timeout=600)
    assert result.returncode == 0, result.stderr.decode()
    values = np.array(result.stdout.split(), dtype=np.float64).reshape(-1, 3)
    assert values.shape == (len(rays), 3)
    assert np.isfinite(values).all()
    return values[:, 1]


def radiance_rtrace_values(radiance, work: Path, rad: str, rays: np.ndarray, *options):
    """The same through Radiance's oconv and rtrace (the oracle), also -u-."""
    (work / "oracle.rad").write_text(rad)
    octree = work / "oracle.oct"
    octree.write_bytes(radiance.run("oconv", "oracle.rad", cwd=work).stdout)
    text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in rays) + "\n"
    out = radiance.run("rtrace", "-u-", "-h", "-ov", *options, octree.name, input=text.encode(),
                       cwd=work).stdout
    return np.array(out.split(), dtype=np.float64).reshape(-1, 3)[:, 1]


def random_directions(count: int, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=1)[:, None]


def furnace_rays(count: int, seed: int = 1) -> np.ndarray:
    """Rays from inside the furnace (off the bulb) in random directions: each hits the wall
    (a ray toward the bulb would see it: none of these points are in line with it)."""
    directions = random_directions(count, seed)
    origins = np.broadcast_to([2.0, 1.0, 0.0], directions.shape)
    toward_bulb = np.cross(-origins, directions)
    keep = (np.linalg.norm(toward_bulb, axis=1) > 2 * BULB_RADIUS) | \
        (np.einsum("ij,ij->i", -origins, directions) < 0)
    return np.hstack([origins, directions])[keep]


@pytest.fixture(scope="module")
def furnace(tmp_path_factory) -> Path:
    return write_octree(tmp_path_factory.mktemp("furnace"), FURNACE)


# ---------------------------------------------------------------------------------------------
# -ab 8, -lr 0, -lw 1
CACHE = ("-aa", "0.3", "-ad", "64", "-as", "0", "-ar", "4")


def test_ab8_furnace_takes_exactly_eight_bounces(furnace):
    """-ab 8 without the cache (-aa 0): the integrand is constant, so each value is the
    analytic eight-bounce radiance except where an ambient ray happens to hit the bulb (light
    sources are hidden from ambient rays: a lost bounce, never a gain). So no value exceeds
    the analytic one by more than rounding (1e-5), and the mean is within 5e-4 of it: five
    times the bulb's cosine-weighted share of a wall point's hemisphere, (r/R)^2 = 1e-4.
    -ab 7 and -ab 9 differ from -ab 8 by -0.2 % and +0.1 %: the bound proves the count.
    (Measured: pyrad -1.5e-5, Radiance -1.7e-4.)"""
    values = rtrace_values(furnace, furnace_rays(200), "-ab", "8", "-lr", "10", "-aa", "0",
                           "-ad", "16", "-as", "0")
    expected = furnace_radiance(8)
    assert values.max() <= expected * (1 + 1e-5)
    assert abs(values.mean() / expected - 1) <= 5e-4


@pytest.mark.parametrize("limit", ["10", "0"])
def test_ab8_with_the_cache_no_worse_than_radiance(furnace, radiance, limit):
    """-ab 8 with the irradiance cache (-aa 0.3 -ad 64 -ar 4): interpolation between records
    made at eight levels; with -lr 10, and with -lr 0, which lifts the reflection limit and
    leaves only -lw (Radiance's rayorigin: Russian roulette below -lw): at -lw 1e-4 no ray of
    the furnace falls below it (the cache's ambient rays carry weight 0.5^k, 0.004 after eight
    bounces), so -lr 0 must converge to the same eight-bounce value. The mean over 200 wall
    points is the analytic value to 0.5 % (the cache's interpolation bias: Radiance's is
    +0.19 % here, +0.33 % with other seeds), and the spread of the values about it is no
    larger than Radiance's (seed-statistics rule). Measured: bias pyrad +0.14 %, Radiance
    +0.19 %; mean |error| pyrad 0.31 %, Radiance 0.37 % (limit 0.55 %)."""
    rays = furnace_rays(200)
    settings = ("-ab", "8", "-lr", limit, "-lw", "1e-4", *CACHE)
    values = rtrace_values(furnace, rays, *settings)
    expected = furnace_radiance(8)
    assert abs(values.mean() / expected - 1) <= 5e-3
    theirs = radiance_rtrace_values(radiance, furnace.parent, FURNACE, rays, *settings)
    spread = compare_means(np.abs(values / expected - 1), np.abs(theirs / expected - 1))
    assert spread.passes, str(spread)


def test_lw1_with_a_depth_limit_ends_every_reflected_ray(furnace, radiance):
    """-lw 1 with a positive -lr: every spawned ray's weight is below 1 (rayorigin multiplies
    the parent's weight by the ray's coefficient, 0.5 for the cache's ambient rays), so no
    ambient ray starts and the ambient value is -av (0): the wall shows its direct light
    alone, rho/pi E_d, exactly (bound 1e-6 relative: float rounding only), as Radiance's
    rtrace does at the same settings (measured: both 0.05 on every ray)."""
    rays = furnace_rays(50)
    settings = ("-ab", "8", "-lr", "8", "-lw", "1")
    values = rtrace_values(furnace, rays, *settings)
    assert np.allclose(values, furnace_radiance(0), rtol=1e-6, atol=0)
    theirs = radiance_rtrace_values(radiance, furnace.parent, FURNACE, rays, *settings)
    assert np.allclose(theirs, furnace_radiance(0), rtol=1e-6, atol=0)


def test_lr0_is_lr10_when_no_ray_falls_below_lw(furnace):
    """Radiance's rayorigin draws a roulette number only for a ray whose weight is below -lw;
    in the furnace at -lw 1e-4 none is (0.5^8 = 0.004 after eight cached bounces), so -lr 0
    must give exactly -lr 10's numbers, ray for ray (Radiance's rtrace -u- does: identical
    output for both)."""
    rays = furnace_rays(100)
    limited = rtrace_values(furnace, rays, "-ab", "8", "-lr", "10", "-lw", "1e-4", *CACHE)
    unlimited = rtrace_values(furnace, rays, "-ab", "8", "-lr", "0", "-lw", "1e-4", *CACHE)
    assert np.array_equal(limited, unlimited)


RR_RAYS = 2000
ROULETTE = ("-ab", "8", "-lr", "0", "-lw", "1", "-aa", "0", "-ad", "64")


def test_lw1_russian_roulette_is_unbiased_and_no_noisier_than_radiance(furnace, radiance):
    """-lr 0 -lw 1: Russian roulette on every spawned ray (survival = weight / 1, survivors
    promoted to weight 1), which is unbiased: the mean over 2000 rays is the analytic
    eight-bounce value within 4 standard errors of the mean (taken from the values' own
    spread; 4 sigma: a correct renderer fails about once in 30000 seeds, and the seed is
    fixed). The spread itself must be no larger than Radiance's at the same settings (the
    seed-statistics rule). Measured: mean +1.2 % against a 6.3 % bound; mean |error| pyrad
    0.0503, Radiance 0.0495 (limit 0.0542)."""
    rays = furnace_rays(RR_RAYS, seed=3)
    values = rtrace_values(furnace, rays, *ROULETTE)
    expected = furnace_radiance(8)
    error_of_mean = values.std(ddof=1) / math.sqrt(len(values))
    assert abs(values.mean() - expected) <= 4 * error_of_mean
    theirs = radiance_rtrace_values(radiance, furnace.parent, FURNACE, rays, *ROULETTE)
    spread = compare_means(np.abs(values - expected), np.abs(theirs - expected))
    assert spread.passes, str(spread)


# ---------------------------------------------------------------------------------------------
# the open plane under a uniform sky, and beside an unbounded black wall
SKY = """
void glow sky_glow 0 0 4 1 1 1 0
sky_glow source sky 0 0 4 0 0 1 180
void plastic ground_mat 0 0 5 .5 .5 .5 0 0
ground_mat polygon ground 0 0 12 -1e6 -1e6 0  1e6 -1e6 0  1e6 1e6 0  -1e6 1e6 0
"""
WALL = """
void plastic black 0 0 5 0 0 0 0 0
black polygon wall 0 0 12 0 -1e6 0  0 1e6 0  0 1e6 1e6  0 -1e6 1e6
"""
SKY_RADIANCE, GROUND_RHO = 1.0, 0.5


@pytest.fixture(scope="module")
def open_plane(tmp_path_factory) -> Path:
    return write_octree(tmp_path_factory.mktemp("plane"), SKY)


@pytest.fixture(scope="module")
def walled_plane(tmp_path_factory) -> Path:
    return write_octree(tmp_path_factory.mktemp("wall"), SKY + WALL)


def irradiance_rays(points) -> np.ndarray:
    points = np.asarray(points, np.float64)
    return np.hstack([points, np.broadcast_to([0.0, 0.0, 1.0], points.shape)])


@pytest.mark.parametrize("accuracy", ["0", "0.1"])
def test_ad1_on_the_open_plane_is_exactly_pi_l(open_plane, accuracy):
    """-ad 1, with and without the cache: every ambient ray from the open plane sees the sky
    L, so any number of rays gives E = pi L; bound 1e-6 relative (rounding). One division
    must neither divide by zero in the gradients nor leave the value undefined."""
    points = np.column_stack([np.linspace(-50, 50, 40), np.linspace(3, -7, 40),
                              np.zeros(40)])
    values = rtrace_values(open_plane, irradiance_rays(points), "-I", "-ab", "1", "-ad", "1",
                           "-as", "0", "-aa", accuracy)
    assert np.allclose(values, math.pi * SKY_RADIANCE, rtol=1e-6, atol=0)


def test_ad1_beside_an_unbounded_wall_is_unbiased(walled_plane):
    """-ad 1 -aa 0: each irradiance is ONE cosine-weighted ray, pi L if it finds the sky, 0
    if it finds the black wall. The wall fills half the hemisphere at any distance, so the
    values are pi L with probability 1/2: standard deviation pi L / 2 exactly. Over 2000
    points from 1 mm to 100 m from the wall, the mean is within 4 standard errors of pi L / 2
    (4 sigma: a correct renderer fails about once in 30000 seeds; the seed is fixed), and
    every value is 0 or pi L to 1e-6. Measured: mean +0.4 % against a 8.9 % bound."""
    distances = np.logspace(-3, 2, 2000)
    points = np.column_stack([-distances, np.zeros_like(distances), np.zeros_like(distances)])
    values = rtrace_values(walled_plane, irradiance_rays(points), "-I", "-ab", "1", "-ad", "1",
                           "-as", "0", "-aa", "0")
    full = math.pi * SKY_RADIANCE
    assert np.all(np.isclose(values, 0, atol=1e-6 * full) | np.isclose(values, full, rtol=1e-6))
    assert abs(values.mean() - full / 2) <= 4 * (full / 2) / math.sqrt(len(values))


GRAZING = ("-ab", "1", "-aa", "0", "-ad", "16", "-as", "0")


def test_grazing_rays_on_a_large_polygon_see_rho_l(open_plane):
    """Rays 1 mm above a 2000 km square polygon, 1e-8 to 1e-1 radians below the horizon,
    hit it from 1 cm to 100 km away. Each hit's ambient rays must start above the plane (an
    origin pushed below it by rounding would see the polygon's back or nothing): the value is
    the diffuse plane's rho L under the uniform sky, exactly (1e-6)."""
    angles = np.logspace(-8, -1, 300)
    height = 1e-3
    directions = np.column_stack([np.cos(angles), np.zeros_like(angles), -np.sin(angles)])
    origins = np.broadcast_to([-5e4, 0.0, height], directions.shape)
    values = rtrace_values(open_plane, np.hstack([origins, directions]), *GRAZING)
    assert np.allclose(values, GROUND_RHO * SKY_RADIANCE, rtol=1e-6, atol=0)


def test_grazing_irradiance_beside_the_wall_is_half(walled_plane):
    """Irradiance at points 1 mm to 100 m from the unbounded wall, by the cache's full
    hemisphere (-ad 1024 -aa 0): the wall's half of the hemisphere is found exactly at every
    distance (the rays toward it graze the ground when the point is far away). Bound: 3 %
    of pi L / 2, ten times the stratified estimate's relative noise at 1024 rays (measured
    about 0.3 % RMS). Measured: largest error 0.98 %."""
    distances = np.logspace(-3, 2, 12)
    points = np.column_stack([-distances, np.zeros_like(distances), np.zeros_like(distances)])
    values = rtrace_values(walled_plane, irradiance_rays(points), "-I", "-ab", "1",
                           "-ad", "1024", "-as", "0", "-aa", "0")
    assert np.allclose(values, math.pi * SKY_RADIANCE / 2, rtol=0.03, atol=0)


# ---------------------------------------------------------------------------------------------
# 1x1 and 10000x1 pictures
def rpict_picture(octree: Path, *options) -> np.ndarray:
    result = run_pyrad("rpict", "-u-", *options, octree.name, cwd=octree.parent)
    assert result.returncode == 0, result.stderr.decode()
    (octree.parent / "picture.hdr").write_bytes(result.stdout)
    rgb, _ = read_picture(octree.parent / "picture.hdr")
    assert np.isfinite(rgb).all()
    return rgb


DOWNWARD = ("-vp", "0", "0", "1", "-vd", "0", "1", "-1", "-vu", "0", "0", "1")


@pytest.mark.parametrize("width, height, view", [
    (1, 1, ("-vh", "45", "-vv", "45")),
    (10000, 1, ("-vh", "150", "-vv", "0.01")),
])
def test_extreme_picture_shapes(open_plane, radiance, width, height, view):
    """A 1x1 and a 10000x1 picture (-pa 0: the size asked for) of the ground under the
    uniform sky: every pixel sees the ground, so every value is rho L in RGBE's precision
    (1/128 relative: 8-bit mantissas). The picture's size must be Radiance's for the same
    options."""
    options = (*DOWNWARD, *view, "-x", str(width), "-y", str(height), "-pa", "0", *GRAZING)
    rgb = rpict_picture(open_plane, *options)
    assert rgb.shape == (height, width, 3)
    assert np.allclose(rgb, GROUND_RHO * SKY_RADIANCE, rtol=1 / 128, atol=0)
    work = open_plane.parent
    (work / "oracle.rad").write_text(SKY)
    (work / "oracle.oct").write_bytes(radiance.run("oconv", "oracle.rad", cwd=work).stdout)
    picture = work / "oracle.hdr"
    picture.write_bytes(radiance.run("rpict", *options, "oracle.oct", cwd=work).stdout)
    assert radiance.run("getinfo", "-d", picture).stdout.split()[-4:] == \
        [b"-Y", str(height).encode(), b"+X", str(width).encode()]


def test_aspect_fit_of_a_10000x1_request_matches_radiance(open_plane, radiance):
    """-x 10000 -y 1 with the default -pa 1 on a square view: rpict fits the picture in the
    bounds at the view's aspect, which leaves 1x1; pyrad's size must be Radiance's."""
    options = (*DOWNWARD, "-vh", "45", "-vv", "45", "-x", "10000", "-y", "1", "-ab", "0")
    rgb = rpict_picture(open_plane, *options)
    work = open_plane.parent
    (work / "oracle.rad").write_text(SKY)
    (work / "oracle.oct").write_bytes(radiance.run("oconv", "oracle.rad", cwd=work).stdout)
    picture = work / "oracle.hdr"
    picture.write_bytes(radiance.run("rpict", *options, "oracle.oct", cwd=work).stdout)
    size = radiance.run("getinfo", "-d", picture).stdout.split()[-4:]
    assert rgb.shape[:2] == (int(size[1]), int(size[3]))


# ---------------------------------------------------------------------------------------------
# rays exactly parallel to a probe path
PROBE_A, PROBE_B = (1.0, 0.5, 0.25), (0.25, 0.5, 1.0)
PROBESEQ = """
void probeseq env
7 red green blue path.seq angmap.cal u v
0
1 1
env glow env_glow 0 0 4 1 1 1 0
env_glow source sky 0 0 4 0 1 0 360
"""


def probe_values(directory: Path, origins, directions) -> np.ndarray:
    """The environment's value (N,3) for each ray, through the renderer's own trace."""
    from pyrad.render.integrator import RenderContext
    from pyrad.render.params import RenderParams
    from pyrad.render.rays import RayBatch
    from pyrad.scene.compile import compile_scene
    from pyrad.scene.reader import read_scene_text

    scene = compile_scene(read_scene_text(PROBESEQ, str(directory / "env.rad")))
    ctx = RenderContext(scene, RenderParams.for_rtrace())
    origins = np.ascontiguousarray(origins, np.float64)
    values = ctx.trace(RayBatch.primary(origins, np.asarray(directions, np.float64)),
                       slots=len(origins))
    assert np.isfinite(values).all()
    return np.asarray(values, np.float64)


@pytest.fixture
def probe_path(tmp_path, monkeypatch) -> Path:
    """Constant probes A at x = 0, B at x = 10, A again at x = 20: a straight path, so a ray
    along x is parallel to every segment."""
    from pyrad.image import write_picture
    monkeypatch.chdir(tmp_path)
    for name, colour in (("a.hdr", PROBE_A), ("b.hdr", PROBE_B)):
        write_picture(tmp_path / name, np.broadcast_to(np.float32(colour), (8, 8, 3)))
    (tmp_path / "path.seq").write_text("0 0 0 a.hdr\n10 0 0 b.hdr\n20 0 0 a.hdr\n")
    return tmp_path


def weight_of_b(values: np.ndarray, directory: Path) -> np.ndarray:
    """The weight w of probe B in (1 - w) A + w B, from the red and blue channels (each
    gives it; they must agree). A and B as the pictures hold them (RGBE's values)."""
    a, b = (read_picture(directory / name)[0][0, 0].astype(np.float64)
            for name in ("a.hdr", "b.hdr"))
    from_red = (values[:, 0] - a[0]) / (b[0] - a[0])
    from_blue = (values[:, 2] - a[2]) / (b[2] - a[2])
    assert np.allclose(from_red, from_blue, atol=1e-6)
    return from_red


def test_rays_exactly_parallel_to_the_path_take_the_nearest_point(probe_path):
    """Rays along +-x, on the path's own line and 1 m off it: the ray's line is parallel to
    every segment, so projection has no single closest point and takes the path point nearest
    the ray's origin (pyrad.probes.path). The value is then (1 - w) A + w B with w the
    origin's position between the probes, to 1e-6 (float32 probes)."""
    x = np.linspace(-5, 25, 61)
    origins = np.concatenate([np.column_stack([x, 0 * x, 0 * x]),
                              np.column_stack([x, 0 * x + 1, 0 * x])] * 2)
    along = np.repeat([[1.0, 0, 0], [-1.0, 0, 0]], 2 * len(x), axis=0)
    w = weight_of_b(probe_values(probe_path, origins, along), probe_path)
    position = np.tile(x, 4)
    expected = np.interp(position, [0, 10, 20], [0, 1, 0])
    assert np.allclose(w, expected, atol=1e-6)


def test_rays_nearly_parallel_to_the_path_stay_between_the_probes(probe_path):
    """Rays 1e-16 to 1e-1 radians off the path's direction (where the closest-pair formula
    divides by the squared sine of that angle): the value must still be a blend of the two
    probes around the chosen point: w in [0, 1] (to 1e-6), the same w from every channel."""
    angles = np.concatenate([-np.logspace(-16, -1, 40), np.logspace(-16, -1, 40)])
    directions = np.column_stack([np.cos(angles), np.sin(angles), 0 * angles])
    origins = np.broadcast_to([3.0, 1.0, 0.0], directions.shape)
    w = weight_of_b(probe_values(probe_path, origins, directions), probe_path)
    assert np.all((w >= -1e-6) & (w <= 1 + 1e-6))


# ---------------------------------------------------------------------------------------------
# coincident and degenerate geometry
SUN_RADIANCE, SUN_DIAMETER = 1000.0, 0.5         # degrees
LIT = f"""
void light sun_mat 0 0 3 {SUN_RADIANCE} {SUN_RADIANCE} {SUN_RADIANCE}
sun_mat source sun 0 0 4 0 0 1 {SUN_DIAMETER}
void plastic dark 0 0 5 .2 .2 .2 0 0
void plastic pale 0 0 5 .6 .6 .6 0 0
"""
COINCIDENT = """
dark polygon first 0 0 12 -1 -1 0  1 -1 0  1 1 0  -1 1 0
pale polygon second 0 0 12 -1 -1 0  1 -1 0  1 1 0  -1 1 0
pale polygon reversed 0 0 12 -1 1 0  1 1 0  1 -1 0  -1 -1 0
"""
DEGENERATE = """
pale polygon collinear 0 0 9 0 0 1  0.5 0 1  1 0 1
pale polygon point 0 0 9 0.2 0.2 1  0.2 0.2 1  0.2 0.2 1
pale polygon repeated 0 0 12 0 0 1.5  0 0 1.5  0.3 0 1.5  0.6 0 1.5
pale sphere dot 0 0 4 0.3 0.3 1 0
pale ring flat 0 0 8 -0.3 0.3 1  0 0 1  0.2 0.2
pale cone stub 0 0 8 0.3 -0.3 1  0.3 -0.3 1  0.2 0.1
pale cylinder thin 0 0 7 -0.5 -0.5 1  0.5 0.5 1  0
pale tube thin_tube 0 0 7 -0.5 0.5 1  0.5 -0.5 1  0
"""
TOP_VIEW = ("-vp", "0", "0", "5", "-vd", "0", "0", "-1", "-vu", "0", "1", "0", "-vh", "20",
            "-vv", "20", "-x", "48", "-y", "48", "-ps", "1", "-pj", "0", "-ab", "0", "-dj", "0")


def lambertian_under_the_sun(rho: float) -> float:
    """A plastic plane's radiance under the zenith sun: rho/pi L_s Omega (Omega the disc's
    solid angle; the cosine over a 0.25-degree radius is 1 to 1e-5)."""
    omega = 2 * math.pi * (1 - math.cos(math.radians(SUN_DIAMETER / 2)))
    return rho / math.pi * SUN_RADIANCE * omega


def test_coincident_polygons_show_one_of_them(tmp_path):
    """Three coincident squares (two materials, both orientations): no pixel may blend or
    lose them; each pixel on the square is one material's analytic value, rho/pi L_s Omega
    for rho 0.2 or 0.6, to RGBE's 1/128 (the square fills the view)."""
    rgb = rpict_picture(write_octree(tmp_path, LIT + COINCIDENT), *TOP_VIEW)[..., 1]
    choices = [lambertian_under_the_sun(0.2), lambertian_under_the_sun(0.6)]
    near_one = [np.isclose(rgb, c, rtol=1 / 128, atol=0) for c in choices]
    assert np.all(near_one[0] | near_one[1])


def test_degenerate_primitives_are_dropped_as_radiance_drops_them(tmp_path, radiance):
    """Zero-area polygons (collinear, one point, repeated vertices), a zero-radius sphere, a
    zero-width ring, a zero-length cone, zero-radius cylinder and tube over the squares:
    Radiance's oconv drops each one with a warning. pyrad must name every one Radiance
    names, and the picture must be bit for bit the picture without them (deterministic:
    -ab 0 -ps 1 -pj 0 -dj 0)."""
    without = rpict_picture(write_octree(tmp_path, LIT + COINCIDENT, "plain"), *TOP_VIEW)
    (tmp_path / "degenerate.rad").write_text(LIT + COINCIDENT + DEGENERATE)
    result = run_pyrad("oconv", "degenerate.rad", cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode()
    (tmp_path / "degenerate.oct").write_bytes(result.stdout)
    ours = result.stderr.decode()
    theirs = radiance.run("oconv", "degenerate.rad", cwd=tmp_path).stderr.decode()
    named = set(line.split('"')[1] for line in theirs.splitlines() if '"' in line)
    assert named == {"collinear", "point", "repeated", "dot", "flat", "stub", "thin",
                     "thin_tube"}
    missing = [name for name in named if f"({name})" not in ours]
    assert not missing, ours
    rgb = rpict_picture(tmp_path / "degenerate.oct", *TOP_VIEW)
    assert np.array_equal(rgb, without)


# ---------------------------------------------------------------------------------------------
# 1e-6 to 1e8 in one picture
RANGE = (1e-6, 1e-2, 1e3, 1e8)
QUADRANTS = "\n".join(
    f"void glow g{k} 0 0 4 {v:g} {v:g} {v:g} 0\n"
    f"g{k} polygon q{k} 0 0 12 {x0} {y0} 0  {x0 + 1} {y0} 0  {x0 + 1} {y0 + 1} 0  {x0} {y0 + 1} 0"
    for k, (v, (x0, y0)) in enumerate(zip(RANGE, [(-1, 0), (0, 0), (-1, -1), (0, -1)])))


def test_fourteen_decades_in_one_picture(tmp_path):
    """Four glowing quadrants of 1e-6, 1e-2, 1e3 and 1e8 seen at once: every pixel is its
    quadrant's radiance to RGBE's precision (1/128 relative), none is 0, Inf or NaN; and
    pfilt's 4x box reduction keeps each quadrant's value to the same precision (a mean of
    equal values), however far the other quadrants are in magnitude."""
    octree = write_octree(tmp_path, QUADRANTS)
    view = (*TOP_VIEW[:16], "-x", "64", "-y", "64", "-ps", "1", "-pj", "0", "-ab", "0")
    rgb = rpict_picture(octree, *view)
    expected = np.empty((64, 64))
    expected[:32, :32], expected[:32, 32:], expected[32:, :32], expected[32:, 32:] = RANGE
    assert np.allclose(rgb, expected[..., None], rtol=1 / 128, atol=0)
    result = run_pyrad("pfilt", "-1", "-x", "/4", "-y", "/4", "picture.hdr", cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode()
    (tmp_path / "small.hdr").write_bytes(result.stdout)
    small, _ = read_picture(tmp_path / "small.hdr")
    assert np.isfinite(small).all()
    assert np.allclose(small, expected[::4, ::4, None], rtol=2 / 128, atol=0)


# ---------------------------------------------------------------------------------------------
# a probe with a concentrated source at the tutorial's settings
TUTORIAL_AMBIENT = ("-ab", "1", "-ar", "5000", "-aa", "0.08", "-ad", "128", "-as", "64",
                    "-lw", "0", "-lr", "8")
CONVERGED_IRRADIANCE = ("-ab", "1", "-aa", "0", "-ad", "16384", "-as", "0", "-lw", "0",
                        "-lr", "8")
SUNNY_PROBE = """
void colorpict env 7 red green blue probe.hdr angmap.cal u v 0 0
env glow env_glow 0 0 4 1 1 1 0
env_glow source sky 0 0 4 0 1 0 360
"""
PROBE_POINTS = 300


def sunny_probe(work: Path) -> None:
    """A 64x64 angular map: sky of 1 and one pixel of 2000 (about 0.004 sr): the sun gives
    a facing point about as much irradiance as the whole sky, from 1/800 of the sphere, so an
    ambient ray finds it about once in 800 tries (128 + 64 rays per value: speckles)."""
    from pyrad.image import write_picture
    probe = np.ones((64, 64, 3), np.float32)
    probe[20, 40] = 2000.0
    write_picture(work / "probe.hdr", probe)


@pytest.mark.slow           # ~14 s: Radiance's converged values, 16384 rays at 300 points
def test_sunny_probe_at_the_tutorial_settings_no_noisier_than_radiance(tmp_path, radiance):
    """Irradiance at 300 points with random normals (each its own cache record) lit by the
    sunny probe, at the tutorial's ambient settings, against Radiance's converged value for
    each point (16384 rays, no cache: its noise is under 1 % where the tutorial settings'
    is tens of percent). Bounds: every value finite and non-negative; pyrad's mean absolute
    relative error no larger than Radiance's at the same settings (seed-statistics rule);
    pyrad's mean signed error no farther below or above zero than Radiance's (which is -13 %
    here: the cache's super-samples go where the first samples differ, and a sun found by
    none of the first 128 is never looked for) by more than 3 standard errors of the
    difference (Welch, as in seed_statistics). Measured: mean |error| pyrad 0.209, Radiance
    0.213 (limit 0.284); mean error pyrad -0.148, Radiance -0.154 (standard error 0.027)."""
    sunny_probe(tmp_path)
    rng = np.random.default_rng(4)
    points = rng.uniform(-100, 100, (PROBE_POINTS, 3))
    rays = np.hstack([points, random_directions(PROBE_POINTS, 5)])
    octree = write_octree(tmp_path, SUNNY_PROBE)
    ours = rtrace_values(octree, rays, "-I", *TUTORIAL_AMBIENT)
    truth = radiance_rtrace_values(radiance, tmp_path, SUNNY_PROBE, rays, "-I",
                                   *CONVERGED_IRRADIANCE)
    theirs = radiance_rtrace_values(radiance, tmp_path, SUNNY_PROBE, rays, "-I",
                                    *TUTORIAL_AMBIENT)
    assert np.all(ours >= 0)
    error = ours / truth - 1
    spread = compare_means(np.abs(error), np.abs(theirs / truth - 1))
    assert spread.passes, str(spread)
    signed_error = compare_means(error, theirs / truth - 1)
    assert abs(error.mean()) <= abs(signed_error.theirs) + 3 * signed_error.standard_error, \
        str(signed_error)
