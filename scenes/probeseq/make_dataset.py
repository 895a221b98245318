"""The probe-sequence ground truth: a yard whose slatted fence throws oblique bars of sun across
a probe path, made and measured by pyrad itself (issue 15 item 5; README "Probe sequences").

    python scenes/probeseq/make_dataset.py [--out DIR] [--quick]

writes into DIR (default scenes/probeseq/out/, gitignored):

  straight/probe_NNN.hdr, straight.seq   angular-map probes along the straight path
  bent/probe_NNN.hdr, bent.seq           the same along the bent path
  mirror/ball_NNN.hdr, mirror.seq        mirror-ball captures at the straight path's positions
  reference.hdr                          the virtual objects in the real yard
  <variant>.hdr                          the objects lit only by probes (VARIANTS)
  <path>_mksource_residual.seq, <path>_mksource_residual/
                                         pyrad mksource's residual sequence and strength
                                         file (the mksource variants)
  checks.txt, errors.txt                 the probe checks and the error table

and prints both tables. The scene files are yard.rad (the real geometry: sun, sky, ground,
fence), objects.rad (the virtual objects) and camera.vp, beside this script.

How each part is made, and why:

probes
    ``rpict -vta -vp P -vd 0 0 1 -vu 0 1 0 -vh 360 -vv 360 -ps 1 -ab 0 -av A -dv-`` of
    yard.rad, flipped left-right (``pflip -c -h``, as pyrad demo does). Looking at the zenith
    with +y up puts world +z at the centre of the angular map, +x right and +y up, which is
    angmap.cal's frame: the probes need no transform and the sequence positions are scene
    coordinates. The sun is too small for a one-ray-a-pixel -vta render (4 degrees: about three
    1.4-degree pixels of a 256x256 probe, less than one 5.6-degree pixel of a 64x64 one; a
    pixel's one ray hits or misses it by chance), so it is rendered invisible (-dv-) and its
    energy put back: SUN_SAMPLES directions spread evenly over the
    sun's disc are traced from the probe position to find which are visible past the fence,
    and each visible one adds L * omega / SUN_SAMPLES over the solid angle of the pixel it
    falls in. Each pixel then holds the mean radiance over its solid angle, even half-hidden
    behind a slat.
mirror-ball captures
    an orthographic view (-vtl, -vh -vv 2R) of a sphere of ``metal chrome 0 0 5 1 1 1 1 0``
    and radius R centred on each position of the straight path, seen from +x (the sequence
    file's ``camera 1 0 0``); the rest as for the angular probes (-dv-, the sun put back on
    the ball where it is reflected: normal n = (d + a)/|d + a|, visibility from the ball's
    surface, pixel solid angle 16/(W H) since a mirror ball maps image area to solid angle as
    dOmega = 4 dA / R^2). mirrorball.cal reads these pictures as they are.
reference and lit renders
    ``rpict -vf camera.vp -ps 1 -ab 1 -aa 0 -ad D -as D/2 -av A -dj 1 -u-``: no irradiance
    cache, one hemisphere per pixel. The probes are -ab 0 with -av A, so every real surface
    a probe sees is its direct light plus A times its reflectance. The reference sees the real
    surfaces the same way (-aE excludes the ground and the fence from the ambient calculation,
    so they, too, are direct light plus A times their reflectance, whether seen by the camera,
    in the glossy ball or by an object's hemisphere), and the objects gather one bounce: an
    object lit by the probes at -ab 1 sums exactly what the reference's objects sum, except
    where the probes' interpolation is wrong. That is what the errors measure.
    The lit renders hold objects.rad and the probes only (a glow on a 360-degree source, no
    ground plane: the lower half of the probes is the real ground, bars of sun and all), as
    Khoury lights his virtual objects only by the probe data. Two things a capture cannot know
    are left in the reference, and are a floor under every method's error: the objects'
    shadows on the real ground and their light reflected off it.
mksource variants
    the projection render's light given to ``pyrad mksource``: the sun seen along the path
    becomes a distant light source (shadow rays: the objects' shadows on each other sharp,
    no ambient noise from the sun's few pixels), its strength at a point looked up along the
    path in the sun's direction (a probesource pattern); the residual sequence, each probe
    without the sun, lights the ambient rays (probeseq projection). Same render settings.
errors
    radcompare's relative measure (tests/picture_compare.py, ../shared/DESIGN.md) after
    ``pfilt -1 -r 1 -x 128 -y 128 -pa 1``, over the pixels of the reduced picture that are
    wholly object (a mask render of the objects alone as glows).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent

SUN_DIRECTION = np.array([0.6, -1.0, 0.25]) / math.sqrt(0.36 + 1.0 + 0.0625)
SUN_ANGLE = 4.0                           # degrees across, as in yard.rad
SUN_RADIANCE = 2610.0
SUN_SOLID_ANGLE = 2 * math.pi * (1 - math.cos(math.radians(SUN_ANGLE / 2)))
SUN_SAMPLES = 1024
AMBIENT_VALUE = 0.8                       # -av of every render
EXCLUDED = ("ground_grey", "fence_wood")  # real surfaces: direct light + -av, as in the probes
PATH_HEIGHT = 0.7
BALL_RADIUS = 0.15
BALL_CAMERA = np.array([1.0, 0.0, 0.0])   # from the ball toward the capturing camera
BALL_UP = np.array([0.0, 0.0, 1.0])
PROBE_VIEW = "-vta -vp {x:.6g} {y:.6g} {z:.6g} -vd 0 0 1 -vu 0 1 0 -vh 360 -vv 360"


@dataclass(frozen=True)
class Settings:
    """How big and how converged: the full dataset or a quick one (tests, --quick)."""
    probes: int = 81              # per path, over 4 m: 0.05 m apart (a bar of sun is 0.6 m
    probe_size: int = 256         # of the path, its soft edges 0.1-0.2 m)
    size: int = 256               # reference and lit renders, reduced to 128 to be measured
    divisions: int = 512          # -ad (-as half of it): the sun, reached only by these
                                  # samples in the lit renders, needs many a hemisphere
                                  # (512x512 at -ad 256, the same rays: 0.20 for projection)

    @property
    def render_options(self) -> dict:
        return dict(ps=1, ab=1, aa=0, ad=self.divisions, as_=self.divisions // 2,
                    av=(AMBIENT_VALUE,) * 3, dj=1, u=False, x=self.size, y=self.size)


FULL = Settings()
QUICK = Settings(probes=81, probe_size=64, size=256, divisions=128)


# ---------------------------------------------------------------------------------------------
# the probe paths
def straight_path(count: int) -> np.ndarray:
    """count positions from x = -2 to 2 along y = 0, PATH_HEIGHT up."""
    x = np.linspace(-2.0, 2.0, count)
    return np.column_stack([x, np.zeros(count), np.full(count, PATH_HEIGHT)])


def bent_path(count: int) -> np.ndarray:
    """count positions evenly spaced along (-2,-.35) -> (0,.15) -> (2,-.35), PATH_HEIGHT up:
    two legs bent 28 degrees at a vertex (a probe sits on it when count is odd)."""
    corners = np.array([[-2.0, -0.35, PATH_HEIGHT], [0.0, 0.15, PATH_HEIGHT],
                        [2.0, -0.35, PATH_HEIGHT]])
    leg = np.linalg.norm(corners[1] - corners[0])
    s = np.linspace(0.0, 2 * leg, count)
    first = s <= leg
    t = np.where(first, s / leg, (s - leg) / leg)[:, None]
    return np.where(first[:, None], corners[0] + t * (corners[1] - corners[0]),
                    corners[1] + t * (corners[2] - corners[1]))


# ---------------------------------------------------------------------------------------------
# angular maps (angmap.cal) and mirror balls (mirrorball.cal) in numpy
def angmap_uv(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """angmap.cal's u, v of unit directions."""
    d = np.hypot(directions[:, 0], directions[:, 1])
    r = np.where(d > 0, np.arccos(np.clip(directions[:, 2], -1, 1)) / (2 * math.pi)
                 / np.where(d > 0, d, 1), 0.0)
    return 0.5 + directions[:, 0] * r, 0.5 + directions[:, 1] * r


def angmap_pixels(size: int) -> tuple[np.ndarray, np.ndarray]:
    """The direction (size, size, 3) and solid angle (size, size) of each pixel of a
    size x size angular map, top row first (zero solid angle outside the disc). angmap.cal
    puts the angle from +z at 2 pi rho (rho the distance from the centre in u units), so
    dOmega = sin(theta) dtheta dphi = 2 pi sin(2 pi rho) / rho dA."""
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, centres[::-1])
    du, dv = u - 0.5, v - 0.5
    rho = np.hypot(du, dv)
    theta = 2 * math.pi * rho
    inside = rho < 0.5
    safe = np.where(rho > 0, rho, 1.0)
    sin_theta = np.sin(theta)
    direction = np.stack([du / safe * sin_theta, dv / safe * sin_theta, np.cos(theta)], -1)
    ratio = np.where(rho > 0, sin_theta / safe, 2 * math.pi)
    solid_angle = np.where(inside, 2 * math.pi * ratio / (size * size), 0.0)
    return direction, solid_angle


def mirrorball_uv(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """mirrorball.cal's u, v and the ball's normal for unit directions: the normal that
    reflects the camera's view (-a) into d is (d + a)/|d + a|; the picture's right is
    (-a) x up, as rpict's, and its up is BALL_UP."""
    normal = directions + BALL_CAMERA
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    right = np.cross(-BALL_CAMERA, BALL_UP)
    return 0.5 + 0.5 * normal @ right, 0.5 + 0.5 * normal @ BALL_UP, normal


def mirrorball_pixels(size: int) -> tuple[np.ndarray, np.ndarray]:
    """The direction (size, size, 3) each pixel of a size x size mirror-ball capture shows
    and its solid angle, 16 / size^2 inside the ball (dOmega = 4 dA / R^2), zero outside."""
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, centres[::-1])
    x, y = 2 * u - 1, 2 * v - 1
    inside = x * x + y * y < 1
    depth = np.sqrt(np.clip(1 - x * x - y * y, 0, None))
    right = np.cross(-BALL_CAMERA, BALL_UP)
    normal = x[..., None] * right + y[..., None] * BALL_UP + depth[..., None] * BALL_CAMERA
    direction = 2 * (normal @ BALL_CAMERA)[..., None] * normal - BALL_CAMERA
    return direction, np.where(inside, 16.0 / (size * size), 0.0)


def irradiance(rgb: np.ndarray, normal, pixels=angmap_pixels) -> np.ndarray:
    """A square probe's irradiance (RGB) on a surface facing ``normal``: the probe's radiance
    times the cosine, summed over the pixels' solid angles (``pixels``: angmap_pixels or
    mirrorball_pixels)."""
    direction, solid_angle = pixels(rgb.shape[0])
    cosine = np.clip(direction @ np.asarray(normal, np.float64), 0, None)
    weight = cosine * solid_angle
    return np.einsum("ij,ijc->c", weight, rgb.astype(np.float64))


# ---------------------------------------------------------------------------------------------
# the sun, put back into probes rendered with -dv-
def sun_disc_directions(count: int = SUN_SAMPLES) -> np.ndarray:
    """count directions spread evenly over the sun's disc (a sunflower pattern, equal solid
    angle each): deterministic, no seed."""
    k = np.arange(count) + 0.5
    cos_gamma = 1 - (k / count) * (1 - math.cos(math.radians(SUN_ANGLE / 2)))
    sin_gamma = np.sqrt(1 - cos_gamma ** 2)
    phi = k * math.pi * (3 - math.sqrt(5))
    e1 = np.cross(SUN_DIRECTION, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(SUN_DIRECTION, e1)
    return (cos_gamma[:, None] * SUN_DIRECTION + sin_gamma[:, None]
            * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2))


def sun_visible(octree: Path, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Whether each ray reaches the sun: pyrad rtrace's value along it is the sun's radiance
    when nothing is in the way (a slat lit by the sun is a thousand times dimmer)."""
    rays = np.ascontiguousarray(np.hstack([origins, directions]), np.float64)
    values = rtrace(octree, ["-fdd", "-ov", "-ab", "0", "-dv+", "-u-"], rays.tobytes())
    values = np.frombuffer(values, np.float64).reshape(-1, 3)
    return values[:, 1] > 0.5 * SUN_RADIANCE


def add_sun(rgb: np.ndarray, u: np.ndarray, v: np.ndarray, visible: np.ndarray,
            pixel_solid_angle) -> None:
    """Add each visible sun sample's L omega / SUN_SAMPLES to the pixel (u, v) falls in, as
    radiance over that pixel's solid angle (an array indexed like rgb, or one number)."""
    rows, columns = rgb.shape[:2]
    column = np.clip((u * columns).astype(int), 0, columns - 1)[visible]
    row = np.clip(rows - 1 - (v * rows).astype(int), 0, rows - 1)[visible]
    omega = pixel_solid_angle[row, column] if np.ndim(pixel_solid_angle) else pixel_solid_angle
    energy = np.broadcast_to(SUN_RADIANCE * SUN_SOLID_ANGLE / SUN_SAMPLES / omega, row.shape)
    np.add.at(rgb, (row, column), energy[:, None] * np.ones(3, np.float32))


# ---------------------------------------------------------------------------------------------
# running pyrad
def pyrad_command(args: list[str], stdin: bytes | None = None, cwd: Path | None = None) -> bytes:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO),
                                                       os.environ.get("PYTHONPATH", "")]))
    result = subprocess.run([sys.executable, "-m", "pyrad", *args], input=stdin,
                            capture_output=True, cwd=cwd, env=env)
    if result.returncode != 0:
        raise RuntimeError(f"pyrad {' '.join(args)}: {result.stderr.decode(errors='replace')}")
    return result.stdout


def rtrace(octree: Path, options: list[str], rays: bytes) -> bytes:
    return pyrad_command(["rtrace", "-h", *options, str(octree)], rays)


def oconv(files: list[Path], octree: Path) -> Path:
    octree.write_bytes(pyrad_command(["oconv", *map(str, files)]))
    return octree


def render(scene, view: str, **options):
    import pyrad
    return pyrad.render(scene, view, **options)


# ---------------------------------------------------------------------------------------------
# the probes
def write_sequence(path: Path, positions: np.ndarray, pictures: list[str],
                   header: list[str], keywords: list[str] = ()) -> Path:
    lines = [f"# {line}" for line in header] + list(keywords)
    lines += [f"{x:.6f} {y:.6f} {z:.6f} {name}" for (x, y, z), name in zip(positions, pictures)]
    path.write_text("\n".join(lines) + "\n")
    return path


def probe_view(position) -> str:
    return PROBE_VIEW.format(x=position[0], y=position[1], z=position[2])


def angular_probe(scene, position, size: int) -> np.ndarray:
    """One angular-map probe at position (H, W, 3) without the sun (-dv-), flipped."""
    rgb, _ = render(scene, probe_view(position), x=size, y=size, ps=1, ab=0,
                    av=(AMBIENT_VALUE,) * 3, dv=False, dj=1, u=False)
    return np.ascontiguousarray(rgb[:, ::-1])               # pflip -c -h


def sun_seen(octree: Path, origins: np.ndarray, surface_normals=None) -> np.ndarray:
    """(probes, SUN_SAMPLES) visibility of the sun's disc directions from each origin, or
    from the ball's surface around each origin (mirror balls), in one pyrad rtrace."""
    directions = sun_disc_directions()
    if surface_normals is None:
        starts = np.repeat(origins, len(directions), axis=0)
    else:
        starts = (origins[:, None] + BALL_RADIUS * (1 + 1e-4) * surface_normals[None]
                  ).reshape(-1, 3)
    rays = np.tile(directions, (len(origins), 1))
    return sun_visible(octree, starts, rays).reshape(len(origins), len(directions))


def make_angular_probes(out: Path, name: str, positions: np.ndarray, size: int) -> Path:
    import pyrad
    from pyrad.image import write_picture
    (out / name).mkdir(parents=True, exist_ok=True)
    scene = pyrad.load_scene([HERE / "yard.rad"])
    visible = sun_seen(out / "yard.oct", positions)
    u, v = angmap_uv(sun_disc_directions())
    solid_angle = angmap_pixels(size)[1]
    pictures = [f"{name}/probe_{k:03d}.hdr" for k in range(len(positions))]
    for k, position in enumerate(positions):
        rgb = angular_probe(scene, position, size)
        add_sun(rgb, u, v, visible[k], solid_angle)
        write_picture(out / pictures[k], rgb)
    return write_sequence(out / f"{name}.seq", positions, pictures, [
        f"{name} path: {len(positions)} angular-map probes of {size}x{size} (angmap.cal)",
        f"pyrad rpict {PROBE_VIEW.format(x=0, y=0, z=0)} (-vp: each position) -x {size} "
        f"-y {size} -ps 1 -ab 0 -av {AMBIENT_VALUE:g} {AMBIENT_VALUE:g} {AMBIENT_VALUE:g} "
        "-dv- -dj 1 yard.oct | pflip -c -h,",
        "then the sun put back where it is seen (make_dataset.py add_sun)"])


def mirror_ball(position) -> str:
    x, y, z = position
    return (f"void metal chrome 0 0 5 1 1 1 1 0\n"
            f"chrome sphere capture_ball 0 0 4 {x:.6f} {y:.6f} {z:.6f} {BALL_RADIUS}\n")


def mirror_view(position) -> str:
    eye = np.asarray(position) + BALL_CAMERA * (BALL_RADIUS + 0.5)
    d = -BALL_CAMERA
    return (f"-vtl -vp {eye[0]:.6f} {eye[1]:.6f} {eye[2]:.6f} -vd {d[0]:g} {d[1]:g} {d[2]:g} "
            f"-vu {BALL_UP[0]:g} {BALL_UP[1]:g} {BALL_UP[2]:g} "
            f"-vh {2 * BALL_RADIUS:g} -vv {2 * BALL_RADIUS:g}")


def mirror_probe(out: Path, position, size: int) -> np.ndarray:
    """The mirror-ball capture at position (H, W, 3) without the sun (-dv-)."""
    import pyrad
    ball = out / "capture_ball.rad"
    ball.write_text(mirror_ball(position))
    scene = pyrad.load_scene([HERE / "yard.rad", ball])
    rgb, _ = render(scene, mirror_view(position), x=size, y=size, ps=1, ab=0,
                    av=(AMBIENT_VALUE,) * 3, dv=False, dj=1, u=False)
    return np.ascontiguousarray(rgb)


def make_mirror_probes(out: Path, positions: np.ndarray, size: int) -> Path:
    from pyrad.image import write_picture
    (out / "mirror").mkdir(parents=True, exist_ok=True)
    u, v, normal = mirrorball_uv(sun_disc_directions())
    visible = sun_seen(out / "yard.oct", positions, normal)
    pictures = [f"mirror/ball_{k:03d}.hdr" for k in range(len(positions))]
    for k, position in enumerate(positions):
        rgb = mirror_probe(out, position, size)
        add_sun(rgb, u, v, visible[k], 16.0 / (size * size))
        write_picture(out / pictures[k], rgb)
    a = BALL_CAMERA
    return write_sequence(out / "mirror.seq", positions, pictures, [
        f"mirror-ball captures at the straight path's positions, {size}x{size} "
        "(mirrorball.cal)",
        f"pyrad rpict {mirror_view((0, 0, 0))} (-vp: each position + {BALL_RADIUS + 0.5:g} a) "
        f"-x {size} -y {size} -ps 1 -ab 0 -av {AMBIENT_VALUE:g} {AMBIENT_VALUE:g} "
        f"{AMBIENT_VALUE:g} -dv- -dj 1,",
        "of yard.rad and one chrome ball of the radius below; then the sun put back"],
        keywords=[f"radius {BALL_RADIUS:g}", f"camera {a[0]:g} {a[1]:g} {a[2]:g}"])


# ---------------------------------------------------------------------------------------------
# the pictures: reference, probe-lit variants, object mask
PROBESEQ_LIGHT = """void probeseq probe_light
7 red green blue {sequence} {cal} u v
0
1 {method}
"""
COLORPICT_LIGHT = """void colorpict probe_light
7 red green blue {picture} {cal} u v
0
0
"""
ENVIRONMENT = """probe_light glow probe_glow 0 0 4 1 1 1 0
probe_glow source probe_env 0 0 4 0 0 1 360
"""
MIRRORBALL_CAL = str(HERE / "mirrorball.cal")


@dataclass(frozen=True)
class Variant:
    """Virtual objects lit by probes: a sequence and a probeseq method, or one probe, or
    (method "mksource") the sequence's projection with its sun pulled out by pyrad mksource."""
    name: str
    path: str                 # straight, bent, mirror
    method: str               # single, nearest, projection, reprojection, mksource

    def light(self, out: Path, probes: int) -> str:
        cal = MIRRORBALL_CAL if self.path == "mirror" else "angmap.cal"
        if self.method == "single":
            stem = "mirror/ball" if self.path == "mirror" else f"{self.path}/probe"
            picture = out / f"{stem}_{probes // 2:03d}.hdr"
            return COLORPICT_LIGHT.format(picture=picture, cal=cal)
        if self.method == "mksource":
            return mksource_light(out, self.path)
        method = ("nearest", "projection", "reprojection").index(self.method)
        return PROBESEQ_LIGHT.format(sequence=out / f"{self.path}.seq", cal=cal, method=method)

    def scene_text(self, out: Path, probes: int) -> str:
        """The light of the lit render: the probes on a glow on a 360-degree source."""
        light = self.light(out, probes)
        return light if self.method == "mksource" else light + ENVIRONMENT


def mksource_light(out: Path, path: str) -> str:
    """pyrad mksource on the projection light of a path's sequence: the sun seen along the
    path becomes a distant source whose strength at a point is looked up along the path in
    its own direction (a probesource pattern), and the rest of each probe is the residual
    sequence <path>_mksource_residual.seq (its pictures and strength file in the folder of
    that name) on the same probeseq/glow/source. Its defaults: -t the top 2% of the probes'
    envelope (here the sky), -a 15."""
    given = out / f"{path}_mksource_input.rad"
    given.write_text(PROBESEQ_LIGHT.format(sequence=out / f"{path}.seq", cal="angmap.cal",
                                           method=1) + ENVIRONMENT)
    residual = out / f"{path}_mksource_residual.seq"
    return pyrad_command(["mksource", "-o", str(residual), str(given)]).decode()


VARIANTS = [Variant(f"{path}_{method}", path, method)
            for path, methods in (("straight", ("single", "nearest", "projection", "mksource")),
                                  ("bent", ("single", "nearest", "projection", "mksource")),
                                  ("mirror", ("single", "projection", "reprojection")))
            for method in methods]


def lit_scene(out: Path, variant: Variant, probes: int):
    import pyrad
    light = out / f"{variant.name}_light.rad"
    light.write_text(variant.scene_text(out, probes))
    return pyrad.load_scene([light, HERE / "objects.rad"])


def render_picture(scene, settings: Settings, **extra) -> tuple[np.ndarray, object]:
    options = {**settings.render_options, **extra}
    return render(scene, f"-vf {HERE / 'camera.vp'}", **options)


def reference_picture(out: Path, settings: Settings):
    import pyrad
    scene = pyrad.load_scene([HERE / "yard.rad", HERE / "objects.rad"])
    excluded = out / "excluded.txt"            # -aE: the real surfaces' modifiers
    excluded.write_text("\n".join(EXCLUDED) + "\n")
    return render_picture(scene, settings, aE=str(excluded))


def object_mask(out: Path, settings: Settings) -> np.ndarray:
    """(128, 128) bool: the reduced picture's pixels that are wholly object."""
    import pyrad
    mask = out / "mask.rad"
    mask.write_text(f"void glow mask_white 0 0 4 1 1 1 0\n"
                    f"!xform -m mask_white {HERE / 'objects.rad'}\n")
    rgb, header = render(pyrad.load_scene([mask]), f"-vf {HERE / 'camera.vp'}",
                         x=settings.size, y=settings.size, ps=1, ab=0)
    return reduce(rgb, header)[..., 1] > 0.999


# ---------------------------------------------------------------------------------------------
# the measure
REL_MIN = 0.007


def reduce(rgb: np.ndarray, header) -> np.ndarray:
    """pfilt -1 -r 1 -x 128 -y 128 -pa 1, the reduction before radcompare's measure (p=1:
    pfilt reads -pa as -p, and pyrad's filter_picture warns of it)."""
    import pyrad
    return pyrad.filter_picture(rgb, header, passes=1, r=1, x=128, y=128, p=1)[0]


def relative_differences(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """radcompare's relative differences (H, W, 2) of two reduced pictures: the grey value
    and the reference pixel's largest channel, |a-b| / max((|a|+|b|)/2, REL_MIN)
    (tests/picture_compare.py holds the commented original)."""
    ref, tst = reference.astype(np.float64), test.astype(np.float64)
    channel = np.where(ref[..., 1] > ref[..., 0], 1, 0)
    channel = np.where(ref[..., 2] > np.take_along_axis(ref, channel[..., None], 2)[..., 0],
                       2, channel)[..., None]
    a = np.stack([ref.mean(axis=2), np.take_along_axis(ref, channel, 2)[..., 0]], -1)
    b = np.stack([tst.mean(axis=2), np.take_along_axis(tst, channel, 2)[..., 0]], -1)
    return np.abs(a - b) / np.maximum(0.5 * (np.abs(a) + np.abs(b)), REL_MIN)


def object_rms(reference: np.ndarray, test: np.ndarray, mask: np.ndarray) -> float:
    """RMS of the relative differences over the masked pixels (two values each)."""
    diff = relative_differences(reference, test)[mask]
    return float(math.sqrt(np.mean(diff * diff)))


# ---------------------------------------------------------------------------------------------
# checks of the probes
def rtrace_irradiance(octree: Path, points: np.ndarray, normals: np.ndarray, settings: Settings,
                      repeats: int = 128) -> np.ndarray:
    """pyrad rtrace -I+ at each point (RGB), the scene's own irradiance at the probes' -ab
    and -av (-ab 1 over -ab 0 probes), each ray repeated and averaged: each repeat draws one
    jittered shadow ray to the sun (half-hidden behind a slat: visible or not) and 256
    hemisphere samples, so 128 of them make 32768 ambient samples and the sun's visible
    fraction to within 0.5/sqrt(128) = 4 % of its full contribution."""
    rays = np.repeat(np.hstack([points, normals]), repeats, axis=0)
    out = rtrace(octree, ["-fdd", "-ov", "-I+", "-ab", "1", "-aa", "0", "-ad", "256",
                          "-as", "0", "-av", *[f"{AMBIENT_VALUE:g}"] * 3, "-dj", "1", "-u-"],
                 np.ascontiguousarray(rays, np.float64).tobytes())
    values = np.frombuffer(out, np.float64).reshape(len(points), repeats, 3)
    return values.mean(axis=1)


def check_irradiance(out: Path, settings: Settings, positions: np.ndarray) -> list[str]:
    """Each checked probe's irradiance (up, toward the fence, toward the sun) against the
    scene's, for the probe as made and for the same probe with the sun left to chance
    (-dv+, one ray a pixel): the first trap."""
    import pyrad
    from pyrad.image import read_picture
    scene = pyrad.load_scene([HERE / "yard.rad"])
    normals = np.array([[0, 0, 1.0], [0, -1.0, 0], SUN_DIRECTION])
    picks = sorted({0, lit_probe_index(out, positions), len(positions) // 4,
                    len(positions) // 2, len(positions) - 1})
    points = np.repeat(positions[picks], len(normals), axis=0)
    truth = rtrace_irradiance(out / "yard.oct", points, np.tile(normals, (len(picks), 1)),
                              settings).reshape(len(picks), len(normals), 3)
    lines = ["probe irradiance (green channel) against pyrad rtrace -I+ -ab 1 -aa 0 -ad 256 x 128:",
             "probe  position             normal    rtrace   probe (err)   -dv+ probe (err)"
             "   mirror ball (err)"]
    for i, k in enumerate(picks):
        made = read_picture(out / f"straight/probe_{k:03d}.hdr")[0]
        ball = read_picture(out / f"mirror/ball_{k:03d}.hdr")[0]
        x, y, z = positions[k]
        chance, _ = render(scene, probe_view(positions[k]), x=settings.probe_size,
                           y=settings.probe_size, ps=1, ab=0, av=(AMBIENT_VALUE,) * 3, u=False)
        chance = chance[:, ::-1]
        for j, (label, normal) in enumerate(zip(("up", "fence", "sun"), normals)):
            want = truth[i, j, 1]
            got, lucky = irradiance(made, normal)[1], irradiance(chance, normal)[1]
            seen = irradiance(ball, normal, mirrorball_pixels)[1]
            lines.append(f"{k:5d}  ({x:5.2f} {y:5.2f} {z:4.2f})  {label:6s} {want:8.3f} "
                         f"{got:8.3f} ({got / want - 1:+6.1%})  {lucky:8.3f} "
                         f"({lucky / want - 1:+6.1%})  {seen:8.3f} ({seen / want - 1:+6.1%})")
    return lines


def check_orientation(out: Path, positions: np.ndarray) -> list[str]:
    """The second trap: pyrad's own colorpict, through angmap.cal and mirrorball.cal, must
    find the sun where the sun is and not in its mirror images. A probe that sees the sun is
    looked up (pyrad rtrace) in the sun's direction and in that direction mirrored in x and
    in y."""
    sun = SUN_DIRECTION
    directions = np.array([sun, sun * [-1, 1, 1], sun * [1, -1, 1]])
    lines = ["orientation: probe value (green) looked up through colorpict, sun radiance "
             f"{SUN_RADIANCE:g}:", "probe                  sun    x mirrored  y mirrored"]
    for stem, cal in (("straight/probe", "angmap.cal"), ("mirror/ball", MIRRORBALL_CAL)):
        k = lit_probe_index(out, positions)
        light = out / "orientation.rad"
        light.write_text(COLORPICT_LIGHT.format(picture=out / f"{stem}_{k:03d}.hdr", cal=cal)
                         + ENVIRONMENT)
        octree = oconv([light], out / "orientation.oct")
        rays = np.hstack([np.broadcast_to(positions[k], directions.shape), directions])
        values = np.frombuffer(rtrace(octree, ["-fdd", "-ov", "-ab", "0"],
                                      np.ascontiguousarray(rays).tobytes()),
                               np.float64).reshape(-1, 3)[:, 1]
        lines.append(f"{stem}_{k:03d}  " + "  ".join(f"{value:10.2f}" for value in values))
    return lines


def lit_probe_index(out: Path, positions: np.ndarray) -> int:
    """The first straight-path probe from which the whole sun is visible."""
    octree = out / "yard.oct"
    directions = sun_disc_directions(64)
    for k, position in enumerate(positions):
        if sun_visible(octree, np.broadcast_to(position, directions.shape), directions).all():
            return k
    raise RuntimeError("no probe of the straight path sees the whole sun")


# ---------------------------------------------------------------------------------------------
def make_probes(out: Path, settings: Settings) -> None:
    straight = straight_path(settings.probes)
    make_angular_probes(out, "straight", straight, settings.probe_size)
    make_angular_probes(out, "bent", bent_path(settings.probes), settings.probe_size)
    make_mirror_probes(out, straight, settings.probe_size)


def measure(out: Path, settings: Settings, variants=VARIANTS, log=print) -> dict:
    """Render the reference and each variant; {name: (rms, seconds)}."""
    from pyrad.image import write_picture
    started = time.perf_counter()
    rgb, header = reference_picture(out, settings)
    write_picture(out / "reference.hdr", rgb, header)
    log(f"reference: {time.perf_counter() - started:.1f} s")
    reference = reduce(rgb, header)
    mask = object_mask(out, settings)
    results = {}
    for variant in variants:
        started = time.perf_counter()
        rgb, header = render_picture(lit_scene(out, variant, settings.probes), settings)
        seconds = time.perf_counter() - started
        write_picture(out / f"{variant.name}.hdr", rgb, header)
        results[variant.name] = (object_rms(reference, reduce(rgb, header), mask), seconds)
        log(f"{variant.name}: rms {results[variant.name][0]:.4f} ({seconds:.1f} s)")
    return results


def error_table(results: dict, settings: Settings) -> list[str]:
    lines = [f"RMS relative error over object pixels ({settings.size}x{settings.size}, "
             f"-ad {settings.divisions}, {settings.probes} probes of {settings.probe_size}²):",
             "path       single   nearest  projection  reprojection  mksource"]
    for path in ("straight", "bent", "mirror"):
        cells = []
        for method in ("single", "nearest", "projection", "reprojection", "mksource"):
            value = results.get(f"{path}_{method}")
            cells.append(f"{value[0]:8.4f}" if value else f"{'-':>8s}")
        lines.append(f"{path:9s} {cells[0]}  {cells[1]}  {cells[2]:>10s}  {cells[3]:>12s}  "
                     f"{cells[4]:>8s}")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "out")
    parser.add_argument("--quick", action="store_true",
                        help=f"small and noisy: {QUICK}")
    parser.add_argument("--skip-probes", action="store_true",
                        help="reuse the probes already in --out")
    parser.add_argument("--skip-checks", action="store_true",
                        help="no orientation and irradiance checks")
    args = parser.parse_args(argv)
    settings = QUICK if args.quick else FULL
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    oconv([HERE / "yard.rad"], out / "yard.oct")
    if not args.skip_probes:
        make_probes(out, settings)
        print(f"probes: {time.perf_counter() - started:.1f} s")
    if not args.skip_checks:
        checks = check_orientation(out, straight_path(settings.probes)) + [""] + \
            check_irradiance(out, settings, straight_path(settings.probes))
        (out / "checks.txt").write_text("\n".join(checks) + "\n")
        print("\n".join(checks))
    table = error_table(measure(out, settings), settings)
    (out / "errors.txt").write_text("\n".join(table) + "\n")
    print("\n".join(table))
    print(f"total {time.perf_counter() - started:.1f} s; pictures in {out}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    raise SystemExit(main())
