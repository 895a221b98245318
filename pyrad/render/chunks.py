"""Work cut into numbered chunks, each with random streams of its own.

A picture must never depend on how many processes render it. So whatever could be done by
another process (a chunk of pixel samples, a chunk of new ambient records' hemispheres) is cut
by its size alone (``chunk_bounds``), numbered in the order it is made, and done with random
generators seeded from (seed, chunk number, stream): the same numbers wherever it runs. The
streams are named here, and only here is the integrator's generator swapped for a chunk's.
"""

from __future__ import annotations

import contextlib
from typing import Protocol

import numpy as np

CHUNK_PIXELS = 1 << 16        # the most pixel samples traced as one chunk
# Below twice this a request is one chunk. The adaptive sampler's later subdivision levels
# ask for a few hundred pixels at a time, and the main process waits for each: in two chunks
# both workers take part.
MIN_CHUNK_PIXELS = 1 << 8

# The random streams of a chunk: (seed, chunk, stream).
PIXEL_SHADING = 1         # the integrator's generator while a chunk of pixels is traced
PIXEL_JITTER = 2          # the pixel positions' jitter (-pj)
RECORD_HEMISPHERES = 3    # a chunk of new ambient records' hemispheres
DEFERRED_AMBIENT = 4      # the ambient light of a request's pixels, added afterwards


def chunk_bounds(n: int, largest: int = CHUNK_PIXELS, smallest: int = MIN_CHUNK_PIXELS
                 ) -> list[int]:
    """Where a request of n samples is cut: into ceil(n / largest) chunks, and into two when
    it is big enough to share (2 x smallest). Fixed by n alone, never by the number of
    workers."""
    pieces = max(-(-n // largest), min(2, n // smallest), 1)
    return [n * i // pieces for i in range(pieces + 1)]


def stream(seed: int, chunk: int, kind: int) -> np.random.Generator:
    """The generator of chunk ``chunk``'s stream ``kind``."""
    return np.random.default_rng([int(seed), chunk, kind])


@contextlib.contextmanager
def drawing_from(ctx, rng: np.random.Generator):
    """The integrator ``ctx`` draws from ``rng`` for a while; its own generator is put back."""
    saved = ctx.rng
    ctx.rng = rng
    try:
        yield
    finally:
        ctx.rng = saved


class Executor(Protocol):
    """Something that does numbered tasks, here or elsewhere (pyrad.render.parallel): tasks
    (chunk number, arguments) of one kind are submitted together and their answers collected
    in the order given."""

    def submit_tasks(self, kind: str, tasks: list[tuple[int, object]]): ...

    def collect_tasks(self, ticket) -> list[tuple]: ...
