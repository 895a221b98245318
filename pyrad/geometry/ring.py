"""Rings (flat annuli), intersected exactly.

``mod ring id 0 0 8 xc yc zc xn yn zn r0 r1`` (doc/ray.html): a disc (r0 = 0) or annulus in the
plane through the center perpendicular to the normal; the surface normal is the given direction
(normalized).  As in Radiance's getcone, the radii may come in either order, must not be
negative, and must differ by more than FTINY; a bad ring is dropped with a warning, as oconv does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.geometry.quadratic import FTINY, dot3


@dataclass(frozen=True)
class Rings:
    center: np.ndarray   # (N, 3) float64
    normal: np.ndarray   # (N, 3) float64, unit
    r0: np.ndarray       # (N,) inner radius, >= 0
    r1: np.ndarray       # (N,) outer radius, > r0
    surface: np.ndarray  # (N,) int32

    @classmethod
    def empty(cls) -> "Rings":
        z = np.zeros(0)
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), z, z, np.zeros(0, np.int32))

    @classmethod
    def from_arrays(cls, center, normal, r0, r1, surface) -> "Rings":
        normal = np.asarray(normal, np.float64).reshape(-1, 3)
        r0 = np.asarray(r0, np.float64).reshape(-1)
        r1 = np.asarray(r1, np.float64).reshape(-1)
        return cls(np.asarray(center, np.float64).reshape(-1, 3),
                   normal / np.linalg.norm(normal, axis=1)[:, None],
                   np.minimum(r0, r1), np.maximum(r0, r1),
                   np.asarray(surface, np.int32).reshape(-1))

    @classmethod
    def from_primitives(cls, prims, surfaces) -> "Rings":
        rows = [(ring_arguments(p), s) for p, s in zip(prims, surfaces)]
        rows = [(a, s) for a, s in rows if a is not None]
        if not rows:
            return cls.empty()
        return cls.from_arrays(*[[a[k] for a, _ in rows] for k in range(4)], [s for _, s in rows])

    def __len__(self) -> int:
        return len(self.r0)

    def kernel_rows(self):
        """One float64 row per primitive for the numba kernels (quadric_numba's layout)."""
        return np.column_stack([self.center, self.normal, self.r0, self.r1])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        reach = np.sqrt(np.clip(1.0 - self.normal ** 2, 0.0, 1.0)) * self.r1[:, None]
        return self.center - reach, self.center + reach

    def intersect(self, rows, origins, dirs, tmin, tmax) -> np.ndarray:
        """t in (tmin, tmax] where ray i crosses ring rows[i]'s plane inside the annulus.

        A ray within FTINY of parallel to the plane misses (Radiance's test on the normal
        component of the unit direction)."""
        n = self.normal[rows]
        dn = dot3(dirs, n)
        w = self.center[rows] - origins
        with np.errstate(invalid="ignore", divide="ignore"):
            t = dot3(w, n) / dn
            offset = origins + t[:, None] * dirs - self.center[rows]
            rr = dot3(offset, offset)
            ok = ((np.abs(dn) > FTINY) & (t > tmin) & (t <= tmax)
                  & (rr >= self.r0[rows] ** 2) & (rr <= self.r1[rows] ** 2))
        return np.where(ok, t, np.inf)

    def normals(self, rows, points) -> np.ndarray:
        return self.normal[rows].copy()


def ring_arguments(prim):
    """(center, normal, r0, r1) of a ring primitive, or None where Radiance drops it."""
    if prim.type != "ring":
        raise SceneError(f"{prim.type} {prim.name}: not a ring", prim.file, prim.line)
    if prim.strings or prim.ints or len(prim.reals) != 8:
        raise SceneError(f"ring {prim.name}: bad # arguments (need 0 0 8)", prim.file, prim.line)
    vals = [float(v) for v in prim.reals]
    r0, r1 = vals[6], vals[7]
    if min(r0, r1) < -FTINY or abs(r1 - r0) <= FTINY:
        warn(f"{prim.where()}: ring {prim.name}: illegal radii; dropped")
        return None
    normal = vals[3:6]
    if np.linalg.norm(normal) == 0.0:
        warn(f"{prim.where()}: ring {prim.name}: unknown orientation; dropped")
        return None
    r0, r1 = (0.0 if abs(r) <= FTINY else r for r in (r0, r1))
    return tuple(vals[0:3]), tuple(normal), r0, r1
