"""What each kind of surface is as a light source: Radiance's setsource() per type (srcsupp.c).

A source record (``SourceShape``) carries what the sampler needs, with Radiance's meaning:
  sloc   centre (local source) or unit direction (distant source)
  ss     three size vectors U, V, W: a sample position is sloc + u*U + v*V + w*W with
         u, v, w in [-1, 1]; for flat sources W is the unit normal (Radiance's snorm)
  ss2    area (flat sources: the polygon's area, discs pi r^2), pi r^2 for spheres, the
         solid angle for distant sources
  srad   largest radius (glow proximity and subdivision tests)
The size vectors are Radiance's, including its approximations: a quadrilateral uses half its
first and last edges (exact for parallelograms only); any other polygon, a disc or a distant
source gets a square of the same area around sloc (setflatss), so parts of it may lie outside
the surface (samples there miss the source, as in Radiance); a sphere is sampled in a cube of
half-side 0.7236 r.

``aim`` intersects rays with their own source only (Radiance's srcvalue calls the object's
intersection routine directly): that is where a sample's potential contribution is shaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pyrad.errors import SceneError

FTINY = 1e-6
# Radiance's source flags (source.h)
DISTANT, SKIP, PROX, SPOT, FLAT, CIRCULAR, CYLINDER = 0o1, 0o2, 0o4, 0o10, 0o40, 0o100, 0o200
SPHERE_CUBE = 0.7236        # sphere samples: cube of this half-side times the radius
CYLINDER_SPREAD = 0.8559    # cylinder samples: across the axis, this times the radius


@dataclass
class SourceShape:
    kind: str                       # "sphere", "polygon", "ring", "source", "cylinder"
    sloc: np.ndarray
    ss: np.ndarray                  # (3,3): rows U, V, W
    ss2: float
    srad: float
    flags: int
    geometry: dict = field(default_factory=dict)   # what ``aim`` needs, per kind

    @property
    def snorm(self) -> np.ndarray:
        return self.ss[2]


def perpendicular(v: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
    """A unit vector perpendicular to unit ``v``: Radiance's getperpendicular().

    Without randomizing (rtrace/rpict -u-) it crosses the last axis along which ``v`` is
    short (|v_i| < 0.6) with ``v``; with -u+ Radiance randomizes the helper vector and the
    axis order, and so does pyrad (with its own random numbers)."""
    order = [0, 1, 2]
    helper = np.zeros(3)
    if rng is not None:
        helper = 0.5 - rng.random(3)
        order = list(rng.permutation(3))
    for i in (2, 1, 0):
        if -0.6 < v[order[i]] < 0.6:
            break
    helper[order[i]] = 1.0
    p = np.cross(helper, v)
    return p / np.linalg.norm(p)


def flat_size_vectors(normal: np.ndarray, ss2: float, rng) -> np.ndarray:
    """U, V, W for a flat source of area ss2 given no better shape: Radiance's setflatss()."""
    u = perpendicular(normal, rng) * (0.5 * math.sqrt(ss2))
    v = np.cross(normal, u)
    return np.array([u, v, normal])


# ----- setsource per surface type -----------------------------------------------------------

def polygon_source(vertices: np.ndarray, where, rng) -> SourceShape:
    """fsetsrc: a polygon (its vertex list, closing repeat already dropped)."""
    verts = np.asarray(vertices, np.float64)
    nv = len(verts)
    rel = verts - verts[0]
    area_vector = np.cross(rel[1:-1], rel[2:]).sum(axis=0)      # face.c's fan sum
    length = float(np.linalg.norm(area_vector))
    if length == 0.0:
        raise SceneError(f"{where[0]}: zero source area", *where[1:])
    normal = area_vector / length
    area = 0.5 * length
    sloc = verts.mean(axis=0)
    axis = int(np.argmax(np.abs(normal)))
    if not inside_polygon(sloc[None], verts[None], np.array([axis]))[0]:
        raise SceneError(f"{where[0]}: cannot hit source center", *where[1:])
    srad = float(np.sqrt(((verts - sloc) ** 2).sum(axis=1).max()))
    if nv == 4:             # Radiance takes any quadrilateral for a parallelogram
        ss = np.array([0.5 * (verts[1] - verts[0]), 0.5 * (verts[3] - verts[0]), normal])
    else:
        ss = flat_size_vectors(normal, area, rng)
    offset = float((verts @ normal).mean())
    return SourceShape("polygon", sloc, ss, area, srad, FLAT,
                       {"vertices": verts, "normal": normal, "offset": offset, "axis": axis})


def sphere_source(center, radius: float, where) -> SourceShape:
    """sphsetsrc: sampled in a cube of half-side 0.7236 r; never subdivided."""
    if radius <= FTINY:
        raise SceneError(f"{where[0]}: illegal source radius", *where[1:])
    ss = np.eye(3) * (SPHERE_CUBE * radius)
    return SourceShape("sphere", np.asarray(center, np.float64), ss, math.pi * radius ** 2,
                       float(radius), CIRCULAR,
                       {"center": np.asarray(center, np.float64), "radius": float(radius)})


def ring_source(center, normal, r0: float, r1: float, where, rng) -> SourceShape:
    """rsetsrc: a disc; an annulus is refused (its centre cannot be hit)."""
    if r1 <= FTINY:
        raise SceneError(f"{where[0]}: illegal source radius", *where[1:])
    if r0 > 0.0:
        raise SceneError(f"{where[0]}: cannot hit source center", *where[1:])
    normal = np.asarray(normal, np.float64)
    ss2 = math.pi * r1 * r1
    center = np.asarray(center, np.float64)
    return SourceShape("ring", center, flat_size_vectors(normal, ss2, rng), ss2, float(r1),
                       FLAT | CIRCULAR,
                       {"center": center, "normal": normal, "offset": float(normal @ center),
                        "r0": float(r0), "r1": float(r1)})


def distant_source(direction, angle_degrees: float, where, rng) -> SourceShape:
    """ssetsrc: a direction and a cone of solid angle 2 pi (1 - cos(angle/2))."""
    d = np.asarray(direction, np.float64)
    if np.linalg.norm(d) == 0.0:
        raise SceneError(f"{where[0]}: zero direction", *where[1:])
    d = d / np.linalg.norm(d)
    theta = math.radians(angle_degrees) / 2
    if theta <= FTINY:
        raise SceneError(f"{where[0]}: zero size", *where[1:])
    ss2 = 2 * math.pi * (1 - math.cos(theta))
    ss = flat_size_vectors(d, ss2, rng)
    ss[2] = 0.0                                   # Radiance: "hey, whatever works"
    return SourceShape("source", d, ss, ss2, math.sqrt(ss2 / math.pi), DISTANT | CIRCULAR)


def cylinder_source(p0, p1, radius: float, where, rng, warn) -> SourceShape:
    """cylsetsrc: sampled along its axis (U) and across it (V, W)."""
    p0, p1 = np.asarray(p0, np.float64), np.asarray(p1, np.float64)
    if radius <= FTINY:
        raise SceneError(f"{where[0]}: illegal source radius", *where[1:])
    length = float(np.linalg.norm(p1 - p0))
    axis = (p1 - p0) / length
    if radius > 0.2 * length:
        warn(f"{where[0]}: source aspect too small")
    w = perpendicular(axis, rng) * (CYLINDER_SPREAD * radius)
    ss = np.array([0.5 * length * axis, np.cross(w, axis), w])
    return SourceShape("cylinder", 0.5 * (p0 + p1), ss, 2 * radius * length, 0.5 * length,
                       CYLINDER, {"p0": p0, "axis": axis, "length": length, "radius": radius})


# ----- aiming: intersect rays with their own source ----------------------------------------

def inside_polygon(points: np.ndarray, verts: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Radiance's inface(): crossing-number test in the plane dropping each polygon's largest
    normal axis. points (M,3), verts (M,V,3) (pad with repeats of the last vertex: a
    zero-length edge never counts), axis (M,). Points on an edge count as inside."""
    xi = (axis + 1) % 3
    yi = (xi + 1) % 3
    m = np.arange(len(points))
    x, y = points[m, xi], points[m, yi]
    vx, vy = verts[m, :, xi], verts[m, :, yi]          # (M, V) each
    crossings = np.zeros(len(points), np.int64)
    on_edge = np.zeros(len(points), bool)
    nv = verts.shape[1]
    for k in range(nv):
        x0, y0 = vx[:, k - 1], vy[:, k - 1]
        x1, y1 = vx[:, k], vy[:, k]
        straddle = (y0 > y) ^ (y1 > y)
        right = (x0 > x).astype(np.int64) + (x1 > x)
        prod_a = (y0 - y) * (x1 - x)
        prod_b = (x0 - x) * (y1 - y)
        both = straddle & (right == 2)
        one = straddle & (right == 1)
        crossings += both
        on_edge |= one & _freleq(prod_a, prod_b)
        crossings += one & ((y1 > y0) ^ (prod_a > prod_b))
        on_edge |= straddle & (right == 0) & _freleq(x0, x) & _freleq(x1, x)
        on_edge |= ~straddle & _freleq(y0, y) & _freleq(y1, y) & ((x0 > x) ^ (x1 > x))
    return on_edge | (crossings & 1).astype(bool)


def _freleq(a, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        return (np.abs(a - b) <= FTINY) | ((b != 0) & (np.abs(a / np.where(b != 0, b, 1) - 1)
                                                     <= FTINY))


def aim(shape: SourceShape, origins: np.ndarray, dirs: np.ndarray):
    """(hit, t, point, normal) of rays (M) against this one source's surface."""
    kind = shape.kind
    g = shape.geometry
    m = len(origins)
    if kind == "source":
        inside = 2 * math.pi * (1 - dirs @ shape.sloc) <= shape.ss2
        return inside, np.full(m, np.inf), origins + 1e10 * dirs, -dirs
    if kind == "sphere":
        return _aim_sphere(g["center"], g["radius"], origins, dirs)
    if kind == "cylinder":
        return _aim_cylinder(g, origins, dirs)
    normal = g["normal"]
    rdot = -(dirs @ normal)
    ok = np.abs(rdot) > FTINY
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ok, (origins @ normal - g["offset"]) / np.where(ok, rdot, 1), -1.0)
    ok &= t > FTINY
    point = origins + np.where(ok, t, 0.0)[:, None] * dirs
    if kind == "polygon":
        verts = np.broadcast_to(g["vertices"], (m, *g["vertices"].shape))
        ok &= inside_polygon(point, verts, np.full(m, g["axis"]))
    else:   # ring
        d2 = ((point - g["center"]) ** 2).sum(axis=1)
        ok &= (d2 >= g["r0"] ** 2) & (d2 <= g["r1"] ** 2)
    return ok, t, point, np.broadcast_to(normal, (m, 3)).copy()


def aim_distant(sloc: np.ndarray, ss2: np.ndarray, origins: np.ndarray, dirs: np.ndarray):
    """aim() for M rays each against its own distant source (direction sloc (M,3), solid
    angle ss2 (M,)): the same answers as aim() per source, in one pass."""
    cosines = np.einsum("ij,ij->i", dirs, sloc)
    inside = 2 * math.pi * (1 - cosines) <= ss2
    return inside, np.full(len(origins), np.inf), origins + 1e10 * dirs, -dirs


def _aim_sphere(center, radius, origins, dirs):
    oc = origins - center
    b = np.einsum("ij,ij->i", dirs, oc)
    disc = b * b - (np.einsum("ij,ij->i", oc, oc) - radius * radius)
    root = np.sqrt(np.maximum(disc, 0.0))
    near, far = -b - root, -b + root
    t = np.where(near > FTINY, near, far)
    ok = (disc >= 0) & (t > FTINY)
    point = origins + np.where(ok, t, 0.0)[:, None] * dirs
    return ok, t, point, (point - center) / radius


def _aim_cylinder(g, origins, dirs):
    axis, p0, radius, length = g["axis"], g["p0"], g["radius"], g["length"]
    rel = origins - p0
    d_perp = dirs - (dirs @ axis)[:, None] * axis
    o_perp = rel - (rel @ axis)[:, None] * axis
    a = np.einsum("ij,ij->i", d_perp, d_perp)
    b = np.einsum("ij,ij->i", d_perp, o_perp)
    c = np.einsum("ij,ij->i", o_perp, o_perp) - radius * radius
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        near = np.where(a > 0, (-b - root) / np.where(a > 0, a, 1), -1.0)
        far = np.where(a > 0, (-b + root) / np.where(a > 0, a, 1), -1.0)
    best = np.full(len(origins), np.inf)
    for t in (far, near):       # the nearer valid root wins
        h = (rel @ axis) + t * (dirs @ axis)
        valid = (disc >= 0) & (t > FTINY) & (h >= 0) & (h <= length)
        best = np.where(valid & (t < best), t, best)
    ok = np.isfinite(best)
    t = np.where(ok, best, 0.0)
    point = origins + t[:, None] * dirs
    rel_p = point - p0
    radial = rel_p - (rel_p @ axis)[:, None] * axis
    return ok, best, point, radial / radius
