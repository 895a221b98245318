"""--diffuse-preview sh|voronoi: the ambient light of diffuse hits from the environment's
precomputed diffuse data instead of sampling the environment (Khoury 2009, section 3.2's
real-time diffuse rendering, in an offline renderer).

Under the preview, every diffuse hit the ambient calculation would compute (-ab 1 or more, not
excluded by -ae/-ai) gets coef x E(point, normal) / pi, E the irradiance the environment gives
a surface with that normal at that point, as if nothing in the scene stood between the point
and the environment: no occlusion, no interreflection (so no shadows, no colour bleeding; a
point under a table is lit as in the open). No hemisphere is sampled and no ambient record is
made; -aa -ar -ad -as do nothing, -af is refused. Direct light from sources is unchanged.

The environment qualifies when the glows on distant sources (what ambient rays can see; a
`light` on a distant source, a sun, is the direct calculation's, not the ambient's) are one
360-degree source whose modifier chain is one pattern declaring EnvironmentIrradiance (the
probeseq pattern) under a glow: its irradiance times the glow's colour. Anything else is a
UsageError naming the reason, never a silent fallback to the full calculation.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.errors import UsageError
from pyrad.render.context import EnvironmentIrradiance

FULL_SPHERE = 4 * math.pi * (1 - 1e-9)


class GlowIrradiance:
    """A glow's colour times its pattern's irradiance: the IrradianceProvider of the preview."""

    def __init__(self, colour, pattern: EnvironmentIrradiance, mode: str):
        self.colour = np.asarray(colour, np.float64)
        self.pattern = pattern
        self.mode = mode

    def irradiance(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        return self.colour * self.pattern.irradiance(points, normals, self.mode)


def find_environment_irradiance(ctx, mode: str) -> GlowIrradiance:
    """The preview's provider for the scene of ``ctx`` (a RenderContext), or a UsageError."""
    scene = ctx.scene
    glows = [s for s in ctx.sources.sources if s.kind == "source"
             and scene.modifiers[s.material].type == "glow"]
    if len(glows) != 1:
        raise UsageError(f"--diffuse-preview {mode}: the environment must be one glow on a "
                         f"distant source, found {len(glows)}")
    source = glows[0]
    glow = scene.modifiers[source.material]
    if source.solid_angle < FULL_SPHERE:
        raise UsageError(f"--diffuse-preview {mode}: the environment '{glow.name}' must cover "
                         "every direction (a source of 360 degrees)")
    chain = ctx.chain(int(scene.arrays["surface_modifier"][source.surface]))
    models = [ctx.model(index) for index in chain.patterns]
    if len(models) != 1 or not isinstance(models[0], EnvironmentIrradiance):
        raise UsageError(f"--diffuse-preview {mode}: the environment '{glow.name}' must be "
                         "lit by one pattern with diffuse data (probeseq), found "
                         + (", ".join(scene.modifiers[i].type for i in chain.patterns)
                            or "none"))
    return GlowIrradiance(glow.reals[:3], models[0], mode)
