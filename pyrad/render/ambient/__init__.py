"""The ambient (indirect diffuse) calculation: Radiance 6's multambient(), over batches.

``AmbientEngine(ctx).multambient(shading, coef, normal)`` returns the ambient light (N,3)
leaving a batch of diffuse hits for material coefficients ``coef`` and (perturbed) normals
``normal``. What Radiance's multambient() decides per ray is decided here per row:

* no calculation (-ad 0, the -ab bound reached: a value <= 0 never computes, the ambient
  recursion depth counts the hemisphere evaluations we are inside of; the surface's modifier
  excluded by -ae/-aE or missing from -ai/-aI): the -av value, or with -aw N a log-average of
  it (weight N) and the records' values (each weight 1, darkened by AVGREFL);
* --diffuse-preview (pyrad only): no calculation either, but coef E / pi with E the
  environment's irradiance from its precomputed diffuse data (ctx.environment_irradiance,
  pyrad.render.diffuse_preview): no sampling, no occlusion;
* -aa 0: every value is computed (samp_hemi with the coefficient itself, divisions reduced
  with the ray's weight), and on textured surfaces scaled by the rotational gradient;
* otherwise the cache is searched (cache.AmbientCache.lookup); rows it covers interpolate;
  the others get new records: a subset chosen by spatial hashing (one per cell and normal
  direction, cells halving each round from FIRST_CELL x the largest radius x -aa) is sampled
  together, its records stored, and the remaining rows searched again, until every row has
  a value.
  A row that made a record uses that record's value (extrapolated to its perturbed normal),
  as Radiance's makeambient() returns it.

Rows that need the calculation are gathered per work list (RenderContext.gather): the materials
get zeros back, and when the work list has no rays left all its rows (of every material group
and step) are computed as one batch and their light added to the rays' sums; inside
``deferring()`` they are kept for the caller to compute later instead. Hemispheres are
sampled in pieces of at most MAX_SAMPLE_RAYS first samples; their sample rays are traced once
and shaded, hits and misses together, by RenderContext.evaluate_traced. New records'
hemispheres that leave the cache alone are sampled in numbered chunks (new_records.py), which
an executor given with ``run_record_chunks_with`` may do elsewhere.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from pyrad.render.ambient.ambfile import attach_ambient_file, save_records
from pyrad.render.ambient.cache import AmbientCache
from pyrad.render.ambient.new_records import (ChunkedRecords, HemisphereRequest,
                                              hemispheres_leave_cache_alone)
from pyrad.render.ambient.records import AVGREFL, AmbientRecords
from pyrad.render.ambient.sampling import MINADIV, pbright, sample_hemispheres
from pyrad.render.interaction import Shading
from pyrad.render.progress import NULL_METER

FTINY = 1e-6
MAX_ROUNDS = 40
NEARLY_ALL = 0.9    # a round whose spread picks this share of the pending rows takes them all
# The first round's cells: this x the largest record radius x -aa, halving each round. Measured
# at the tutorial's IBL 800x800: 1 made 104,510 records (42.2M rays), 2 made 100,119 (39.9M),
# Radiance 97,904 (38.4M); RMS against the converged reference 0.0657, 0.0655, Radiance 0.0656.
FIRST_CELL = 2.0
MAX_SAMPLE_RAYS = 1 << 19   # first sample rays traced at once (bounds memory): 4096 x -ad 128


class AmbientEngine:
    def __init__(self, ctx):
        self.ctx = ctx
        self.params = ctx.params
        self.cache = AmbientCache(ctx.scene, ctx.params)
        self._limit_reach(ctx.environment_variation())
        # -af: the ambient file's records join the cache (pyrad.render.ambient.ambfile)
        self.ambient_file = attach_ambient_file(ctx, self.cache)
        self.level = 0                  # Radiance's static rdepth in multambient
        self.gathered = True            # requests of a work list computed together
        self._deferred: list | None = None      # see deferring()
        self._listed = None
        self._chunked_records = (ChunkedRecords(ctx) if hemispheres_leave_cache_alone(ctx.params)
                                 else None)
        self.sample_records = self._chunked_records or self.sample_new_records

    def _limit_reach(self, variation: float | None) -> None:
        """Radiance sizes a record by the distances its hemisphere's rays travel: rays that
        leave the scene see an environment that is the same everywhere, so records on open
        surfaces get the largest radius. An environment that changes over ``variation`` (a
        probe sequence's spacing) would be smeared: a record reaches radius x -aa, so the
        radius is kept below variation / -aa."""
        accuracy = self.params.ambient_accuracy
        if variation is None or accuracy <= FTINY:
            return
        self.cache.maxarad = max(min(self.cache.maxarad, variation / accuracy),
                                 self.cache.minarad)

    def run_record_chunks_with(self, executor) -> None:
        """New records' hemispheres, when they are sampled in chunks, are done by
        ``executor`` (a pyrad.render.chunks.Executor) from now on."""
        if self._chunked_records is not None:
            self._chunked_records.run_with(executor)

    @contextlib.contextmanager
    def deferring(self):
        """Within: the gathered requests are not computed but appended to the list this
        yields, as (shading, coef, normal), for the caller to compute with ``compute``."""
        self._deferred = []
        try:
            yield self._deferred
        finally:
            self._deferred = None

    def answer_gathered(self, shading: Shading, coef: np.ndarray, normal: np.ndarray) -> None:
        """A work list's gathered requests: their light added to the rays' sums now, or
        kept while ``deferring()``."""
        if self._deferred is not None:
            self._deferred.append((shading, coef, normal))
            return
        self.ctx.add(shading, self.compute(shading, coef, normal))

    def sample_new_records(self, request: HemisphereRequest):
        """sample_hemispheres for new records, inside the ambient level of their samples."""
        level = self.level
        self.level = request.level + 1
        try:
            return sample_hemispheres(self.ctx, request.shading, request.normal, request.rcol,
                                      request.weight, cached=True, minarad=request.minarad,
                                      maxarad=request.maxarad, scene_size=request.scene_size)
        finally:
            self.level = level

    # ----- the entry --------------------------------------------------------------------------

    def multambient(self, shading: Shading, coef: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """The ambient light (N,3) for the rows; with ``gathered`` (the default) the rows that
        need the cache get zeros here and their light is added to the rays' sums when the
        work list has no rays left (RenderContext.gather), all such rows of the work list
        together: a few large batches of sample rays instead of one small batch per
        material group and step. Callers must only ctx.add() the value (the materials do)."""
        n = len(shading)
        coef = np.asarray(coef, np.float64).reshape(n, 3)
        normal = np.asarray(normal, np.float64).reshape(n, 3)
        compute = self._computes(shading)
        result = np.zeros((n, 3))
        todo = np.flatnonzero(compute)
        if len(todo) and self.params.diffuse_preview:
            result[todo] = self._preview(shading, todo, coef[todo], normal[todo])
            todo = todo[:0]
        gather = getattr(self.ctx, "gather", None) if self.gathered else None
        if len(todo) and gather is not None:
            gather(("ambient", id(self)), lambda: _GatheredRequests(self)).add(
                shading.subset(todo), coef[todo], normal[todo])
        elif len(todo):
            result[todo] = self.compute(shading.subset(todo), coef[todo], normal[todo])
        rest = ~compute
        if rest.any():
            result[rest] = self._default(coef[rest])
        return result

    def _preview(self, shading: Shading, rows, coef, normal) -> np.ndarray:
        """--diffuse-preview: coef E / pi from the environment's diffuse data, no sampling
        (pyrad.render.diffuse_preview). E is taken at the perturbed normal itself, which is
        on the side of the hemisphere the full calculation samples (sgn ron in _uncached)."""
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        unit = normal / np.where(length > 0, length, 1.0)
        provider = self.ctx.environment_irradiance()
        return coef * provider.irradiance(shading.point[rows], unit) * (1 / math.pi)

    def compute(self, shading: Shading, coef: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """The computed ambient light (N,3) of rows that need it: the cache (or with -aa 0
        every value sampled); rows whose hemisphere gives nothing get the -av default."""
        if self.params.ambient_accuracy <= FTINY:
            value, ok = np.zeros((len(shading), 3)), np.zeros(len(shading), bool)
            with self._meter().phase(len(shading)) as phase:
                for first in range(0, len(shading), self._chunk):     # bounded memory
                    part = slice(first, first + self._chunk)
                    value[part], ok[part] = self._uncached(shading.subset(part), coef[part],
                                                           normal[part])
                    phase.done = min(first + self._chunk, len(shading))
        else:
            value, ok = self._cached(shading, coef, normal)
        if not ok.all():
            value[~ok] = self._default(coef[~ok])
        return value

    def _meter(self):
        """Progress (pyrad.render.progress) of the outermost level only: a nested level's
        values are a piece of one of its values."""
        return getattr(self.ctx, "meter", NULL_METER) if self.level == 0 else NULL_METER

    def _computes(self, shading: Shading) -> np.ndarray:
        p = self.params
        n = len(shading)
        if p.ambient_divisions <= 0 or self.level >= p.ambient_bounces:
            return np.zeros(n, bool)
        if p.ambient_include is None:
            return np.ones(n, bool)
        surface = np.asarray(shading.surface)
        listed = np.zeros(n, bool)
        real = surface >= 0
        if real.any():
            mods = self.ctx.scene.arrays["surface_modifier"][surface[real]]
            listed[real] = self._listed_modifiers()[mods]
        return np.where(real, listed == bool(p.ambient_include), True)

    def _listed_modifiers(self) -> np.ndarray:
        if self._listed is None:
            names = set(self.params.ambient_list)
            self._listed = np.array([m.name in names for m in self.ctx.scene.modifiers]
                                    + [False], bool)
        return self._listed

    def _default(self, coef: np.ndarray) -> np.ndarray:
        """Radiance's dumbamb: -av, averaged with the records' values with -aw."""
        av = np.asarray(self.params.ambient_value, np.float64)
        vwt = self.params.ambient_value_weight
        count = self.cache.log_count
        if vwt <= 0 or count == 0:
            return coef * av
        log_absorb = math.log(1.0 - AVGREFL)
        lum = float(pbright(av))
        if lum > FTINY:
            d = (math.log(lum) * vwt + self.cache.log_sum + log_absorb * count) / (vwt + count)
            return coef * (math.exp(d) / lum) * av
        return coef * math.exp(self.cache.log_sum / count + log_absorb)

    @property
    def _chunk(self) -> int:
        """Hemispheres sampled at once: at most MAX_SAMPLE_RAYS first samples."""
        return max(1, MAX_SAMPLE_RAYS // max(self.params.ambient_divisions, MINADIV * MINADIV))

    # ----- -aa 0: every value computed ---------------------------------------------------------

    def _uncached(self, shading: Shading, coef, normal):
        ron = _oriented_normal(shading)
        rdot = np.einsum("ij,ij->i", normal, ron)
        sgn = np.where(rdot < 0, -1.0, 1.0)
        textured = sgn * rdot < 0.9999
        self.level += 1
        try:
            res = sample_hemispheres(self.ctx, shading, sgn[:, None] * ron, coef,
                                     shading.rays.weight * sgn, cached=False,
                                     want_dirgrad=textured, minarad=self.cache.minarad,
                                     maxarad=self.cache.maxarad, scene_size=self.cache.size)
        finally:
            self.level -= 1
        value = res.value.copy()
        apply = (res.status > 0) & textured
        if apply.any():
            v1 = np.cross(ron[apply], normal[apply])
            uv = res.uv[apply]
            dg = res.gdir[apply]
            d = 1.0 + sgn[apply] * np.einsum("ij,ij->i", v1, dg[:, :1] * uv[:, 0]
                                             + dg[:, 1:] * uv[:, 1])
            scale = np.where(d >= 0.05, d, 1.0)
            value[apply] *= scale[:, None]
        return value, res.status != 0

    # ----- the cache --------------------------------------------------------------------------

    def _cached(self, shading: Shading, coef, normal):
        n = len(shading)
        ron = _oriented_normal(shading)
        value = np.zeros((n, 3))
        ok = np.zeros(n, bool)
        pending = np.arange(n)
        cell = FIRST_CELL * self.cache.maxarad * self.cache.accuracy
        finest = self.cache.minarad * self.cache.accuracy * 0.5
        # progress: the rows with a value so far
        meter = self._meter()
        with meter.phase(n) as phase:
            return self._cached_rounds(shading, coef, normal, ron, value, ok, pending, cell,
                                       finest, phase, meter)

    def _cached_rounds(self, shading, coef, normal, ron, value, ok, pending, cell, finest,
                       phase, meter):
        weight = shading.rays.weight
        for _ in range(MAX_ROUNDS):
            acol, wsum = self.cache.lookup(self.ctx, shading.point[pending], ron[pending],
                                           normal[pending], weight[pending], self.level)
            covered = wsum > FTINY
            idx = pending[covered]
            value[idx] = coef[idx] * acol[covered] / wsum[covered, None]
            ok[idx] = True
            phase.done += len(idx)
            pending = pending[~covered]
            if not len(pending):
                break
            chosen = pending if cell <= finest else pending[
                self._spread(shading.point[pending], normal[pending], cell)]
            if len(chosen) >= NEARLY_ALL * len(pending):
                # the few rows left would cost a round of their own, whose fixed cost (a
                # work list of a dozen steps) is that of hundreds of records in this one
                chosen = pending
            for first in range(0, len(chosen), self._chunk):   # bounded memory
                part = chosen[first:first + self._chunk]
                with meter.phase(1, weight=len(part)):
                    made, made_ok = self._make_records(shading.subset(part), coef[part],
                                                       normal[part], ron[part])
                value[part[made_ok]] = made[made_ok]
                ok[part[made_ok]] = True
                phase.done += len(part)
            pending = np.setdiff1d(pending, chosen, assume_unique=True)
            if not len(pending):
                break
            cell *= 0.5
        return value, ok

    def _spread(self, points, normal, cell):
        """Positions (into ``points``) of one row per occupied (cell, dominant normal
        direction), picked at random."""
        order = self.ctx.rng.permutation(len(points))
        key_cells = np.floor((points[order] - self.cache.origin) / cell).astype(np.int64)
        axis = np.argmax(np.abs(normal[order]), axis=1)
        sign = np.take_along_axis(normal[order], axis[:, None], axis=1)[:, 0] > 0
        keys = np.column_stack([key_cells, axis * 2 + sign])
        _, first = np.unique(keys, axis=0, return_index=True)
        return order[np.sort(first)]

    def _make_records(self, shading: Shading, coef, normal, ron):
        """Radiance's makeambient() for a batch: value (N,3) (times coef) and success."""
        n = len(shading)
        level = self.level
        rdot = np.einsum("ij,ij->i", ron, normal)
        sgn = np.where(rdot < 0, -1.0, 1.0)
        weight = np.full(n, AVGREFL ** level)
        light = shading.rays.weight < 0.1 * weight
        weight[light] = 1.25 * shading.rays.weight[light]
        res = self.sample_records(HemisphereRequest(
            shading, sgn[:, None] * ron, np.full((n, 3), AVGREFL), weight * sgn, level,
            self.cache.minarad, self.cache.maxarad, self.cache.size))
        acol = res.value / AVGREFL
        store = (res.status > 0) & (res.radius[:, 0] > FTINY)
        s = np.flatnonzero(store)
        if len(s):
            rec = AmbientRecords(position=shading.point[s], normal=sgn[s, None] * ron[s],
                                 udir=res.uv[s, 0], level=np.full(len(s), level),
                                 weight=weight[s], radius=res.radius[s], gpos=res.gpos[s],
                                 gdir=res.gdir[s], corral=res.corral[s], value=acol[s])
            self.cache.add_records(rec)
            save_records(self.ambient_file, self.cache, rec)    # -af: appended, others' read
            # a textured row sees its record extrapolated to its perturbed normal
            tex = np.einsum("ij,ij->i", rec.normal, normal[s]) < 0.9999
            if tex.any():
                t = s[tex]
                r = rec.subset(tex)
                v1 = np.cross(r.normal, normal[t])
                vdir = r.vdir()
                d = 1.0 + np.einsum("ij,ij->i", v1, r.gdir[:, :1] * r.udir
                                    + r.gdir[:, 1:] * vdir)
                acol[t] *= np.clip(d, 0.05, 20.0)[:, None]
        return coef * acol, res.status != 0


def _oriented_normal(shading: Shading) -> np.ndarray:
    """The unperturbed normal turned toward the ray (Radiance's r->ron after flipsurface)."""
    flip = shading.rod < 0.0
    return np.where(flip[:, None], -shading.normal, shading.normal)


class _GatheredRequests:
    """The ambient requests of one work list (RenderContext.gather): computed as one batch
    when the work list has no rays left, their light added to the requesting rays' sums."""

    def __init__(self, engine: AmbientEngine):
        self.engine = engine
        self.parts: list[tuple[Shading, np.ndarray, np.ndarray]] = []

    def add(self, shading: Shading, coef: np.ndarray, normal: np.ndarray) -> None:
        self.parts.append((shading, coef, normal))

    def flush(self) -> None:
        shading, coef, normal = concatenate_requests(self.parts)
        self.parts = []
        self.engine.answer_gathered(shading, coef, normal)


def concatenate_requests(parts: list[tuple[Shading, np.ndarray, np.ndarray]]):
    """Ambient requests (shading, coef, normal) of several groups as one (copies)."""
    return (Shading.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]))


__all__ = ["AmbientEngine", "AmbientCache", "AmbientRecords"]
