"""What a worker does with a task, and what this process does with the same task itself.

A task is (kind, chunk number, arguments): "pixels", (x, y) traces a chunk of pixel samples
with the chunk's random streams (pyrad.render.chunks) and the light sources' shadow-test
statistics (-dc) started afresh; "hemispheres", a request samples a chunk of new ambient
records' hemispheres (pyrad.render.ambient.new_records). A worker's answer and this process's
answer to the same task are the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.errors import PyradError
from pyrad.render.ambient.new_records import HEMISPHERES, sample_chunk
from pyrad.render.chunks import PIXEL_JITTER, PIXEL_SHADING, drawing_from, stream
from pyrad.render.parallel.deferred import trace_deferred
from pyrad.render.progress import NULL_METER

PIXELS = "pixels"


def for_worker_process(ctx):
    """The integrator ``ctx`` as a worker process forked from it uses it: its tracer uses one
    thread, the other workers have the other cores; the -af file is the parent's alone (a
    worker's hemisphere samples make no records), and so are progress reports."""
    ctx.tracer.threads = 1
    ctx.params.ambient_file = None
    ctx.meter = NULL_METER              # the parent reports
    return ctx


@dataclass
class PictureRecipe:
    """What makes a picture's ChunkTracer from an integrator: the view, the size and the
    options the pixels are traced with (rpict's, or the API's)."""

    view: object                # a pyrad.render.view.View
    hres: int
    vres: int
    jitter: float
    want_distance: bool
    seed: int
    defer_ambient: bool

    def chunk_tracer(self, ctx, warn=None) -> "ChunkTracer":
        from pyrad.render.picture_sampler import PixelTracer
        pixels = PixelTracer(ctx, self.view.prepared(), self.hres, self.vres, self.jitter,
                             want_distance=self.want_distance, warn=warn)
        return ChunkTracer(ctx, pixels, self.seed, defer_ambient=self.defer_ambient)


@dataclass
class WorkerStart:
    """Everything a worker started afresh (not forked: forkserver or spawn) needs, passed to
    it explicitly and pickled: the scene, the render options and the picture. Called in the
    worker, it builds the integrator as the parent built its own (RenderContext, then
    for_worker_process) and the picture's ChunkTracer: the same numbers as a forked worker's."""

    scene: object               # a pyrad.scene.compiled.Scene
    params: object              # a pyrad.render.params.RenderParams, as the parent's was given
    recipe: PictureRecipe
    warnings: bool = True

    def __call__(self) -> "ChunkTracer":
        from pyrad.diagnostics import set_warnings_enabled, warn
        from pyrad.render.integrator import RenderContext
        set_warnings_enabled(self.warnings)
        ctx = for_worker_process(RenderContext(self.scene, self.params.copy()))
        return self.recipe.chunk_tracer(ctx, warn)


class ChunkTracer:
    """Does the tasks of a picture: ``run(kind, index, args)`` -> (answer, rays traced)."""

    def __init__(self, ctx, pixels, seed: int, defer_ambient: bool = False):
        self.ctx = ctx
        self.pixels = pixels            # a PixelTracer: (x, y) -> (rgb, distance)
        self.seed = int(seed)
        # pixels answered as (rgb, distance, ambient requests) without their ambient light
        # (deferred.py)
        self.defer_ambient = defer_ambient

    def run(self, kind: str, index: int, args) -> tuple[tuple, int]:
        """(the task's answer, the rays it traced)."""
        before = self.ctx.ray_count
        if kind == PIXELS:
            answer = self._pixels(index, *args)
        elif kind == HEMISPHERES:
            answer = (sample_chunk(self.ctx, self.seed, index, args),)
        else:
            raise PyradError(f"internal error: unknown worker task {kind!r}")
        return answer, self.ctx.ray_count - before

    def _pixels(self, index: int, x: np.ndarray, y: np.ndarray):
        self.pixels.rng = stream(self.seed, index, PIXEL_JITTER)
        self.ctx.sources.reset_statistics()
        with drawing_from(self.ctx, stream(self.seed, index, PIXEL_SHADING)):
            if self.defer_ambient:
                return trace_deferred(self.ctx, self.pixels, x, y)
            return self.pixels(x, y)
