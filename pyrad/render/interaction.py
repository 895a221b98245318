"""The interaction record: what a batch of rays met, as the materials and patterns see it.

A ``Shading`` holds the hits of one group of rays on surfaces that share one modifier chain
(Radiance's RAY fields after the intersection: rop, ron, rot, ro, pcol, pert). The integrator
makes one per group; patterns change its ``pcol`` and ``pert``; the material reads it and
answers through the render context (pyrad.render.context.ShadingContext). It lives in the
render core so that materials and patterns depend on the renderer's core, never the reverse.

A ray that reached a distant source (the environment) has ``t`` infinite and ``point`` at
Radiance's FHUGE along the ray; its ``origin`` is where the ray left from, the shaded point a
spatially varying environment depends on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.diagnostics import warn
from pyrad.render.rays import RayBatch, any_true, selection

FTINY = 1e-6


@dataclass
class Shading:
    """The hits of one group of rays on surfaces sharing one modifier chain."""

    rays: RayBatch              # the rays (a subset of a batch)
    point: np.ndarray           # (N,3) hit points
    normal: np.ndarray          # (N,3) unit geometric normal, Radiance's orientation (ron)
    t: np.ndarray               # (N,) distance along the ray (inf for distant sources)
    surface: np.ndarray         # (N,) surface index (scene surface table)
    uv: np.ndarray              # (N,2) surface coordinates where the geometry has them
    pcol: np.ndarray = None     # (N,3) pattern colour, starts at 1 (Radiance's pcol)
    pert: np.ndarray = None     # (N,3) normal perturbation from textures (Radiance's pert)

    def __post_init__(self):
        n = len(self.t)
        if self.pcol is None:
            self.pcol = np.ones((n, 3))
        if self.pert is None:
            self.pert = np.zeros((n, 3))
        self._rod = None        # computed on first use (rays and normals do not change)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def origin(self) -> np.ndarray:
        """(N,3) where the rays started: for an environment hit, the point being lit."""
        return self.rays.origin

    @property
    def direction(self) -> np.ndarray:
        return self.rays.direction

    @property
    def distant(self) -> np.ndarray:
        """(N,) True where the ray reached a distant source (no surface point of its own)."""
        return np.isinf(self.t)

    @property
    def rod(self) -> np.ndarray:
        """-cos of the angle between ray and geometric normal (Radiance's rod): > 0 front."""
        if self._rod is None:
            self._rod = -np.einsum("ij,ij->i", self.rays.direction, self.normal)
        return self._rod

    def perturbed_normal(self) -> tuple[np.ndarray, np.ndarray]:
        """(normal with texture perturbation, its -cos with the ray): Radiance's raynormal()."""
        normal, cos, _ = raynormal(self.normal, self.pert, self.rays.direction, self.rod)
        return normal, cos

    def subset(self, index) -> "Shading":
        """The rows selected by a mask or index array (copies) or a slice (views); a mask
        selecting every row counts as a slice."""
        index = selection(index)
        sub = _new_shading(Shading)
        if isinstance(index, slice):      # spelled out: thousands of small groups a picture
            sub.__dict__.update(
                rays=self.rays.subset(index), point=self.point[index],
                normal=self.normal[index], t=self.t[index], surface=self.surface[index],
                uv=self.uv[index], pcol=self.pcol[index], pert=self.pert[index],
                _rod=None if self._rod is None else self._rod[index])
        else:
            sub.__dict__.update(
                rays=self.rays.subset(index), point=self.point.take(index, 0),
                normal=self.normal.take(index, 0), t=self.t.take(index),
                surface=self.surface.take(index), uv=self.uv.take(index, 0),
                pcol=self.pcol.take(index, 0), pert=self.pert.take(index, 0),
                _rod=None if self._rod is None else self._rod.take(index))
        return sub

    def apart(self) -> "Shading":
        """The same hits for rays of their own (RayBatch.apart): shaded apart, nothing
        reaches the original rays' sums until the caller adds it."""
        return Shading(self.rays.apart(), self.point, self.normal, self.t, self.surface, self.uv,
                       self.pcol, self.pert)

    @staticmethod
    def concatenate(parts: list["Shading"]) -> "Shading":
        """The rows of several groups as one (copies)."""
        rays = RayBatch.concatenate([p.rays for p in parts])
        if len(parts) == 1:
            rays = rays.subset(np.arange(len(rays)))
        return Shading(rays, *(np.concatenate([getattr(p, name) for p in parts])
                               for name in ("point", "normal", "t", "surface", "uv", "pcol",
                                            "pert")))


_new_shading = object.__new__


def raynormal(normal: np.ndarray, pert: np.ndarray, direction: np.ndarray,
              rod: np.ndarray, record=None):
    """Radiance's raynormal(): (normal + perturbation, normalized; its -cos with the ray;
    which rows are textured).

    A perturbation that would turn the surface around as seen by the ray is mirrored back
    (raynormal's orientation fix); one that cancels the normal is ignored with a warning."""
    textured = np.einsum("ij,ij->i", pert, pert) > FTINY * FTINY
    if not any_true(textured):
        return normal, rod, textured
    n = normal + pert
    length = np.linalg.norm(n, axis=1)
    bad = textured & (length == 0.0)
    if any_true(bad):
        what = f" of {record.type} '{record.name}'" if record is not None else ""
        warn(f"illegal normal perturbation{what}")
    n = np.where(textured[:, None] & ~bad[:, None], n / np.where(length > 0, length, 1)[:, None],
                 normal)
    cos = -np.einsum("ij,ij->i", n, direction)
    fix = textured & ~bad & ((cos > 0) != (rod > 0))
    n = np.where(fix[:, None], n + 2.0 * cos[:, None] * direction, n)
    cos = np.where(fix, -cos, cos)
    cos = np.where(bad, rod, cos)
    return n, cos, textured
