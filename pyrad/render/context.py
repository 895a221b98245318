"""What a material or a pattern may ask of the renderer: the typed render context.

Materials and patterns are handed a ``ShadingContext`` (the integrator's RenderContext is
the one implementation) and a ``Shading`` (pyrad.render.interaction). A material answers a
group of hits by adding light (``add``), starting child rays (``spawn``, ``queue``), asking
for source light (``direct``) and for ambient light (``multambient``); a pattern changes the
shading's colour and normal perturbation. Neither knows how rays are batched, traced or
spread over processes.

``MaterialModel`` and ``PatternModel`` are the two shapes an implementation has; a module
declares which scene types it implements with pyrad.scene.types.implements.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from pyrad.render.interaction import Shading
from pyrad.render.params import RenderParams

if TYPE_CHECKING:                       # annotations only: no import at run time
    from pyrad.render.sources import SourceSet
    from pyrad.scene.compiled import Scene


class ShadingContext(Protocol):
    scene: "Scene"
    params: RenderParams
    rng: np.random.Generator
    sources: "SourceSet"

    def add(self, shading: Shading, value: np.ndarray) -> None:
        """Add light (N,3) leaving the hits toward their rays (before the rays' coef)."""

    def spawn(self, shading: Shading, rtype: int, direction: np.ndarray, coef: np.ndarray,
              origin: np.ndarray | None = None, tmax=None, source=None, cext=None) -> None:
        """Queue one child ray per row, by Radiance's rayorigin rules."""

    def queue(self, batch) -> None:
        """Queue ready-made rays (a RayBatch)."""

    def direct(self, shading: Shading, brdf, known=None) -> None:
        """Source light: shadow rays toward every source sample, weighted by ``brdf``."""

    def multambient(self, shading: Shading, coef: np.ndarray, normal: np.ndarray
                    ) -> np.ndarray:
        """Ambient light (N,3) leaving diffuse hits (Radiance's multambient)."""

    def shade_with_modifier(self, shading: Shading, modifier: int) -> None:
        """Shade the hits as if their surface had this modifier (illum's alternate)."""

    def apply_patterns(self, shading: Shading, patterns) -> None:
        """Apply the patterns and textures with these modifier indices, in order (a material
        whose ``applies_own_patterns`` is true applies its own, pyrad.scene.chains)."""

    def environment_irradiance(self) -> "IrradianceProvider":
        """The environment's irradiance at points and normals, for --diffuse-preview (a
        UsageError when the environment cannot give it: pyrad.render.diffuse_preview)."""


class IrradianceProvider(Protocol):
    def irradiance(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Irradiance (N,3), the integral of L(w) max(n.w, 0) dw over the sphere, at world
        points (N,3) for unit normals (N,3); no occlusion by the scene."""


@runtime_checkable
class EnvironmentIrradiance(Protocol):
    """A pattern on a distant source that can tell the irradiance its values give (the
    probeseq pattern): the factor it multiplies the source's colour by, integrated."""

    def irradiance(self, points: np.ndarray, normals: np.ndarray, mode: str) -> np.ndarray:
        """(N,3) at world points and unit normals, by ``mode`` (params.DIFFUSE_PREVIEWS)."""


class MaterialModel(Protocol):
    """A material made once per modifier record: factory(record, ctx) -> model."""

    def shade(self, ctx: ShadingContext, shading: Shading) -> None: ...


class PatternModel(Protocol):
    """A pattern or texture made once per modifier record: changes pcol or pert.

    A pattern whose value on a distant source depends on the point being lit (a probe
    sequence) also has ``variation_length``: the shortest length over which that light may
    change, which the ambient cache keeps its records' reach below."""

    def apply(self, ctx: ShadingContext, shading: Shading) -> None: ...
