"""Modifier chains: from a surface's modifier toward void (Radiance's findmaterial, rayshade).

A surface's modifier names a record, whose own modifier names the next, down to void. The first
material on that walk is the one that shades (findmaterial); patterns and textures met before it
are applied first (``outer``), then the material's own patterns and textures (``inner``), which
may not include another material (Radiance: "conflicting material"). Aliases are already copies
of what they name (pyrad.scene.compile), so the walk never meets one.
"""

from __future__ import annotations

from dataclasses import dataclass

from pyrad.errors import SceneError
from pyrad.scene.types import MATERIAL

VOID = -1


@dataclass(frozen=True)
class ModifierChain:
    """What shading a surface with one modifier means: patterns, then a material."""

    outer: tuple[int, ...]      # patterns/textures before the material, applied first
    material: int               # the material's modifier index (VOID: the ray passes through)
    inner: tuple[int, ...]      # the material's own patterns/textures

    @property
    def patterns(self) -> tuple[int, ...]:
        """Every pattern and texture of the chain, in the order they are applied."""
        return self.outer + self.inner


def find_material(modifiers, index: int) -> int:
    """Radiance's findmaterial: the first material from ``index`` toward void (VOID: none)."""
    while index >= 0 and modifiers[index].kind != MATERIAL:
        index = modifiers[index].modifier
    return index


def modifier_chain(modifiers, index: int) -> ModifierChain:
    """The chain of modifier ``index``; a second material below the first is a SceneError."""
    material = find_material(modifiers, index)
    outer = []
    while index != material:
        outer.append(index)
        index = modifiers[index].modifier
    inner = []
    if material >= 0:
        below = modifiers[material].modifier
        while below >= 0:
            record = modifiers[below]
            if record.kind == MATERIAL:
                raise SceneError(f"conflicting material '{record.name}' in the modifiers of "
                                 f"'{modifiers[material].name}'", record.file, record.line)
            inner.append(below)
            below = record.modifier
    return ModifierChain(tuple(outer), material, tuple(inner))
