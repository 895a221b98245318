"""Cones, cups, cylinders and tubes, intersected exactly (no tessellation).

``mod cone id 0 0 8 x0 y0 z0 x1 y1 z1 r0 r1``, ``mod cylinder id 0 0 7 x0 y0 z0 x1 y1 z1 r``
(doc/ray.html).  Cups and tubes are cones and cylinders whose normals point inward.  Argument
rules follow Radiance's getcone (src/common/cone.c): negative radii swap cone<->cup and
cylinder<->tube with a warning, a radius within FTINY of zero is exactly zero (a cone's apex),
equal cone radii make a cylinder, and a cone whose radii are both zero (or of opposite sign) or
whose axis has no length is dropped with a warning, as oconv drops it.

Every row is stored with its end of smaller radius first (p0, r0 <= r1), as Radiance stores
it, so the radius grows along the unit axis: r(z) = r0 + z (r1 - r0) / length, 0 <= z <= length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.geometry.quadratic import FTINY, dot3, half_quadratic_roots, norm3

CONE_TYPES = ("cone", "cup", "cylinder", "tube")
INWARD_TYPES = ("cup", "tube")


@dataclass(frozen=True)
class Cones:
    """A table of cones and cylinders (with cups and tubes flagged inward)."""

    p0: np.ndarray       # (N, 3) float64: axis end with the smaller radius
    axis: np.ndarray     # (N, 3) float64 unit vector from p0 to p1
    length: np.ndarray   # (N,) float64 axis length, > 0
    r0: np.ndarray       # (N,) float64 radius at p0, >= 0
    r1: np.ndarray       # (N,) float64 radius at p1, >= r0 (and > 0)
    inward: np.ndarray   # (N,) bool: cup or tube
    surface: np.ndarray  # (N,) int32

    @classmethod
    def empty(cls) -> "Cones":
        z = np.zeros(0)
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), z, z, z, np.zeros(0, bool),
                   np.zeros(0, np.int32))

    @classmethod
    def from_arrays(cls, p0, p1, r0, r1, inward, surface) -> "Cones":
        """Rows from end points and radii (already valid: r0, r1 >= 0, not both zero)."""
        p0 = np.asarray(p0, np.float64).reshape(-1, 3)
        p1 = np.asarray(p1, np.float64).reshape(-1, 3)
        r0 = np.asarray(r0, np.float64).reshape(-1)
        r1 = np.asarray(r1, np.float64).reshape(-1)
        swap = r0 > r1
        p0, p1 = np.where(swap[:, None], p1, p0), np.where(swap[:, None], p0, p1)
        r0, r1 = np.where(swap, r1, r0), np.where(swap, r0, r1)
        axis = p1 - p0
        length = np.linalg.norm(axis, axis=1)
        return cls(p0, axis / length[:, None], length, r0, r1,
                   np.asarray(inward, bool).reshape(-1), np.asarray(surface, np.int32).reshape(-1))

    @classmethod
    def from_primitives(cls, prims, surfaces) -> "Cones":
        """Rows for cone-family primitives; ones Radiance would drop are skipped (warned)."""
        rows = [(cone_arguments(p), s) for p, s in zip(prims, surfaces)]
        rows = [(args, s) for args, s in rows if args is not None]
        if not rows:
            return cls.empty()
        return cls.from_arrays([a[0] for a, _ in rows], [a[1] for a, _ in rows],
                               [a[2] for a, _ in rows], [a[3] for a, _ in rows],
                               [a[4] for a, _ in rows], [s for _, s in rows])

    def __len__(self) -> int:
        return len(self.length)

    def kernel_rows(self):
        """One float64 row per primitive for the numba kernels (quadric_numba's layout)."""
        return np.column_stack([self.p0, self.axis, self.length, self.r0, self.r1])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box of the two end discs (a disc of radius r, unit normal a, reaches
        r sqrt(1 - a_k^2) along world axis k)."""
        reach = np.sqrt(np.clip(1.0 - self.axis ** 2, 0.0, 1.0))
        p1 = self.p0 + self.axis * self.length[:, None]
        e0, e1 = reach * self.r0[:, None], reach * self.r1[:, None]
        return np.minimum(self.p0 - e0, p1 - e1), np.maximum(self.p0 + e0, p1 + e1)

    def intersect(self, rows, origins, dirs, tmin, tmax) -> np.ndarray:
        """Nearest t in (tmin, tmax] of ray i with cone rows[i] between its end planes.

        With w = origin - p0 split into an axial part wz and a radial part wr (likewise the
        direction into dz, dr), the side is |wr + t dr|^2 = (A + B t)^2 where
        A = r0 + k wz, B = k dz and k = (r1 - r0) / length is the slope (0 for a cylinder).
        Radiance takes the first root in range whose axial coordinate lies in [0, length].
        """
        a_ax = self.axis[rows]
        slope = (self.r1[rows] - self.r0[rows]) / self.length[rows]
        w = origins - self.p0[rows]
        wz = dot3(w, a_ax)
        dz = dot3(dirs, a_ax)
        wr = w - wz[:, None] * a_ax
        dr = dirs - dz[:, None] * a_ax
        big_a = self.r0[rows] + slope * wz
        big_b = slope * dz
        qa = dot3(dr, dr) - big_b * big_b
        qh = dot3(wr, dr) - big_a * big_b
        qc = dot3(wr, wr) - big_a * big_a
        near, far, real = half_quadratic_roots(qa, qh, qc)
        length = self.length[rows]
        with np.errstate(invalid="ignore"):
            z_near = wz + near * dz
            z_far = wz + far * dz
            near_ok = real & (near > tmin) & (near <= tmax) & (z_near >= 0) & (z_near <= length)
            far_ok = real & (far > tmin) & (far <= tmax) & (z_far >= 0) & (z_far <= length)
        return np.where(near_ok, near, np.where(far_ok, far, np.inf))

    def normals(self, rows, points) -> np.ndarray:
        """Unit normal at points on the side: the gradient of |radial| - r(z), normalized
        (outward; inward for cups and tubes)."""
        a_ax = self.axis[rows]
        slope = (self.r1[rows] - self.r0[rows]) / self.length[rows]
        w = points - self.p0[rows]
        radial = w - dot3(w, a_ax)[:, None] * a_ax
        rlen = norm3(radial)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit_radial = radial / rlen[:, None]
        # At a cone's apex the side has no tangent plane; point the normal back along the axis.
        unit_radial = np.where((rlen > 0)[:, None], unit_radial, 0.0)
        n = unit_radial - slope[:, None] * a_ax
        n /= norm3(n)[:, None]
        return np.where(self.inward[rows][:, None], -n, n)


def cone_arguments(prim):
    """(p0, p1, r0, r1, inward) of a cone-family primitive, or None where Radiance drops it."""
    kind = prim.type
    if kind not in CONE_TYPES:
        raise SceneError(f"{kind} {prim.name}: not a cone, cup, cylinder or tube",
                         prim.file, prim.line)
    need = 7 if kind in ("cylinder", "tube") else 8
    if prim.strings or prim.ints or len(prim.reals) != need:
        raise SceneError(f"{kind} {prim.name}: bad # arguments (need 0 0 {need})",
                         prim.file, prim.line)
    vals = [float(v) for v in prim.reals]
    p0, p1 = tuple(vals[0:3]), tuple(vals[3:6])
    inward = kind in INWARD_TYPES
    if need == 7:
        r0 = r1 = vals[6]
        if r0 < -FTINY:
            warn(f"{prim.where()}: {kind} {prim.name}: negative radius")
            r0 = r1 = -r0
            inward = not inward
        elif r0 <= FTINY:
            warn(f"{prim.where()}: {kind} {prim.name}: illegal radii; dropped")
            return None
    else:
        signs = [0 if abs(r) <= FTINY else (1 if r > 0 else -1) for r in vals[6:8]]
        if sum(signs) == 0:
            warn(f"{prim.where()}: {kind} {prim.name}: illegal radii; dropped")
            return None
        if min(signs) < 0:
            warn(f"{prim.where()}: {kind} {prim.name}: negative radii")
            inward = not inward
        r0, r1 = (abs(r) if s else 0.0 for r, s in zip(vals[6:8], signs))
        if abs(r1 - r0) <= FTINY:   # Radiance makes these a cylinder of the first radius
            r1 = r0
    if np.linalg.norm(np.subtract(p1, p0)) == 0.0:
        warn(f"{prim.where()}: {kind} {prim.name}: unknown orientation; dropped")
        return None
    return p0, p1, r0, r1, inward
