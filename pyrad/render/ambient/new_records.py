"""New ambient records' hemispheres, sampled in numbered chunks when they leave the cache alone.

With a cache every value depends on the records made before it. But with -ab 1, as in the
tutorial's image-based lighting, a record's hemisphere rays are at the last bounce: what they
hit gets the -av value, never the cache, so the hemispheres of a batch of new records can be
sampled anywhere, and that sampling is most of such a render's time. -aw is the exception: its
default value averages the records the cache holds.

So then each batch of records is cut into chunks by its size alone (as many as
``chunk_bounds`` makes; of P chunks, chunk j takes records j, j + P, j + 2P, ...); chunk k,
numbered in the order the engine makes them, is sampled with the random stream (seed, k,
RECORD_HEMISPHERES) and the light sources' shadow-test statistics (-dc) started afresh. The
chunks are done by an executor when the engine is given one (rpict's worker processes,
pyrad.render.parallel), else here, with the same numbers either way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.render.ambient.sampling import HemisphereResult
from pyrad.render.chunks import RECORD_HEMISPHERES, Executor, chunk_bounds, drawing_from, stream
from pyrad.render.interaction import Shading
from pyrad.render.progress import NULL_METER

RECORDS_PER_CHUNK = 2048         # the most hemispheres sampled as one chunk
MIN_RECORDS_PER_CHUNK = 8        # below twice this a batch is one chunk (see MIN_CHUNK_PIXELS)
HEMISPHERES = "hemispheres"      # the executor's name for these tasks
FTINY = 1e-6


def hemispheres_leave_cache_alone(params) -> bool:
    """Whether records' hemisphere rays never read or write the cache: records are made at
    level 0 only and their samples are at the last bounce (-ab 1), and -aw is off."""
    return (params.ambient_bounces == 1 and params.ambient_accuracy > FTINY
            and params.ambient_value_weight <= 0)


@dataclass
class HemisphereRequest:
    """sample_hemispheres' arguments for new records (cached=True) at ambient ``level``."""

    shading: Shading
    normal: np.ndarray
    rcol: np.ndarray
    weight: np.ndarray
    level: int
    minarad: float
    maxarad: float
    scene_size: float

    def subset(self, part) -> "HemisphereRequest":
        """The requests of the rows ``part`` (a slice or an index array)."""
        return HemisphereRequest(self.shading.subset(part),
                                 self.normal[part], self.rcol[part], self.weight[part],
                                 self.level, self.minarad, self.maxarad, self.scene_size)


def sample_chunk(ctx, seed: int, index: int, request: HemisphereRequest) -> HemisphereResult:
    """Chunk ``index``'s hemispheres with its own random stream and fresh source statistics
    (in a worker or here; this process's own state is put back)."""
    with drawing_from(ctx, stream(seed, index, RECORD_HEMISPHERES)), \
            ctx.sources.fresh_statistics():
        return ctx.ambient.sample_new_records(request)


class ChunkedRecords:
    """The engine's sampler of new records' hemispheres when they leave the cache alone:
    numbered chunks, done by ``executor`` (see ``run_with``) or here."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.executor: Executor | None = None
        self.next_chunk = 0

    def run_with(self, executor: Executor | None) -> None:
        self.executor = executor

    def __call__(self, request: HemisphereRequest) -> HemisphereResult:
        n = len(request.normal)
        pieces = len(chunk_bounds(n, RECORDS_PER_CHUNK, MIN_RECORDS_PER_CHUNK)) - 1
        # Chunk k takes every pieces-th record from k, not a run of neighbours: records
        # come in picture order, and a run of them can all see the glass (deep specular
        # paths, several times the cost of the next run): measured at IBL 400x400, one
        # worker was busy 17.6 s and the other 9.6 s with runs.
        rows = [np.arange(k, n, pieces) for k in range(pieces)]
        tasks = [(self.next_chunk + k, request.subset(part) if pieces > 1 else request)
                 for k, part in enumerate(rows)]
        self.next_chunk += len(tasks)
        if self.executor is not None:
            answers = self.executor.collect_tasks(self.executor.submit_tasks(HEMISPHERES, tasks))
            parts = [answer[0] for answer in answers]
        else:
            seed = self.ctx.params.seed
            parts = []
            meter = getattr(self.ctx, "meter", NULL_METER)
            with meter.phase(len(tasks)) as phase:
                for index, part in tasks:
                    parts.append(sample_chunk(self.ctx, seed, index, part))
                    phase.done += 1
        return join_results(parts, rows)


def join_results(parts: list[HemisphereResult], rows: list[np.ndarray]) -> HemisphereResult:
    """The chunks' results put back in the order of the rows they were given."""
    if len(parts) == 1:
        return parts[0]
    order = np.concatenate(rows)

    def joined(name):
        values = np.concatenate([getattr(p, name) for p in parts])
        out = np.empty_like(values)
        out[order] = values
        return out
    return HemisphereResult(*(joined(name) for name in HemisphereResult.__dataclass_fields__))
