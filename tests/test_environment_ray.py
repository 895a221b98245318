"""The environment lookup receives the ray: a pattern on a distant source sees where each ray
left from (the point being lit) and its direction, in the pattern's own coordinates, while the
.cal variables keep Radiance's P = 0 there."""

from __future__ import annotations

import numpy as np

from pyrad.patterns.calenv import environment_ray, ray_variables
from pyrad.patterns.func import ColorFunc
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.plugins import load_implementations
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text
from pyrad.scene.types import TYPES

SKY = """
void colorfunc sky 8 1 1 1 . -t 1 2 3
0
0
sky glow sky_glow 0 0 4 1 1 1 0
sky_glow source everywhere 0 0 4 0 0 1 360
"""


class RecordingEnvironment(ColorFunc):
    """A colorfunc stand-in that keeps what its environment lookup received."""

    seen: list = []

    def apply(self, ctx, shading):
        RecordingEnvironment.seen.append((environment_ray(shading, self.frame),
                                          ray_variables(shading, self.frame)))
        super().apply(ctx, shading)


def test_a_pattern_on_a_distant_source_sees_each_rays_origin(monkeypatch):
    load_implementations()
    monkeypatch.setattr(TYPES["colorfunc"], "impl", RecordingEnvironment)
    RecordingEnvironment.seen = []
    rng = np.random.default_rng(3)
    origin = rng.uniform(-5, 5, (50, 3))
    direction = rng.normal(size=(50, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    ctx = RenderContext(compile_scene(read_scene_text(SKY, "sky.rad")), RenderParams.for_rtrace())
    ctx.trace(RayBatch.primary(origin, direction), slots=50)
    (seen_origin, seen_direction), variables = RecordingEnvironment.seen[0]
    order = np.lexsort(seen_origin.T)
    expected = np.lexsort((origin - [1, 2, 3]).T)      # -t 1 2 3: function space = world - t
    assert np.allclose(seen_origin[order], (origin - [1, 2, 3])[expected])
    assert np.allclose(seen_direction[order], direction[expected])
    assert np.all(variables["Px"] == 0.0) and np.all(variables["T"] == 1e10)
