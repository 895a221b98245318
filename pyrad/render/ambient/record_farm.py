"""New ambient records' hemispheres sampled in chunks, by rpict's worker processes when it has
them (pyrad.render.pixel_farm).

With a cache the pixels stay in one process (each value depends on the records made before
it). But with -ab 1, as in the tutorial's image-based lighting, a record's hemisphere rays are
at the last bounce: what they hit gets the -av value, never the cache, so the hemispheres of a
batch of new records can be sampled anywhere, and that sampling is most of such a render's
time. -aw is the exception: its default value averages the records the cache holds.

The picture must not depend on the number of workers, so whenever the hemispheres could go to
workers they are sampled the same way, workers or not: each batch of records is cut into
chunks by its size alone (as many as ``pixel_farm.chunk_bounds`` makes; of P chunks, chunk j
takes records j, j + P, j + 2P, ...), chunk k numbered in the order the engine makes them is
sampled with the random stream (seed, k, 3) and the light sources' shadow-test statistics
(-dc) started afresh, and in this process the render's own generator, statistics and ambient
level are put back afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.render.interaction import Shading
from pyrad.render.ambient.sampling import HemisphereResult, sample_hemispheres
from pyrad.render.pixel_farm import chunk_bounds

RECORDS_PER_CHUNK = 2048         # the most hemispheres sampled as one chunk
MIN_RECORDS_PER_CHUNK = 8        # below twice this a batch is one chunk (see MIN_CHUNK_PIXELS)
STREAM = 3                       # random streams (seed, k, 3): apart from the pixels' 1 and 2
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
    saved = ctx.rng
    ctx.rng = np.random.default_rng([int(seed), index, STREAM])
    try:
        with ctx.sources.fresh_statistics():
            return sample_records(ctx, request)
    finally:
        ctx.rng = saved


def sample_records(ctx, request: HemisphereRequest) -> HemisphereResult:
    """sample_hemispheres for new records, inside the ambient level of their samples."""
    engine = ctx.ambient
    level = engine.level
    engine.level = request.level + 1
    try:
        return sample_hemispheres(ctx, request.shading, request.normal, request.rcol,
                                  request.weight, cached=True, minarad=request.minarad,
                                  maxarad=request.maxarad, scene_size=request.scene_size)
    finally:
        engine.level = level


class RecordSampler:
    """The engine's way of sampling new records' hemispheres: in numbered chunks (to the
    workers of ``farm`` if there is one) when they leave the cache alone, else directly."""

    def __init__(self, ctx, farm=None):
        self.ctx = ctx
        self.farm = farm
        self.chunked = hemispheres_leave_cache_alone(ctx.params)
        self.next_chunk = 0

    def __call__(self, request: HemisphereRequest) -> HemisphereResult:
        if not self.chunked:
            return sample_records(self.ctx, request)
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
        if self.farm is not None:
            parts = [answer[0] for answer in
                     self.farm.collect_tasks(self.farm.submit_tasks("hemispheres", tasks))]
        else:
            seed = self.ctx.params.seed
            parts = [sample_chunk(self.ctx, seed, index, part) for index, part in tasks]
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
