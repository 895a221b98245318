"""Light-probe mappings: world directions <-> picture coordinates, vectorized over numpy arrays.

Picture coordinates are colorpict's (pyrad/patterns/picture.py): u to the right and v up, the
picture's shorter side spanning 0..1, so a square probe has u, v in 0..1 and a 2:1
latitude-longitude picture u in 0..2, v in 0..1. Directions are unit vectors in the world of
Debevec's tutorial and cal/angmap.cal: y up, the probe's centre at +z.

ball      an orthographic picture of a mirror sphere filling the picture's inscribed circle,
          taken from +z (camera looking along -z, up +y). A point of the picture at (s, t) =
          (2u-1, 2v-1) is the sphere's normal n = (s, t, sqrt(1-s^2-t^2)); it reflects the view
          ray (0, 0, -1) into d = (2 n_z s, 2 n_z t, 2 n_z^2 - 1), so the angle from +z is
          theta = 2 asin(r), r = |(s, t)|: +z at the centre, the horizon (theta 90 degrees)
          at r = 0.707 (+x at (u, v) = (0.854, 0.5), +y at (0.5, 0.854)), -z all around the
          rim. Khoury 2009, appendix A (A.5, A.6, whose printed form is garbled: A.6 is
          r = sin(theta/2) in these (s, t) units, or 0.5 sin(theta/2) in u, v units; A.3's
          "cot" is atan2(y, x)).
angular   Debevec's angular map, what angmap.cal reads: the same layout, but the distance from
          the centre is proportional to the angle, r = theta/pi (u = 0.5 + Dx*acos(Dz)/(2 pi d),
          d = |(Dx, Dy)|: angmap.cal's formula). +z at the centre (0.5, 0.5), +x at
          (0.75, 0.5), +y at (0.5, 0.75), -x at (0.25, 0.5), -y at (0.5, 0.25), -z on the rim.
latlong   latitude-longitude (equirectangular), 2:1, what cal/latlong.cal reads: v = 0.5 + the
          elevation above the horizon (y = 0) over pi, u = 1 + the azimuth from -z towards +x
          over pi. -z (forward, the way the ball's photographer looked) at the centre (1, 0.5),
          +x at (1.5, 0.5), -x at (0.5, 0.5), +z on the left and right edges, +y along the top
          row, -y along the bottom. Seen from inside, as a panorama is: +x is to the right of
          -z with +y up, so the picture is not mirrored.

In ball and angular pictures, +x is on the right as on a mirror ball seen from outside; a
direction's azimuth around the z axis is the same in both, only the radius differs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from pyrad.errors import UsageError

RIM_TOLERANCE = 1e-12           # (cos a, sin a) on the rim is a rounding error outside it
Directions = np.ndarray          # (..., 3) unit vectors
Coordinates = tuple[np.ndarray, np.ndarray]


def _stack(x, y, z) -> Directions:
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def _centred(u, v) -> Coordinates:
    """(s, t) in -1..1 from the centre of a square picture's (u, v)."""
    return 2.0 * np.asarray(u, np.float64) - 1.0, 2.0 * np.asarray(v, np.float64) - 1.0


def _polar(directions: Directions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta from +z and the unit vector (cos phi, sin phi) of the azimuth about z.

    atan2 of the two components rather than acos(z): exact near both poles, where acos loses
    half the digits. Along the z axis the azimuth is arbitrary; +x is taken.
    """
    d = np.asarray(directions, np.float64)
    across = np.hypot(d[..., 0], d[..., 1])
    theta = np.arctan2(across, d[..., 2])
    safe = np.where(across > 0, across, 1.0)
    cos_phi = np.where(across > 0, d[..., 0] / safe, 1.0)
    sin_phi = np.where(across > 0, d[..., 1] / safe, 0.0)
    return theta, cos_phi, sin_phi


# --- mirror ball ------------------------------------------------------------------------------
def ball_to_direction(u, v) -> tuple[Directions, np.ndarray]:
    """Directions seen at (u, v) of a mirror-ball picture, and where (u, v) is on the ball."""
    s, t = _centred(u, v)
    r2 = s * s + t * t
    nz = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    return _stack(2.0 * nz * s, 2.0 * nz * t, 2.0 * nz * nz - 1.0), r2 <= 1.0 + RIM_TOLERANCE


def direction_to_ball(directions: Directions) -> Coordinates:
    """(u, v) of a mirror-ball picture where ``directions`` are seen (r = sin(theta/2))."""
    theta, cos_phi, sin_phi = _polar(directions)
    r = np.sin(0.5 * theta)
    return 0.5 + 0.5 * r * cos_phi, 0.5 + 0.5 * r * sin_phi


# --- angular map ------------------------------------------------------------------------------
def angular_to_direction(u, v) -> tuple[Directions, np.ndarray]:
    """Directions at (u, v) of an angular map, and where (u, v) is inside its circle."""
    s, t = _centred(u, v)
    r = np.hypot(s, t)
    theta = np.pi * r
    along = np.pi * np.sinc(r)          # sin(theta)/r, 1/r's singularity cancelled at r = 0
    return _stack(along * s, along * t, np.cos(theta)), r <= 1.0 + RIM_TOLERANCE


def direction_to_angular(directions: Directions) -> Coordinates:
    """(u, v) of an angular map for ``directions``: angmap.cal's u, v (r = theta/pi)."""
    theta, cos_phi, sin_phi = _polar(directions)
    r = theta / np.pi
    return 0.5 + 0.5 * r * cos_phi, 0.5 + 0.5 * r * sin_phi


# --- latitude-longitude -----------------------------------------------------------------------
def latlong_to_direction(u, v) -> tuple[Directions, np.ndarray]:
    """Directions at (u, v) of a 2:1 latitude-longitude picture (u in 0..2, v in 0..1)."""
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    azimuth = np.pi * (u - 1.0)
    elevation = np.pi * (v - 0.5)
    across = np.cos(elevation)
    directions = _stack(across * np.sin(azimuth), np.sin(elevation), -across * np.cos(azimuth))
    inside = (u >= 0.0) & (u <= 2.0) & (v >= 0.0) & (v <= 1.0)
    return directions, inside


def direction_to_latlong(directions: Directions) -> Coordinates:
    """(u, v) of a latitude-longitude picture for ``directions``: cal/latlong.cal's u, v."""
    d = np.asarray(directions, np.float64)
    azimuth = np.arctan2(d[..., 0], -d[..., 2])
    elevation = np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2]))
    return 1.0 + azimuth / np.pi, 0.5 + elevation / np.pi


@dataclass(frozen=True)
class Mapping:
    """One probe layout: its name, picture shape and the two directions of its mapping."""

    name: str
    aspect: int                 # picture width / height
    wraps: bool                 # the left and right edges meet (latitude-longitude)
    to_direction: Callable[..., tuple[Directions, np.ndarray]]
    from_direction: Callable[[Directions], Coordinates]
    summary: str


MAPPINGS: dict[str, Mapping] = {
    "ball": Mapping("ball", 1, False, ball_to_direction, direction_to_ball,
                    "mirror sphere seen orthographically from +z, filling the inscribed circle"),
    "angular": Mapping("angular", 1, False, angular_to_direction, direction_to_angular,
                       "Debevec's angular map (cal/angmap.cal): radius proportional to angle"),
    "latlong": Mapping("latlong", 2, True, latlong_to_direction, direction_to_latlong,
                       "latitude-longitude, 2:1 (cal/latlong.cal): -z at the centre, +y up"),
}


def mapping(name: str) -> Mapping:
    """The mapping called ``name``; a UsageError listing the names otherwise."""
    try:
        return MAPPINGS[name]
    except KeyError:
        raise UsageError(f"unknown probe mapping '{name}' "
                         f"(one of {', '.join(MAPPINGS)})") from None


def capture_frame(view_direction, view_up) -> np.ndarray:
    """The rotation from world directions to a probe's own, for a probe captured by a camera
    looking along ``view_direction`` with ``view_up`` up (rpict's -vd and -vu).

    Rows are the probe's axes in world coordinates: the probe's +z (the ball's centre) is
    -view_direction, its +y the up vector made perpendicular to it, its +x = y cross z (the
    camera's right). The default capture (-vd 0 0 -1 -vu 0 1 0) is the identity.
    """
    forward = np.asarray(view_direction, np.float64)
    up = np.asarray(view_up, np.float64)
    length = np.linalg.norm(forward)
    if not np.isfinite(length) or length == 0:
        raise UsageError("the view direction (-vd) must not be zero")
    z = -forward / length
    y = up - np.dot(up, z) * z
    if np.linalg.norm(y) <= 1e-6 * max(np.linalg.norm(up), 1e-300):
        raise UsageError("the view up vector (-vu) must not be parallel to the view direction")
    y /= np.linalg.norm(y)
    return np.stack([np.cross(y, z), y, z])
