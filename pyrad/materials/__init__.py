"""Materials, patterns and textures: the registry from scene type name to implementation.

Each material module registers a ``MaterialModel`` for its type names with ``register_material``;
each pattern or texture module a ``PatternModel`` with ``register_pattern``. The integrator
(pyrad/render/integrator.py) groups the hits of a ray batch by the modifier of the surface
hit, applies the patterns and textures of that modifier chain to a ``Shading`` (colour and
normal perturbation), then calls the material's ``shade``.

A material's shade(ctx, shading) adds what it emits or reflects from sources with
``ctx.add(shading, value)``, starts child rays with ``ctx.spawn(...)`` and asks for source
contributions with ``ctx.direct(shading, brdf)``; see integrator.RenderContext.

Models are created once per modifier record (``prepare``), so per-record parsing (argument
checks, .cal compilation, picture loading) happens before any ray is shaded.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from pyrad.errors import SceneError


@dataclass
class Shading:
    """The hits of one group of rays on surfaces sharing one modifier chain."""

    rays: "object"              # pyrad.render.rays.RayBatch (subset)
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

    def __len__(self) -> int:
        return len(self.t)

    @property
    def direction(self) -> np.ndarray:
        return self.rays.direction

    @property
    def rod(self) -> np.ndarray:
        """-cos of the angle between ray and geometric normal (Radiance's rod): > 0 front."""
        return -np.einsum("ij,ij->i", self.rays.direction, self.normal)

    def perturbed_normal(self) -> tuple[np.ndarray, np.ndarray]:
        """(normal with texture perturbation, its -cos with the ray): Radiance's raynormal()."""
        if not self.pert.any():
            return self.normal, self.rod
        n = self.normal + self.pert
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        return n, -np.einsum("ij,ij->i", self.rays.direction, n)

    def subset(self, index) -> "Shading":
        return Shading(self.rays.subset(index), self.point[index], self.normal[index],
                       self.t[index], self.surface[index], self.uv[index],
                       self.pcol[index], self.pert[index])


class MaterialModel(Protocol):
    def shade(self, ctx, shading: Shading) -> None: ...


class PatternModel(Protocol):
    def apply(self, ctx, shading: Shading) -> None: ...


# type name -> factory(record, scene, params) -> model
MATERIALS: dict[str, Callable] = {}
PATTERNS: dict[str, Callable] = {}
# Modules that register implementations when imported.
_PLUGIN_MODULES = (
    "pyrad.materials.light",
    "pyrad.materials.normal",
    "pyrad.materials.dielectric",
    "pyrad.patterns",
)
_loaded = False


def register_material(*type_names: str):
    def decorator(factory):
        for name in type_names:
            MATERIALS[name] = factory
        return factory
    return decorator


def register_pattern(*type_names: str):
    def decorator(factory):
        for name in type_names:
            PATTERNS[name] = factory
        return factory
    return decorator


def load_plugins() -> None:
    """Import every module that registers materials or patterns (once)."""
    global _loaded
    if _loaded:
        return
    for name in _PLUGIN_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
    _loaded = True


def unsupported(record) -> SceneError:
    return SceneError(f"{record.type} '{record.name}' is not supported by pyrad's renderer yet",
                      record.file, record.line)
