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
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError

FTINY = 1e-6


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
        self._rod = None        # computed on first use (rays and normals do not change)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def direction(self) -> np.ndarray:
        return self.rays.direction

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
        from pyrad.render.rays import selection, take_rows
        index = selection(index)
        sub = Shading(self.rays.subset(index), *(take_rows(a, index) for a in (
            self.point, self.normal, self.t, self.surface, self.uv, self.pcol, self.pert)))
        if self._rod is not None:
            sub._rod = take_rows(self._rod, index)
        return sub


def raynormal(normal: np.ndarray, pert: np.ndarray, direction: np.ndarray,
              rod: np.ndarray, ctx=None, record=None):
    """Radiance's raynormal(): (normal + perturbation, normalized; its -cos with the ray;
    which rows are textured).

    A perturbation that would turn the surface around as seen by the ray is mirrored back
    (raynormal's orientation fix); one that cancels the normal is ignored with a warning."""
    textured = np.einsum("ij,ij->i", pert, pert) > FTINY * FTINY
    if not textured.any():
        return normal, rod, textured
    n = normal + pert
    length = np.linalg.norm(n, axis=1)
    bad = textured & (length == 0.0)
    if bad.any():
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
