"""Light sources: which surfaces are sources, rays that reach distant ones, direct lighting.

Follows Radiance's src/rt/source.c: a surface is a light source when the first material of
its modifier chain is light, illum, spotlight or glow, its colour is not black, and (for glow
on anything but a distant `source`) its maximum radius is positive. Glow on a distant source
is kept but marked SKIP: rays can see it, the direct calculation never samples it.

``direct()`` sends shadow rays toward every sampled source; the ray's coefficient is the
material's BRDF times cosine times solid angle, and the light material adds the source's
radiance when the shadow ray arrives at the source it aimed for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pyrad.errors import SceneError
from pyrad.render.rays import SHADOW, RayBatch

LIGHT_TYPES = ("light", "illum", "spotlight", "glow")
FTINY = 1e-6


@dataclass
class Source:
    surface: int            # surface index in the scene
    material: int           # modifier index of its light material
    kind: str               # surface type: "source" (distant), "sphere", "polygon", "ring", ...
    skip: bool              # visible but never sampled (glow on a distant source)
    # distant sources
    direction: np.ndarray | None = None
    solid_angle: float = 0.0


class SourceSet:
    """The scene's light sources, in Radiance's order (scene order of their surfaces)."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.sources: list[Source] = []
        self._surface_to_source: dict[int, int] = {}
        self._find_sources()
        distant = [i for i, s in enumerate(self.sources) if s.kind == "source"]
        self._distant_index = np.array(distant, np.int64)
        if distant:
            self._distant_dir = np.array([self.sources[i].direction for i in distant])
            self._distant_omega = np.array([self.sources[i].solid_angle for i in distant])
            self._distant_skip = np.array([self.sources[i].skip for i in distant])
            self._distant_surface = np.array([self.sources[i].surface for i in distant])

    # ----- building the table ---------------------------------------------------------------

    def _find_sources(self) -> None:
        scene = self.ctx.scene
        from pyrad.scene.compiled import SURFACE_TYPES
        types = scene.arrays["surface_type"]
        mods = scene.arrays["surface_modifier"]
        distant_rows = {int(s): k for k, s in enumerate(scene.arrays["source_surface"])}
        for surface in range(len(types)):
            material = self._first_material(int(mods[surface]))
            if material < 0:
                continue
            record = scene.modifiers[material]
            if record.type not in LIGHT_TYPES:
                continue
            if max(record.reals[:3]) <= FTINY:
                continue
            kind = SURFACE_TYPES[int(types[surface])]
            is_distant = kind == "source"
            if record.type == "glow" and not is_distant and record.reals[3] <= FTINY:
                continue
            source = Source(surface, material, kind, skip=record.type == "glow" and is_distant)
            if is_distant:
                row = distant_rows[surface]
                source.direction = np.asarray(scene.arrays["source_direction"][row], np.float64)
                half = math.radians(float(scene.arrays["source_angle"][row])) / 2
                source.solid_angle = 2 * math.pi * (1 - math.cos(half))
            self._surface_to_source[surface] = len(self.sources)
            self.sources.append(source)

    def _first_material(self, index: int) -> int:
        mods = self.ctx.scene.modifiers
        while index >= 0 and mods[index].kind != "material":
            index = mods[index].modifier
        return index

    def source_of_surface(self, surface: np.ndarray) -> np.ndarray:
        """Source index of each surface (-1 where the surface is no source)."""
        lookup = np.full(len(self.ctx.scene.arrays["surface_type"]), -1, np.int64)
        for s, i in self._surface_to_source.items():
            lookup[s] = i
        return lookup[surface]

    # ----- rays that hit nothing ------------------------------------------------------------

    def distant_hit(self, rays: RayBatch) -> np.ndarray:
        """Surface index of the distant source each ray sees (-1: none); Radiance's sourcehit.

        A ray aimed at a source (shadow ray) checks only that source. Otherwise the first
        distant source whose solid angle contains the ray wins, glow ones (SKIP) only as a
        fallback."""
        n = len(rays)
        result = np.full(n, -1, np.int64)
        if not len(self._distant_index) or n == 0:
            return result
        cosines = rays.direction @ self._distant_dir.T                   # (n, k)
        inside = 2 * np.pi * (1 - cosines) <= self._distant_omega          # (n, k)
        aimed = rays.source >= 0
        if aimed.any():
            k_of_source = {int(i): k for k, i in enumerate(self._distant_index)}
            for src in np.unique(rays.source[aimed]):
                rows = np.flatnonzero(rays.source == src)
                k = k_of_source.get(int(src))
                if k is not None:
                    ok = rows[inside[rows, k]]
                    result[ok] = self._distant_surface[k]
        free = np.flatnonzero(~aimed)
        if len(free):
            usable = inside[free] & ~self._distant_skip
            first = np.where(usable.any(axis=1), usable.argmax(axis=1), -1)
            glow = inside[free] & self._distant_skip
            fallback = np.where(glow.any(axis=1), glow.argmax(axis=1), -1)
            chosen = np.where(first >= 0, first, fallback)
            seen = chosen >= 0
            result[free[seen]] = self._distant_surface[chosen[seen]]
        return result

    # ----- direct lighting ------------------------------------------------------------------

    def direct(self, shading, brdf) -> None:
        """Shadow rays from every hit toward every sampled source, coefficient from brdf."""
        for index, source in enumerate(self.sources):
            if source.skip:
                continue
            if source.kind != "source":
                raise SceneError(f"{self.ctx.scene.surface_where(source.surface)}: light "
                                 f"sources on {source.kind} surfaces are not supported by "
                                 "pyrad's renderer yet")
            self._direct_distant(shading, index, source, brdf)

    def _direct_distant(self, shading, index: int, source: Source, brdf) -> None:
        n = len(shading)
        ldir = np.broadcast_to(source.direction, (n, 3))
        omega = np.full(n, source.solid_angle)
        coef = brdf(np.arange(n), ldir, omega)
        useful = np.max(coef, axis=1) > 0
        if not useful.any():
            return
        sub = shading.subset(useful)
        self.ctx.spawn(sub, SHADOW, np.ascontiguousarray(ldir[useful]), coef[useful],
                       tmax=np.full(len(sub), np.inf),
                       source=np.full(len(sub), index, np.int32))
