"""Spheres and bubbles, intersected exactly (no tessellation).

``mod sphere id 0 0 4 xc yc zc r`` (doc/ray.html).  A bubble is a sphere whose surface normal
points inward.  Like Radiance (src/rt/sphere.c), a negative radius turns a sphere into a bubble
and vice versa (with a warning), and a radius within FTINY of zero is an error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.geometry.quadratic import FTINY, dot3, half_quadratic_roots, norm3


@dataclass(frozen=True)
class Spheres:
    """A table of spheres: one row per sphere or bubble."""

    center: np.ndarray   # (N, 3) float64
    radius: np.ndarray   # (N,) float64, > 0
    inward: np.ndarray   # (N,) bool: True for a bubble (normal points to the center)
    surface: np.ndarray  # (N,) int32: caller's surface (primitive) index for each row

    @classmethod
    def empty(cls) -> "Spheres":
        return cls(np.zeros((0, 3)), np.zeros(0), np.zeros(0, bool), np.zeros(0, np.int32))

    @classmethod
    def from_arrays(cls, center, radius, inward, surface) -> "Spheres":
        return cls(np.asarray(center, np.float64).reshape(-1, 3),
                   np.asarray(radius, np.float64).reshape(-1),
                   np.asarray(inward, bool).reshape(-1),
                   np.asarray(surface, np.int32).reshape(-1))

    @classmethod
    def from_primitives(cls, prims, surfaces) -> "Spheres":
        """Rows for ``sphere``/``bubble`` primitives; ``surfaces`` gives each one's index."""
        rows = [sphere_arguments(p) for p in prims]
        if not rows:
            return cls.empty()
        center = [r[0] for r in rows]
        return cls.from_arrays(center, [r[1] for r in rows], [r[2] for r in rows], surfaces)

    def __len__(self) -> int:
        return len(self.radius)

    def kernel_rows(self):
        """One float64 row per primitive for the numba kernels (quadric_numba's layout)."""
        return np.column_stack([self.center, self.radius])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        r = self.radius[:, None]
        return self.center - r, self.center + r

    def intersect(self, rows, origins, dirs, tmin, tmax) -> np.ndarray:
        """Nearest t in (tmin, tmax] of ray i with sphere rows[i]; inf where it misses.

        Solved around the point of closest approach (Haines et al., "Precision improvements
        for ray/sphere intersection"): the discriminant r^2 - |q|^2 is formed as
        (r - |q|)(r + |q|) from the closest-approach vector q, so a distant origin does not
        cancel away the digits of a small sphere.
        """
        oc = origins - self.center[rows]
        r = self.radius[rows]
        a = dot3(dirs, dirs)
        h = dot3(dirs, oc)
        c = dot3(oc, oc) - r * r
        q = oc - (h / a)[:, None] * dirs
        qlen = np.sqrt(dot3(q, q))
        disc = a * (r - qlen) * (r + qlen)
        near, far, real = half_quadratic_roots(a, h, c, discriminant=disc)
        return first_root_in_range(near, far, real, tmin, tmax)

    def normals(self, rows, points) -> np.ndarray:
        """Unit surface normal at points on sphere rows (outward; inward for bubbles)."""
        n = (points - self.center[rows]) / self.radius[rows][:, None]
        n /= norm3(n)[:, None]
        return np.where(self.inward[rows][:, None], -n, n)


def first_root_in_range(near, far, real, tmin, tmax) -> np.ndarray:
    """The smaller root in (tmin, tmax], else the larger one, else inf."""
    with np.errstate(invalid="ignore"):
        near_ok = real & (near > tmin) & (near <= tmax)
        far_ok = real & (far > tmin) & (far <= tmax)
    return np.where(near_ok, near, np.where(far_ok, far, np.inf))


def sphere_arguments(prim) -> tuple[tuple[float, float, float], float, bool]:
    """(center, radius, inward) of a sphere or bubble primitive, checked like Radiance."""
    if prim.type not in ("sphere", "bubble"):
        raise SceneError(f"{prim.type} {prim.name}: not a sphere or bubble", prim.file, prim.line)
    if prim.strings or prim.ints or len(prim.reals) != 4:
        raise SceneError(f"{prim.type} {prim.name}: bad # arguments (need 0 0 4)",
                         prim.file, prim.line)
    x, y, z, r = (float(v) for v in prim.reals)
    inward = prim.type == "bubble"
    if r < -FTINY:
        warn(f"{prim.type} {prim.name}: negative radius")
        r, inward = -r, not inward
    elif r <= FTINY:
        raise SceneError(f"{prim.type} {prim.name}: zero radius", prim.file, prim.line)
    return (x, y, z), r, inward
