"""rpict's pixels traced without their ambient light, which this process then adds.

With -ab 1 and the irradiance cache (the tutorial's image-based lighting) the records'
hemispheres go to worker processes (pyrad.render.ambient.new_records), but the cache and every
lookup in it stay in this process: each value depends on the records made before it. The
pixels' own rays (eye rays, the glass and mirror paths they start, their light source tests)
need no cache until the very end of their work list, where the diffuse hits they reached ask
for their ambient light all together. So the workers trace the pixels and keep those requests
instead of computing them (AmbientEngine.deferring); this process computes the requests of
all the chunks of a sampler's request at once and adds their light to the pixels. Before, the
pixels were traced here while the workers waited.

The same is done without workers (a LocalFarm), so the picture does not depend on their
number: each pixel chunk has its random streams, and the ambient calculation of a request runs
with the stream (seed, its first chunk, DEFERRED_AMBIENT).
"""

from __future__ import annotations

import numpy as np

from pyrad.render.ambient import concatenate_requests
from pyrad.render.ambient.new_records import hemispheres_leave_cache_alone
from pyrad.render.chunks import DEFERRED_AMBIENT, drawing_from, stream
from pyrad.render.integrator import add_to_slots

# A request's progress (pyrad.render.progress): its pixel chunks count for this share, the
# ambient light computed here for the rest (IBL 200x200: 0.1-0.3 s against 1-4 s).
PIXEL_SHARE, AMBIENT_SHARE = 1, 9


def shares_ambient_cache(params) -> bool:
    return params.ambient_bounces != 0 and params.ambient_accuracy > 0


def defers_ambient(params) -> bool:
    """Whether rpict's pixels are traced with their ambient requests deferred: a shared
    cache (-ab with -aa > 0) whose records' hemispheres leave it alone (-ab 1, no -aw)."""
    return shares_ambient_cache(params) and hemispheres_leave_cache_alone(params)


def trace_deferred(ctx, pixels, x: np.ndarray, y: np.ndarray):
    """A chunk of pixel samples traced by ``pixels`` (a PixelTracer) with the ambient
    requests kept: (rgb without their light, distance, requests), requests None or
    (shading, coef, normal) whose rays' slots are the samples' rows."""
    with ctx.ambient.deferring() as parts:
        rgb, distance = pixels.trace(x, y)
    return rgb, distance, concatenate_requests(parts) if parts else None


class DeferredAmbientSampler:
    """render_rows' sampler: pixel chunks traced by ``farm`` with their ambient requests
    deferred (ChunkTracer with defer_ambient), the requests computed here with ``ctx``'s
    cache, the non-finite values replaced by ``pixels`` (a PixelTracer) at the end."""

    def __init__(self, ctx, farm, pixels):
        self.ctx, self.farm, self.pixels = ctx, farm, pixels

    def submit(self, x: np.ndarray, y: np.ndarray):
        return self.farm.submit(x, y)

    def collect(self, ticket) -> tuple[np.ndarray, np.ndarray]:
        meter = self.ctx.meter
        # progress: the pixels' own rays are the small part, their ambient light the rest
        with meter.phase(PIXEL_SHARE + AMBIENT_SHARE) as phase:
            with meter.phase(1, weight=PIXEL_SHARE):
                answers = self.farm.collect_tasks(ticket)
            phase.done = PIXEL_SHARE
            return self._finish(answers, ticket)

    def _finish(self, answers, ticket) -> tuple[np.ndarray, np.ndarray]:
        rgb = np.concatenate([a[0] for a in answers])
        distance = np.concatenate([a[1] for a in answers])
        offset, requests, rows = 0, [], []
        for chunk_rgb, _, request in answers:
            if request is not None:
                requests.append(request)
                rows.append(request[0].rays.slot + offset)  # the chunk's rows -> the request's
            offset += len(chunk_rgb)
        if requests:
            with self.ctx.meter.phase(1, weight=AMBIENT_SHARE):
                self._add_ambient(rgb, requests, np.concatenate(rows), ticket.tasks[0][0])
        return self.pixels.finite(rgb), distance

    def __call__(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.collect(self.submit(x, y))

    def _add_ambient(self, rgb: np.ndarray, requests, rows: np.ndarray,
                     first_chunk: int) -> None:
        shading, coef, normal = concatenate_requests(requests)
        ctx = self.ctx
        with drawing_from(ctx, stream(ctx.params.seed, first_chunk, DEFERRED_AMBIENT)):
            value = ctx.ambient.compute(shading, coef, normal)
        add_to_slots(rgb, rows, shading.rays.coef * value)
