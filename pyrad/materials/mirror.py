"""mirror: Radiance's specular reflector (src/rt/m_mirror.c), without its virtual sources.

    mod mirror id  0|1 [alternate]  0  3 red green blue

A mirror reflects every ray it shades into the mirror direction with the material colour
(times the pattern colour) as coefficient, on flat and curved surfaces alike. What one hit
does, in m_mirror's order:
* with an alternate material (the string argument), rays that are not part of the direct
  calculation through this mirror see the alternate instead (``void``: the ray goes on
  unchanged) -- except ambient and sampled-specular rays hitting the front, which see the
  mirror (Radiance's "avoid double-counting": the virtual sources stand for the mirror in
  the direct calculation, the indirect rays find the mirror itself);
* a shadow ray aimed at a real source stops here: the light a mirror relays toward a point
  is the virtual sources' business;
* the back is black (with -bv- it is not there: the ray goes on);
* the reflected ray uses the normal perturbed by textures unless the ray is an ambient one,
  and the geometric normal when there is no texture or the perturbed reflection would go
  into the surface.

Radiance also turns flat mirrors (polygons and rings) into virtual light sources when -dr
is above 0 (virtuals.c: markvirtuals, mir_proj), so that sources seen in the mirror light
the scene. pyrad does not make virtual sources yet: a flat mirror with -dr above 0 is
refused naming the mirror, never rendered without them. Curved mirrors make none in
Radiance either ("secondary sources not supported"), which pyrad reports the same way.
"""

from __future__ import annotations

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading, raynormal
from pyrad.render.rays import AMBIENT, REFLECTED, SHADOW, SPECULAR, TRANS
from pyrad.scene.chains import VOID, find_material
from pyrad.scene.types import implements

FTINY = 1e-6
VOIDID = "void"
# Surfaces Radiance can project a virtual source through (those with a getpleq function:
# faces and rings, src/rt/srcsupp.c); a mirror on any other surface relays nothing.
VIRTUAL_SOURCE_SURFACES = ("polygon", "ring")


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


@implements("mirror")
class Mirror:
    """mirror (3 reals: red green blue; optionally 1 string: the alternate material)."""

    def __init__(self, record, ctx: ShadingContext):
        self.record = record
        if len(record.reals) != 3 or len(record.strings) > 1:
            raise SceneError(f"mirror '{record.name}': bad number of arguments (needs 3 "
                             f"reals red green blue and at most 1 string; got "
                             f"{len(record.reals)} reals, {len(record.strings)} strings)",
                             record.file, record.line)
        self.color = np.asarray(record.reals, np.float64)
        self.has_alternate = bool(record.strings)
        self.alternate = VOID
        if self.has_alternate and record.strings[0] != VOIDID:
            self.alternate = record.refs.get(0, VOID)
        if self.has_alternate and record.modifier != VOID:
            # Radiance applies the mirror's own patterns (raytexture) only after choosing
            # the alternate, so alternate rays never see them; pyrad's integrator applies a
            # material's patterns before the material shades, which cannot be undone here.
            raise SceneError(f"mirror '{record.name}': an alternate material together with "
                             f"patterns or textures of the mirror's own "
                             f"('{ctx.scene.modifiers[record.modifier].name}') is not "
                             "supported yet", record.file, record.line)
        self._check_virtual_sources(ctx)

    # ----- virtual sources (-dr) ----------------------------------------------------------

    def _check_virtual_sources(self, ctx: ShadingContext) -> None:
        """Refuse -dr above 0 when Radiance would make virtual sources from this mirror;
        warn, as Radiance does, for its surfaces that cannot make any."""
        relays = ctx.params.direct_relays
        if relays <= 0:
            return
        flat, curved = self._surfaces(ctx)
        record = self.record
        if flat:
            raise SceneError(f"mirror '{record.name}': virtual light sources from mirrors "
                             f"are not implemented yet (-dr {relays} asks for them; "
                             f"{len(flat)} flat surface(s) such as "
                             f"'{ctx.scene.surface_name(flat[0])}' would relay sources); "
                             "render with -dr 0", record.file, record.line)
        if curved:
            warn(f"mirror '{record.name}': secondary sources not supported on "
                 f"{len(curved)} curved surface(s) such as "
                 f"'{ctx.scene.surface_name(curved[0])}' (Radiance makes virtual sources "
                 "from polygons and rings only)")

    def _surfaces(self, ctx: ShadingContext) -> tuple[list[int], list[int]]:
        """The scene's surfaces whose material (Radiance's vsmaterial: an illum's alternate
        counts) is this mirror, split into (those that relay sources, the others)."""
        from pyrad.scene.compiled import SURFACE_TYPES     # the compiled-scene format
        scene = ctx.scene
        modifiers = scene.modifiers
        me = next(i for i, m in enumerate(modifiers) if m is self.record)
        uses = np.zeros(len(modifiers) + 1, bool)           # last entry: void
        for index in range(len(modifiers)):
            uses[index] = _virtual_source_material(modifiers, index) == me
        surface_modifier = np.asarray(scene.arrays["surface_modifier"])
        mine = np.flatnonzero(uses[np.where(surface_modifier >= 0, surface_modifier, -1)])
        kinds = np.asarray(scene.arrays["surface_type"])[mine]
        flat = [int(s) for s, k in zip(mine, kinds)
                if SURFACE_TYPES[int(k)] in VIRTUAL_SOURCE_SURFACES]
        curved = [int(s) for s in mine if int(s) not in set(flat)]
        return flat, curved

    # ----- shading --------------------------------------------------------------------------

    def shade(self, ctx: ShadingContext, shading: Shading) -> None:
        if self.has_alternate:
            alternate = ~self._sees_mirror(shading)
            if alternate.any():
                self._shade_alternate(ctx, shading.subset(alternate))
                if alternate.all():
                    return
                shading = shading.subset(~alternate)
        # no virtual sources: every ray aimed at a source is one Radiance's m_mirror calls
        # "bad source ray" and stops (a shadow ray always carries its source there)
        aimed = (shading.rays.source >= 0) | ((shading.rays.crtype & SHADOW) != 0)
        back = shading.rod < 0.0
        if not ctx.params.back_visible and (back & ~aimed).any():
            passing = shading.subset(back & ~aimed)
            ctx.spawn(passing, TRANS, passing.direction, np.ones((len(passing), 3)))
        front = ~aimed & ~back
        if front.any():
            self._reflect(ctx, shading.subset(front))

    def _sees_mirror(self, shading: Shading) -> np.ndarray:
        """Rows that see the mirror despite an alternate material: ambient or specular
        sampling rays on its front (no ray is a relay through a virtual source here)."""
        indirect = (shading.rays.crtype & np.uint8(AMBIENT | SPECULAR)) != 0
        return indirect & (shading.rod > 0.0)

    def _shade_alternate(self, ctx: ShadingContext, shading: Shading) -> None:
        if self.alternate == VOID:
            ctx.spawn(shading, TRANS, shading.direction, np.ones((len(shading), 3)))
        else:
            ctx.shade_with_modifier(shading, self.alternate)

    def _reflect(self, ctx: ShadingContext, shading: Shading) -> None:
        """The mirror ray, coefficient colour x pattern colour."""
        rod = shading.rod
        geometric = shading.direction + 2.0 * rod[:, None] * shading.normal
        direction = geometric
        textured = (np.einsum("ij,ij->i", shading.pert, shading.pert) > FTINY * FTINY) & \
            ((shading.rays.crtype & AMBIENT) == 0)          # ambient rays ignore textures
        if textured.any():
            pnorm, pdot, _ = raynormal(shading.normal, shading.pert, shading.direction, rod,
                                       self.record)
            perturbed = shading.direction + 2.0 * pdot[:, None] * pnorm
            # a perturbed reflection into the surface falls back to the geometric one
            use = textured & (_dot(perturbed, shading.normal) > FTINY)
            direction = np.where(use[:, None], perturbed, geometric)
        direction = direction / np.linalg.norm(direction, axis=1, keepdims=True)
        ctx.spawn(shading, REFLECTED, direction, self.color * shading.pcol)


def _virtual_source_material(modifiers, index: int) -> int:
    """Radiance's vsmaterial(): the first material from ``index`` toward void, or for an
    illum with an alternate, the alternate itself."""
    material = find_material(modifiers, index)
    if material < 0:
        return VOID
    record = modifiers[material]
    if record.type == "illum" and record.strings and record.strings[0] != VOIDID:
        return record.refs.get(0, VOID)
    return material
