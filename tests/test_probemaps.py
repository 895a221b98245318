"""Light-probe mappings (pyrad/probes/) and `pyrad probemap`, against analytic directions and
against Radiance itself.

The oracle checks use an asymmetric environment of coloured distant glows in known directions
(ENVIRONMENT below): Radiance's rpict photographs a mirror sphere in it orthographically
(-vtl, the sphere just filling the picture), as the seeds capture probes; the conversion of
that picture must show each colour where Radiance's own rcalc puts its direction with
angmap.cal or latlong.cal, and Radiance's rtrace reading the converted probes through colorpict
must see the environment the probe was made in, direction by direction. A left-right or
up-down mirrored probe fails them: every axis has a different colour at each end.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from conftest import CAL, run_pyrad
from pyrad.cli import run_command
from pyrad.errors import UsageError
from pyrad.image import read_picture, read_picture_stream, write_picture
from pyrad.image.exr import write_exr
from pyrad.probes.mappings import MAPPINGS, capture_frame
from pyrad.probes.resample import picture_position, pixel_coordinates, remap

BALL, ANGULAR, LATLONG = MAPPINGS["ball"], MAPPINGS["angular"], MAPPINGS["latlong"]
SIZE = 256                      # the rendered mirror ball's picture

AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
        "+z": (0, 0, 1), "-z": (0, 0, -1)}
SIN45 = np.sqrt(0.5)
# (u, v) of each axis: worked out by hand from the mappings' definitions (README, -help)
EXPECTED_UV = {
    "ball": {"+x": (0.5 + 0.5 * SIN45, 0.5), "-x": (0.5 - 0.5 * SIN45, 0.5),
             "+y": (0.5, 0.5 + 0.5 * SIN45), "-y": (0.5, 0.5 - 0.5 * SIN45), "+z": (0.5, 0.5)},
    "angular": {"+x": (0.75, 0.5), "-x": (0.25, 0.5), "+y": (0.5, 0.75), "-y": (0.5, 0.25),
                "+z": (0.5, 0.5)},
    "latlong": {"+x": (1.5, 0.5), "-x": (0.5, 0.5), "-z": (1.0, 0.5), "+z": (2.0, 0.5)},
}

# name, colour, direction, angular diameter (degrees): every axis end its own colour, and one
# off-axis glow that only a correctly oriented probe puts in the (+x, +y, +z) octant
ENVIRONMENT = [
    ("red", (1, 0, 0), (1, 0, 0), 40), ("green", (0, 1, 0), (0, 1, 0), 40),
    ("blue", (0, 0, 1), (0, 0, 1), 40), ("yellow", (1, 1, 0), (-1, 0, 0), 40),
    ("magenta", (1, 0, 1), (0, -1, 0), 40), ("cyan", (0, 1, 1), (0, 0, -1), 60),
    ("orange", (1, 0.5, 0), (1, 1, 1), 30),
]
BACKGROUND = (0.1, 0.1, 0.1)


def unit(vectors) -> np.ndarray:
    v = np.asarray(vectors, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle_between(a, b) -> np.ndarray:
    """Angle in radians, exact for tiny angles (atan2 of |a x b| and a.b, not acos)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def random_directions(count: int, seed: int = 7) -> np.ndarray:
    return unit(np.random.default_rng(seed).normal(size=(count, 3)))


def environment_colour(directions) -> np.ndarray:
    """The colour the environment shows in each direction (the first glow that holds it, as
    Radiance's sourcehit picks among glows), and its angular distance from any glow's edge."""
    d = unit(directions)
    colour = np.tile(np.array(BACKGROUND, np.float64), (len(d), 1))
    taken = np.zeros(len(d), bool)
    margin = np.full(len(d), np.inf)
    for _, rgb, centre, diameter in ENVIRONMENT:
        off = angle_between(d, unit(centre)[None, :])
        radius = np.radians(diameter / 2)
        margin = np.minimum(margin, np.abs(off - radius))
        hit = (off < radius) & ~taken
        colour[hit] = rgb
        taken |= hit
    return colour, margin


def environment_scene() -> str:
    lines = []
    for name, rgb, centre, diameter in ENVIRONMENT:
        lines.append(f"void glow {name} 0 0 4 {rgb[0]} {rgb[1]} {rgb[2]} 0")
        lines.append(f"{name} source {name}_glow 0 0 4 {centre[0]} {centre[1]} {centre[2]} "
                     f"{diameter}")
    lines.append(f"void glow background 0 0 4 {BACKGROUND[0]} {BACKGROUND[1]} {BACKGROUND[2]} 0")
    lines.append("background source everywhere 0 0 4 0 0 1 360")
    return "\n".join(lines) + "\n"


MIRROR_SPHERE = "void metal chrome 0 0 5 1 1 1 1 0\nchrome sphere ball 0 0 4 0 0 0 1\n"


def render_ball(radiance, work, camera=(0, 0, 1), up=(0, 1, 0), size=SIZE):
    """Radiance's orthographic picture of a unit mirror sphere from ``camera`` (-vtl, the view
    just 2 units wide: the sphere fills the inscribed circle)."""
    scene = work / "ball.rad"
    scene.write_text(MIRROR_SPHERE + environment_scene())
    octree = radiance.run("oconv", scene, cwd=work).stdout
    (work / "ball.oct").write_bytes(octree)
    view = ["-vtl", "-vp", *(10 * c for c in camera), "-vd", *(-c for c in camera),
            "-vu", *up, "-vh", "2", "-vv", "2"]
    picture = radiance.run("rpict", *view, "-x", size, "-y", size, "-ps", "1", "-pj", "0",
                           "-ab", "0", "-av", "0", "0", "0", "-dj", "0", "-w", "ball.oct",
                           cwd=work).stdout
    path = work / f"ball_{'_'.join(map(str, camera))}.hdr"
    path.write_bytes(picture)
    return path


def rcalc_uv(radiance, cal: str, directions) -> np.ndarray:
    """(u, v) of directions by Radiance's own rcalc evaluating ``cal`` (the oracle)."""
    text = "\n".join(" ".join(f"{c:.17g}" for c in d) for d in directions) + "\n"
    result = radiance.run("rcalc", "-f", CAL / cal, "-e", "Dx=$1;Dy=$2;Dz=$3;$1=u;$2=v",
                          input=text.encode())
    return np.array([[float(w) for w in line.split()] for line in result.stdout.decode().split(
        "\n") if line.strip()])


def pixel_at(picture: np.ndarray, u, v) -> np.ndarray:
    """The pixel whose area holds picture coordinates (u, v)."""
    column, row = picture_position(np.asarray(u), np.asarray(v), picture.shape[0])
    row = np.clip(np.rint(row).astype(int), 0, picture.shape[0] - 1)
    return picture[row, np.clip(np.rint(column).astype(int), 0, picture.shape[1] - 1)]


def pixel_directions(mapping, height: int):
    """Directions at a picture's pixel centres, and which are inside its mapped area."""
    rows, columns = np.meshgrid(np.arange(height) + 0.5,
                                np.arange(height * mapping.aspect) + 0.5, indexing="ij")
    return mapping.to_direction(*pixel_coordinates(columns, rows, height))


def away_from_edges(directions, pixels: float = 3) -> np.ndarray:
    """Directions more than ``pixels`` pixels of a SIZE-wide latlong (2 pi/SIZE radians each,
    the coarsest step of the chains below) from any glow's edge."""
    _, margin = environment_colour(directions.reshape(-1, 3))
    return margin.reshape(directions.shape[:-1]) > pixels * 2 * np.pi / SIZE


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("probemaps")


@pytest.fixture(scope="module")
def ball(radiance, work):
    """(path, pixels) of Radiance's mirror-ball picture, photographed from +z."""
    path = render_ball(radiance, work)
    return path, read_picture(path)[0]


@pytest.fixture(scope="module")
def converted(ball):
    """The ball as angular map and latitude-longitude picture, by the library."""
    pixels = ball[1]
    return {"angular": remap(pixels, BALL, ANGULAR, SIZE, SIZE),
            "latlong": remap(pixels, BALL, LATLONG, SIZE, SIZE // 2)}


# --- the mappings, analytically ------------------------------------------------------------
@pytest.mark.parametrize("name", list(EXPECTED_UV))
def test_axes_land_where_the_definitions_put_them(name):
    mapping = MAPPINGS[name]
    for axis, uv in EXPECTED_UV[name].items():
        u, v = mapping.from_direction(np.array([AXES[axis]], float))
        u, v = float(u[0]), float(v[0])
        if name == "latlong" and axis == "+z":
            u = 2.0 if u > 1 else u + 2.0          # the seam: u = 0 and u = 2 are one place
        assert (u, v) == pytest.approx(uv, abs=1e-12), (name, axis)
        back, inside = mapping.to_direction(*uv)
        assert inside and np.allclose(back, AXES[axis], atol=1e-12), (name, axis)


@pytest.mark.parametrize("name", ["ball", "angular"])
def test_minus_z_is_the_whole_rim_and_plus_z_the_centre(name):
    mapping = MAPPINGS[name]
    around = np.linspace(0, 2 * np.pi, 37)
    u, v = 0.5 + 0.5 * np.cos(around), 0.5 + 0.5 * np.sin(around)
    rim, inside = mapping.to_direction(u, v)
    assert inside.all() and np.allclose(rim, (0, 0, -1), atol=1e-7)
    centre, _ = mapping.to_direction(0.5, 0.5)
    assert np.allclose(centre, (0, 0, 1))
    _, outside = mapping.to_direction(np.array([0.0, 1.0, 0.02]), np.array([0.0, 1.0, 0.02]))
    assert not outside.any()                     # the picture's corners are no direction


def test_latlong_top_and_bottom_rows_are_up_and_down():
    u = np.linspace(0, 2, 9)
    up, _ = LATLONG.to_direction(u, np.ones_like(u))
    down, _ = LATLONG.to_direction(u, np.zeros_like(u))
    assert np.allclose(up, (0, 1, 0)) and np.allclose(down, (0, -1, 0))
    assert np.allclose(LATLONG.from_direction(np.array([[0, 1.0, 0], [0, -1.0, 0]]))[1], [1, 0])


def test_ball_is_a_mirror_sphere_seen_from_plus_z():
    """Each ball point reflects the view ray (0, 0, -1) about the sphere's normal there: the
    reflection law, independently of the mapping's closed form."""
    rng = np.random.default_rng(3)
    s, t = rng.uniform(-1, 1, (2, 4000))
    keep = s * s + t * t < 1
    s, t = s[keep], t[keep]
    normal = np.stack([s, t, np.sqrt(1 - s * s - t * t)], axis=-1)
    view = np.array([0, 0, -1.0])
    reflected = view - 2 * (normal @ view)[:, None] * normal
    seen, inside = BALL.to_direction((s + 1) / 2, (t + 1) / 2)
    assert inside.all() and np.abs(seen - reflected).max() < 1e-12


@pytest.mark.parametrize("name", list(MAPPINGS))
def test_random_directions_round_trip(name):
    mapping = MAPPINGS[name]
    d = random_directions(20000)
    back, inside = mapping.to_direction(*mapping.from_direction(d))
    assert inside.all()
    assert angle_between(back, d).max() < 1e-11   # measured: ball 3.7e-13 rad, others 2e-15
    assert np.allclose(np.linalg.norm(back, axis=-1), 1, atol=1e-14)


@pytest.mark.parametrize("name, cal", [("angular", "angmap.cal"), ("latlong", "latlong.cal")])
def test_the_cal_files_agree_with_the_mappings(radiance, name, cal):
    """Radiance's rcalc evaluating cal/angmap.cal and cal/latlong.cal gives the mappings' u, v."""
    d = np.concatenate([random_directions(300), unit([[1, 2, 3], [-1, 0.2, 0.1], [0, 1, 1e-3]])])
    expected = np.stack(MAPPINGS[name].from_direction(d), axis=-1)
    assert np.abs(rcalc_uv(radiance, cal, d) - expected).max() < 1e-8


def test_pixels_are_areas_centred_at_half_integers():
    """Pixel (column i, row j from the top) of an H-row picture is centred at
    ((i+0.5)/H, 1-(j+0.5)/H), as rpict's pixels are."""
    u, v = pixel_coordinates(np.array([0.5, 63.5]), np.array([0.5, 63.5]), 64)
    assert np.allclose(u, [0.5 / 64, 63.5 / 64]) and np.allclose(v, [1 - 0.5 / 64, 0.5 / 64])
    # +x on a 64-pixel angular map: u = 0.75, v = 0.5, between rows 31 and 32 at column 47.5
    column, row = picture_position(*ANGULAR.from_direction(np.array([[1.0, 0, 0]])), 64)
    assert (float(column[0]), float(row[0])) == pytest.approx((47.5, 31.5))
    # +x on a 64-pixel ball: r = sin(45 degrees), u = 0.5 + 0.5 r, column 64 u - 0.5 = 54.127
    column, row = picture_position(*BALL.from_direction(np.array([[1.0, 0, 0]])), 64)
    assert (float(column[0]), float(row[0])) == pytest.approx((31.5 + 32 * SIN45, 31.5))
    # +x on a 128 x 64 latlong: u = 1.5 at column 95.5; -z at the centre, column 63.5
    column, row = picture_position(*LATLONG.from_direction(np.array([[1.0, 0, 0], [0, 0, -1]])),
                                   64)
    assert np.allclose(column, [95.5, 63.5]) and np.allclose(row, [31.5, 31.5])


def test_capture_frame_rotates_the_camera_onto_minus_z():
    assert np.allclose(capture_frame((0, 0, -1), (0, 1, 0)), np.eye(3))
    frame = capture_frame((1, 0, 0), (0, 0, 1))     # looking along +x, z up
    assert np.allclose(frame @ (-1, 0, 0), (0, 0, 1))   # behind the camera: the ball's centre
    assert np.allclose(frame @ (0, 0, 1), (0, 1, 0))    # up is up in the picture
    assert np.allclose(frame @ (0, -1, 0), (1, 0, 0))   # the camera's right: the picture's
    assert np.allclose(frame @ frame.T, np.eye(3)) and np.isclose(np.linalg.det(frame), 1)
    for bad in [((0, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 2, 0))]:
        with pytest.raises(UsageError):
            capture_frame(*bad)


# --- resampling a smooth analytic environment ----------------------------------------------
def smooth_environment(directions) -> np.ndarray:
    d = np.asarray(directions)
    return np.stack([1 + d[..., 0], 1.2 + d[..., 1] * d[..., 2], 1 + 0.5 * d[..., 2] ** 2],
                    axis=-1)


def analytic_picture(mapping, height: int) -> np.ndarray:
    """A picture in ``mapping`` of smooth_environment, each pixel its centre's value."""
    d, inside = pixel_directions(mapping, height)
    return np.where(inside[..., None], smooth_environment(d), 0.0).astype(np.float32)


@pytest.mark.parametrize("source", list(MAPPINGS))
@pytest.mark.parametrize("target", list(MAPPINGS))
def test_remap_of_a_smooth_environment(source, target):
    """Every pair of mappings: the redrawn picture holds the environment's values at its own
    pixels' directions (away from a ball's rim, where all of -z is squeezed into a pixel)."""
    source, target = MAPPINGS[source], MAPPINGS[target]
    picture = analytic_picture(source, 128)
    out = remap(picture, source, target, 128 * target.aspect, 128)
    assert out.dtype == np.float32 and np.isfinite(out).all()
    rows, columns = np.meshgrid(np.arange(128) + 0.5, np.arange(128 * target.aspect) + 0.5,
                                indexing="ij")
    d, inside = target.to_direction(*pixel_coordinates(columns, rows, 128))
    keep = inside & (d[..., 2] > (-0.9 if "ball" in (source.name, target.name) else -0.99))
    error = np.abs(out - smooth_environment(d))[keep]
    assert error.max() < 0.015, (source.name, target.name, error.max())   # measured 0.007
    # pixels across the rim hold the mean of their part inside; wholly outside ones are 0
    if target.aspect == 1:
        s, t = 2 * columns / 128 - 1, 1 - 2 * rows / 128
        assert (out[np.hypot(s, t) > 1 + 1.5 / 128] == 0).all()


def test_shrinking_averages_instead_of_aliasing():
    """A fine checkerboard ball shrunk 8 times: each output pixel is the mean, not a sample."""
    n = 512
    board = ((np.arange(n)[:, None] + np.arange(n)[None, :]) % 2).astype(np.float32)
    picture = np.repeat(board[..., None], 3, axis=2)
    small = remap(picture, BALL, BALL, n // 8, n // 8)
    rows, columns = np.meshgrid(np.arange(n // 8) + 0.5, np.arange(n // 8) + 0.5, indexing="ij")
    _, inside = BALL.to_direction(*pixel_coordinates(columns, rows, n // 8))
    assert np.abs(small[inside] - 0.5).max() < 0.05


# --- Radiance's mirror ball ----------------------------------------------------------------
def glow_test_directions(margin_degrees: float = 4.0):
    """Directions well inside each glow or the background, with their colours: at least
    ``margin_degrees`` and 3 of the ball's pixels from any glow's edge. A ball pixel spans
    4 / (SIZE cos(theta/2)) radians (r = sin(theta/2)), 1 degree at theta 154 degrees."""
    d = random_directions(4000, seed=11)
    colour, margin = environment_colour(d)
    theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
    ball_pixel = 4.0 / (SIZE * np.maximum(np.cos(theta / 2), 1e-3))
    keep = margin > np.maximum(np.radians(margin_degrees), 3 * ball_pixel)
    # the glows' centres too, but not -z: angmap.cal sends exactly -z to the centre (r = 0)
    centres = unit([c for _, _, c, _ in ENVIRONMENT if c != (0, 0, -1)])
    return (np.concatenate([d[keep], centres]),
            np.concatenate([colour[keep], environment_colour(centres)[0]]))


@pytest.mark.parametrize("name, cal", [("angular", "angmap.cal"), ("latlong", "latlong.cal")])
def test_converted_ball_shows_each_colour_where_the_cal_file_looks(radiance, converted, name,
                                                                    cal):
    directions, colours = glow_test_directions()
    uv = rcalc_uv(radiance, cal, directions)
    seen = pixel_at(converted[name], uv[:, 0], uv[:, 1])
    assert np.abs(seen - colours).max() < 0.02


def test_the_test_catches_a_mirrored_probe(radiance, ball):
    """The same check on a ball flipped left-right (pflip -h) or upside down fails."""
    directions, colours = glow_test_directions()
    uv = rcalc_uv(radiance, "angmap.cal", directions)
    for flipped in (ball[1][:, ::-1], ball[1][::-1]):
        seen = pixel_at(remap(np.ascontiguousarray(flipped), BALL, ANGULAR, SIZE, SIZE),
                        uv[:, 0], uv[:, 1])
        assert np.abs(seen - colours).max() > 0.5


def test_converted_map_matches_radiances_own_angular_probe(radiance, work, converted):
    """rpict -vta -vh 360 -vv 360 from the sphere's centre looking at +z, flipped left-right
    (pflip -c -h, as pyrad demo makes its probe) is an angular map made without any mirror:
    away from the glows' edges the ball's conversion is the same picture."""
    (work / "sky.rad").write_text(environment_scene())
    (work / "sky.oct").write_bytes(radiance.run("oconv", "sky.rad", cwd=work).stdout)
    raw = radiance.run("rpict", "-vta", "-vp", "0", "0", "0", "-vd", "0", "0", "1", "-vu", "0",
                       "1", "0", "-vh", "360", "-vv", "360", "-x", SIZE, "-y", SIZE, "-ps", "1",
                       "-pj", "0", "-w", "sky.oct", cwd=work).stdout
    (work / "vta.hdr").write_bytes(raw)
    flipped = radiance.run("pflip", "-c", "-h", "vta.hdr", cwd=work).stdout
    (work / "vta_flipped.hdr").write_bytes(flipped)
    reference = read_picture(work / "vta_flipped.hdr")[0]
    mine = converted["angular"]
    directions, inside = pixel_directions(ANGULAR, SIZE)
    away = inside & away_from_edges(directions)
    assert away.mean() > 0.6
    assert np.abs(mine - reference)[away].max() < 0.02     # RGBE rounding: measured 0.015


def test_chained_conversions_agree_with_the_direct_one(ball, converted):
    """ball -> angular -> latlong -> angular, and ball -> angular -> latlong, against the
    direct conversions: the same pictures but for the extra resampling's blur at the glows'
    edges. Measured: ball -> angular -> latlong 1.6% mean difference (of the mean value),
    0.0044 at most (RGBE rounding) more than 3 latlong pixels from an edge; the angular round
    trip 2.9% and 0.010, the latlong of SIZE columns being coarser near -z than the map."""
    angular, latlong = converted["angular"], converted["latlong"]
    via_angular = remap(angular, ANGULAR, LATLONG, SIZE, SIZE // 2)
    round_trip = remap(via_angular, LATLONG, ANGULAR, SIZE, SIZE)
    for chained, direct, mapping in ((via_angular, latlong, LATLONG),
                                     (round_trip, angular, ANGULAR)):
        difference = np.abs(chained - direct).max(axis=-1)
        directions, inside = pixel_directions(mapping, direct.shape[0])
        away = inside & away_from_edges(directions)
        assert away.mean() > 0.6
        assert difference[away].max() < 0.02, mapping.name
        assert difference.mean() / direct.mean() < 0.04, mapping.name


def test_capture_direction_options(radiance, work, converted):
    """A ball photographed from +x with z up, converted with -vd -1 0 0 -vu 0 0 1, is the same
    environment as the ball photographed from +z."""
    path = render_ball(radiance, work, camera=(1, 0, 0), up=(0, 0, 1))
    pixels = read_picture(path)[0]
    out = remap(pixels, BALL, ANGULAR, SIZE, SIZE, capture_frame((-1, 0, 0), (0, 0, 1)))
    directions, colours = glow_test_directions(margin_degrees=6)
    u, v = ANGULAR.from_direction(directions)
    assert np.abs(pixel_at(out, u, v) - colours).max() < 0.02
    # ... and without the options the environment comes out turned: red is not at +x
    plain = remap(pixels, BALL, ANGULAR, SIZE, SIZE)
    assert np.abs(pixel_at(plain, u, v) - colours).max() > 0.5


LIT_BY_PROBE = """\
void colorpict probe_image
7 red green blue {picture} {cal} u v
0
0
probe_image glow probe_glow 0 0 4 1 1 1 0
probe_glow source environment 0 0 4 0 1 0 360
"""


def trace_environment(run, work, picture, cal, directions, name):
    """The environment's colour in each direction, as a renderer lit by ``picture`` through
    colorpict and ``cal`` sees it (rtrace -ov from the origin)."""
    (work / f"{name}.rad").write_text(LIT_BY_PROBE.format(picture=picture, cal=cal))
    rays = "".join(f"0 0 0 {d[0]:.9f} {d[1]:.9f} {d[2]:.9f}\n" for d in directions).encode()
    values = run(name, rays)
    return np.array([[float(w) for w in line.split()] for line in values.decode().split("\n")
                     if line.strip()])


def test_radiance_sees_the_environment_through_angmap_and_latlong(radiance, work, converted):
    """Radiance's rtrace, lit by each converted probe through colorpict (angmap.cal, and
    latlong.cal on the 2:1 picture), sees each glow's colour in its direction."""
    write_picture(work / "converted_angular.hdr", converted["angular"])
    write_picture(work / "converted_latlong.hdr", converted["latlong"])
    directions, colours = glow_test_directions()

    def radiance_rtrace(name, rays):
        octree = radiance.run("oconv", f"{name}.rad", cwd=work).stdout
        (work / f"{name}.oct").write_bytes(octree)
        return radiance.run("rtrace", "-h", "-ov", "-w", f"{name}.oct", input=rays,
                            cwd=work).stdout

    seen = {cal: trace_environment(radiance_rtrace, work, f"converted_{kind}.hdr", cal,
                                   directions, f"lit_{kind}")
            for kind, cal in (("angular", "angmap.cal"), ("latlong", "latlong.cal"))}
    for cal, values in seen.items():
        assert np.abs(values - colours).max() < 0.02, cal
    # everywhere, edges of glows included, the two probes light alike
    every = random_directions(3000, seed=5)
    every = every[every[:, 2] > -0.999]          # angmap.cal sends exactly -z to the centre
    a = trace_environment(radiance_rtrace, work, "converted_angular.hdr", "angmap.cal", every,
                          "lit_angular")
    b = trace_environment(radiance_rtrace, work, "converted_latlong.hdr", "latlong.cal", every,
                          "lit_latlong")
    difference = np.abs(a - b).max(axis=1)
    away = away_from_edges(every)
    assert difference[away].max() < 0.02          # measured 0.014 (RGBE rounding)
    assert np.median(difference) < 0.005 and (difference > 0.1).mean() < 0.08  # measured 4.5%


@pytest.mark.parametrize("kind, cal", [("angular", "angmap.cal"), ("latlong", "latlong.cal")])
def test_pyrad_sees_the_environment_through_the_cal_files(work, converted, kind, cal):
    """pyrad's own oconv and rtrace read the converted probes through colorpict alike."""
    write_picture(work / f"pyrad_{kind}.hdr", converted[kind])
    directions, colours = glow_test_directions()

    def pyrad_rtrace(name, rays):
        octree = run_pyrad("oconv", f"{name}.rad", cwd=work, check=True).stdout
        (work / f"{name}.oct").write_bytes(octree)
        return run_pyrad("rtrace", "-h", "-ov", "-w", f"{name}.oct", input=rays,
                         cwd=work, check=True).stdout

    values = trace_environment(pyrad_rtrace, work, f"pyrad_{kind}.hdr", cal, directions,
                               f"pyrad_lit_{kind}")
    assert np.abs(values - colours).max() < 0.02


# --- the command ---------------------------------------------------------------------------
@pytest.fixture
def probemap(capsys):
    def run(*args):
        status = run_command("probemap", [str(a) for a in args])
        captured = capsys.readouterr()
        return status, captured.out, captured.err
    return run


def test_command_matches_the_library(probemap, ball, converted, tmp_path):
    path = ball[0]
    status, _, err = probemap("-i", "ball", "-o", "latlong", path, tmp_path / "ll.hdr")
    assert status == 0 and err == ""
    picture, header = read_picture(tmp_path / "ll.hdr")
    assert picture.shape == (SIZE // 2, SIZE, 3)          # default: N x N/2 from an N ball
    assert np.abs(picture - converted["latlong"]).max() <= 0.01 * converted["latlong"].max()
    assert header.view is None and "probemap -i ball -o latlong" in header.lines
    status, _, err = probemap("-i", "latlong", "-o", "ball", "-x", 64, tmp_path / "ll.hdr",
                              tmp_path / "small.hdr")
    assert status == 0 and read_picture(tmp_path / "small.hdr")[0].shape == (64, 64, 3)


def test_command_reads_standard_input_and_writes_standard_output(ball):
    result = run_pyrad("probemap", "-o", "angular", "-s", "2", input=ball[0].read_bytes(),
                       check=True)
    picture, _ = read_picture_stream(io.BytesIO(result.stdout))
    assert picture.shape == (SIZE, SIZE, 3) and np.isfinite(picture).all()
    assert result.stderr == b""


@pytest.fixture
def pictures(tmp_path):
    def make(width, height, name="p.hdr"):
        path = tmp_path / name
        write_picture(path, np.ones((height, width, 3), np.float32))
        return path
    return make


@pytest.mark.parametrize("args, status, message", [
    (["-i", "ball", "{40x30}"], 1, "a ball picture must be square, got 40x30"),
    (["-i", "angular", "{40x30}"], 1, "an angular picture must be square"),
    (["-i", "latlong", "{40x40}"], 1, "a latlong picture must be 2:1"),
    (["-i", "mirror", "{40x40}"], 2, "unknown probe mapping 'mirror' (one of ball, angular, "
                                     "latlong)"),
    (["-o", "cube", "{40x40}"], 2, "unknown probe mapping 'cube'"),
    (["-o", "latlong", "-x", "101", "{40x40}"], 2, "-x 101 is odd"),
    (["-o", "angular", "-x", "64", "-y", "32", "{40x40}"], 2, "-x 64 -y 32 is not"),
    (["-x", "0", "{40x40}"], 2, "option -x expects a positive size"),
    (["-x", "big", "{40x40}"], 2, "option -x expects an integer"),
    (["-x", "100000", "{40x40}"], 2, "more than"),
    (["-s", "0", "{40x40}"], 2, "option -s expects 1 to 16"),
    (["-vd", "0", "0", "0", "{40x40}"], 2, "view direction (-vd) must not be zero"),
    (["-vu", "0", "0", "2", "{40x40}"], 2, "must not be parallel"),
    (["-vd", "1", "0", "{40x40}"], 2, "option -vd expects a number"),
    (["-q", "{40x40}"], 2, "unknown option '-q'"),
    (["{40x40}", "out.hdr", "third"], 2, "usage: probemap"),
    (["/nonexistent/probe.hdr"], 1, "cannot open '/nonexistent/probe.hdr'"),
])
def test_bad_input_is_one_error_line(probemap, pictures, tmp_path, monkeypatch, args, status,
                                     message):
    monkeypatch.chdir(tmp_path)
    words = [str(pictures(40, 30, "a.hdr")) if a == "{40x30}" else
             str(pictures(40, 40, "b.hdr")) if a == "{40x40}" else a for a in args]
    got, out, err = probemap(*words)
    lines = err.strip().split("\n")
    assert got == status and out == "" and len(lines) == 1, (got, err)
    assert lines[0].startswith("pyrad probemap: error: ") and message in lines[0], lines[0]
    assert not (tmp_path / "out.hdr").exists()


def test_no_nan_or_inf_reaches_the_output(probemap, tmp_path):
    bad = np.ones((32, 32, 3), np.float32)
    bad[3, 4] = np.nan
    bad[10, 10] = np.inf
    write_exr(tmp_path / "bad.exr", bad)
    status, _, err = probemap("-o", "latlong", tmp_path / "bad.exr", tmp_path / "out.exr")
    assert status == 0, err
    out, _ = read_picture(tmp_path / "out.exr")
    assert np.isfinite(out).all()
