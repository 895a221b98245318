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


def own_modifiers(modifiers, record) -> tuple[int, ...]:
    """The modifiers of a material record itself (its patterns and textures, toward void);
    another material among them is a SceneError (Radiance: "conflicting material")."""
    own = []
    below = record.modifier
    while below >= 0:
        other = modifiers[below]
        if other.kind == MATERIAL:
            raise SceneError(f"conflicting material '{other.name}' in the modifiers of "
                             f"'{record.name}'", other.file, other.line)
        own.append(below)
        below = other.modifier
    return tuple(own)


def modifier_chain(modifiers, index: int) -> ModifierChain:
    """The chain of modifier ``index``; a second material below the first is a SceneError."""
    material = find_material(modifiers, index)
    outer = []
    while index != material:
        outer.append(index)
        index = modifiers[index].modifier
    inner = own_modifiers(modifiers, modifiers[material]) if material >= 0 else ()
    return ModifierChain(tuple(outer), material, inner)
