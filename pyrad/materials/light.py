"""Emitting materials: light, glow, spotlight and illum (Radiance's m_light in source.c).

A ray that reaches an emitting surface gets the material's radiance times the pattern colour,
except where Radiance avoids counting a source twice:
* a shadow ray aimed at another source gets nothing from this one (wrongsource);
* ambient and sampled-specular rays get nothing from a source the direct calculation already
  samples, unless it is a glow seen from beyond its radius (badcomponent, distglow);
* with -dv- sources are invisible except to shadow rays and distant glows (srcignore);
* surfaces are one-sided: the back gives nothing.
illum surfaces act as sources only for shadow rays aimed at them. Ambient and specular rays
reaching an illum's front get nothing (badcomponent: its light came in as a source), as do
shadow rays aimed at another illum or glow (illumblock: no relay between weak sources); every
other ray sees the alternate material named by their string argument, or passes through.
The material's own patterns (brightfunc distributions) apply only to the light it emits, as
m_light calls raytexture() last: rays passed to an illum's alternate never see them.
Spotlight cones (spotout) are handled in pyrad.render.sources when sampling; rays seeing a
spotlight outside its cone get nothing.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading
from pyrad.render.rays import AMBIENT, SHADOW, SPECULAR, TRANS
from pyrad.scene.chains import own_modifiers
from pyrad.scene.types import implements

FTINY = 1e-6


@implements("light", "glow", "spotlight", "illum")
class LightMaterial:
    # m_light applies the material's own patterns itself, to the light it emits only
    applies_own_patterns = True

    def __init__(self, record, ctx: ShadingContext):
        self.record = record
        self.own_patterns = own_modifiers(ctx.scene.modifiers, record)
        self.type = record.type
        self.color = np.asarray(record.reals[:3], np.float64)
        self.glow_radius = record.reals[3] if record.type == "glow" else None
        if record.type == "spotlight":
            self.spot_cos = math.cos(math.radians(record.reals[3]) / 2)
            axis = np.asarray(record.reals[4:7], np.float64)
            self.spot_axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 0 else axis
        self.alternate = None
        if record.type == "illum" and record.strings and record.strings[0] != "void":
            self.alternate = record.refs.get(0, -1)
        # Plain lights shade several modifiers' rows as one group (RenderContext.
        # _merged_groups): an environment split into many distant sources (pyrad mksource)
        # makes a group per source of every batch of shadow rays, each costing its numpy
        # calls whatever its size.
        if record.type == "light" and not self.own_patterns:
            self.merge_key = ("light",)

    @staticmethod
    def shade_together(ctx: ShadingContext, shading: Shading, models: list["LightMaterial"],
                       counts: list[int]) -> None:
        """shade() for the rows of several plain lights: the first counts[0] rows are
        models[0]'s, and so on."""
        color = np.repeat(np.array([m.color for m in models]), counts, axis=0)
        keep = models[0]._emitting(ctx, shading)
        if keep.any():
            sub = shading.subset(keep)
            ctx.add(sub, color[keep] * sub.pcol)

    def shade(self, ctx: ShadingContext, shading: Shading) -> None:
        rays = shading.rays
        aimed = rays.source >= 0
        source_here = ctx.sources.source_of_surface(shading.surface)
        wrong = aimed & (rays.source != source_here)
        bad = self._bad_component(shading)
        if self.type == "illum":
            blocked = wrong & (shading.rod > 0.0) & ctx.sources.weak(rays.source)
            self._shade_illum(ctx, shading, aimed & ~wrong, ~bad & ~blocked)
            return
        keep = self._emitting(ctx, shading, wrong, bad)
        if keep.any():
            self._emit(ctx, shading.subset(keep))

    def _emitting(self, ctx: ShadingContext, shading: Shading, wrong=None, bad=None
                  ) -> np.ndarray:
        """Which rays get light from this light, glow or spotlight (not illum)."""
        if wrong is None:
            rays = shading.rays
            wrong = (rays.source >= 0) & (
                rays.source != ctx.sources.source_of_surface(shading.surface))
            bad = self._bad_component(shading)
        keep = ~wrong & ~bad & ~self._ignored(ctx, shading)
        keep &= shading.rod >= 0.0
        if self.type == "spotlight":
            keep &= self._inside_spot(shading)
        return keep

    def _emit(self, ctx, sub: Shading) -> None:
        """The light leaving toward these rays, through the material's own patterns."""
        ctx.apply_patterns(sub, self.own_patterns)
        ctx.add(sub, self.color * sub.pcol)

    def _distant_glow(self, distance: np.ndarray) -> np.ndarray:
        if self.glow_radius is None or self.glow_radius < -FTINY:
            return np.zeros(len(distance), bool)
        return distance > self.glow_radius

    def _bad_component(self, shading: Shading) -> np.ndarray:
        crtype = shading.rays.crtype
        indirect = (crtype & np.uint8(AMBIENT | SPECULAR)) != 0
        exempt = ((crtype & np.uint8(SHADOW)) != 0) | (shading.rod < 0.0) | \
            self._distant_glow(shading.t)
        return indirect & ~exempt

    def _ignored(self, ctx: ShadingContext, shading: Shading) -> np.ndarray:
        if ctx.params.direct_visible:
            return np.zeros(len(shading), bool)
        shadow = (shading.rays.crtype & np.uint8(SHADOW)) != 0
        # Radiance measures the glow distance along the primary path (raydist PRIMARY);
        # pyrad's rays carry only their own distance, which equals it for primary rays.
        return ~(shadow | self._distant_glow(shading.t))

    def _inside_spot(self, shading: Shading) -> np.ndarray:
        # Radiance's spotout: the ray travels toward the light, against the emission
        # direction, so it is inside the cone when -direction is within the cone's angle
        cosines = -np.einsum("ij,j->i", shading.rays.direction, self.spot_axis)
        return cosines >= self.spot_cos

    def _shade_illum(self, ctx: ShadingContext, shading: Shading, is_its_shadow_ray: np.ndarray,
                     allowed: np.ndarray) -> None:
        """m_light's order for an illum: rays not ``allowed`` (badcomponent, illumblock) get
        nothing; its own shadow rays get its light from the front; the others pass."""
        is_its_shadow_ray = is_its_shadow_ray & allowed
        if is_its_shadow_ray.any():
            sub = shading.subset(is_its_shadow_ray & (shading.rod >= 0.0))
            if len(sub):
                self._emit(ctx, sub)
        others = ~is_its_shadow_ray & allowed
        if not others.any():
            return
        sub = shading.subset(others)
        if self.alternate is not None and self.alternate >= 0:
            ctx.shade_with_modifier(sub, self.alternate)
        else:
            ctx.spawn(sub, TRANS, sub.rays.direction, np.ones((len(sub), 3)))

