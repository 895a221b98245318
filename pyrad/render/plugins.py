"""The renderer's implementations of scene types, found by looking, not by a hand-kept list.

Every module of the packages in PLUGIN_PACKAGES (pyrad/materials, pyrad/patterns) is imported
once, the first time an implementation is asked for; each declares the types it renders with
pyrad.scene.types.implements, which attaches its factory to the type's TypeInfo. Adding a
material or a pattern is adding a module there: nothing else names it. Modules named
``*_kernels`` hold compiled (numba) kernels: their plugin imports them when it first needs
them, so they are not imported here (numba's start-up would slow every command).
"""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np

from pyrad.errors import SceneError
from pyrad.scene.compiled import SURFACE_TYPES
from pyrad.scene.types import ALIAS, TYPES

PLUGIN_PACKAGES = ("pyrad.materials", "pyrad.patterns")
KERNELS_SUFFIX = "_kernels"
_loaded = False


def load_implementations() -> None:
    """Import every module of the plugin packages (once)."""
    global _loaded
    if _loaded:
        return
    for package_name in PLUGIN_PACKAGES:
        package = importlib.import_module(package_name)
        for module in pkgutil.iter_modules(package.__path__, package_name + "."):
            if not module.name.endswith(KERNELS_SUFFIX):
                importlib.import_module(module.name)
    _loaded = True


def implementation(type_name: str):
    """The factory(record, ctx) -> model of a type, or None when pyrad does not render it."""
    load_implementations()
    info = TYPES.get(type_name)
    return None if info is None else info.impl


def make_model(record, ctx):
    """The model of one modifier record; a type pyrad does not render is a SceneError."""
    factory = implementation(record.type)
    if factory is None:
        raise unsupported(record)
    return factory(record, ctx)


def unsupported(record) -> SceneError:
    return SceneError(f"{record.type} '{record.name}' is not supported by pyrad's renderer yet",
                      record.file, record.line)


def refuse_unrendered(scene) -> None:
    """Refuse, by name with file:line, a modifier the renderer has no model for once a
    surface uses it: every modifier on a surface's chain to void, and an illum's alternate
    with its own chain. A definition no surface uses is accepted, as Radiance accepts it: it
    changes nothing in the picture (material libraries define many)."""
    modifiers = scene.modifiers
    surface_modifier = np.asarray(scene.arrays["surface_modifier"])
    used, first = np.unique(surface_modifier, return_index=True)
    checked: set[int] = set()
    for index, surface in zip(used.tolist(), first.tolist()):
        todo = [index]
        while todo:
            index = todo.pop()
            if index < 0 or index in checked:
                continue
            record = modifiers[index]
            if implementation(record.type) is None and record.type != ALIAS:
                raise SceneError(f"{record.type} '{record.name}' (used by "
                                 f"{_surface_words(scene, surface)}) is not supported by "
                                 "pyrad's renderer yet", record.file, record.line)
            checked.add(index)
            todo.append(record.modifier)
            todo.extend(record.refs.values())


def _surface_words(scene, surface: int) -> str:
    kind = SURFACE_TYPES[int(scene.arrays["surface_type"][surface])]
    return f"{kind} '{scene.surface_name(surface)}' at {scene.surface_where(surface)}"
