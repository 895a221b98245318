"""The integrator: traces batches of rays through a compiled scene and sums what they find.

``RenderContext.trace(batch)`` returns one RGB value per output slot. It runs a work list of
ray batches: each batch is intersected (pyrad.render.trace.Tracer), rays that miss everything
are tested against distant sources (Radiance's sourcehit), and the hits are grouped by the
modifier of the surface hit. For each group the patterns and textures of the modifier chain
are applied, then the material shades the group: it adds emitted or reflected light with
``add`` and queues child rays (specular, transmitted, shadow) with ``spawn``. Child values
reach the picture through their cumulative coefficients (see pyrad.render.rays).

Modifier chains follow Radiance's rayshade()/raytexture(): starting at the surface's modifier,
patterns and textures met before the material are applied first, then the material, whose own
modifiers (towards void) must all be patterns or textures ("conflicting material" otherwise).
A chain with no material transmits the ray unchanged (raytrans).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from pyrad.render.interaction import Shading
from pyrad.render.params import RenderParams
from pyrad.render.plugins import implementation, make_model, refuse_unrendered, unsupported
from pyrad.render.progress import NULL_METER
from pyrad.render.rays import (PRIMARY, SHADOW, TRANS, RayBatch, all_true, any_true, extinction,
                               spawn, take_rows)
from pyrad.render.trace import Tracer
from pyrad.scene.chains import ModifierChain, modifier_chain
from pyrad.scene.compiled import ModifierRecord, Scene
from pyrad.scene.types import PATTERN, TEXTURE, TYPES

FHUGE = 1e10          # Radiance's "infinite" distance, for points on distant sources
MAX_BATCH = 1 << 18   # rays traced at once: bounds the memory of one step
IRRADIANCE_MATERIAL = ("plastic", (np.pi, np.pi, np.pi, 0.0, 0.0))   # Radiance's "Lamb"
SCATTER_MIN = 8192    # rows from which summing into slots by bincount beats np.add.at
MERGE_ROWS = 4096     # hits of one step up to which groups of like materials shade together
# Misses of one step below this many are shaded with the work list's others at its end
# (RenderContext._shade_misses). A hemisphere chunk of two records at the tutorial's IBL
# settings: 33 -> 23 ms; gathering them all, large steps too, cost their copies (1024
# records: 640 -> 720 ms).
GATHER_MISSES = 2048


def modifier_order(modifiers: np.ndarray, last=None) -> np.ndarray:
    """Stable order of hits by modifier index, and within one modifier the rows where
    ``last`` is true after the others (numpy's stable sort of 16-bit integers is a radix
    sort, several times faster than of 64-bit ones)."""
    key = modifiers.astype(np.int64)
    if last is not None:
        key = 2 * key + last
    if len(key) and -(1 << 15) <= key.min() and key.max() < (1 << 15):
        return np.argsort(key.astype(np.int16), kind="stable")
    return np.argsort(key, kind="stable")


def add_to_slots(result: np.ndarray, slot: np.ndarray, value: np.ndarray) -> None:
    """result[slot[i]] += value[i] for every row i (repeated slots add up): np.add.at for
    few rows, one bincount per channel for many (several times faster there)."""
    if len(slot) < SCATTER_MIN or len(slot) * 8 < len(result):
        np.add.at(result, slot, value)
        return
    for channel in range(result.shape[1]):
        result[:, channel] += np.bincount(slot, weights=value[:, channel],
                                          minlength=len(result))


MISSES = "misses"     # gather() key of the rays that hit nothing


class _GatheredMisses:
    """The rays of one work list that hit nothing (RenderContext._shade_misses)."""

    def __init__(self, ctx: "RenderContext"):
        self.ctx = ctx
        self.parts: list[RayBatch] = []
        self.count = 0

    def add(self, rays: RayBatch) -> None:
        self.parts.append(rays)
        self.count += len(rays)
        if self.count >= MAX_BATCH:     # bounded memory (a long work list): shade them now
            self.flush()

    def flush(self) -> None:
        if self.parts:
            rays = RayBatch.concatenate(self.parts)
            self.parts, self.count = [], 0
            self.ctx._shade_distant(rays)


class RenderContext:
    """Everything a batch of rays needs: scene, tracer, options, random numbers, sources."""

    def __init__(self, scene: Scene, params: RenderParams | None = None,
                 tracer: Tracer | None = None, threads: int = 2):
        self.scene = scene
        self.params = params or RenderParams.for_rpict()
        self.params.check()
        self.rng = np.random.default_rng(self.params.seed)
        self.tracer = tracer or Tracer.from_scene(scene, threads=threads)
        self._models: dict[int, object] = {}
        self._chains: dict[int, ModifierChain] = {}
        self._irradiance_model = None
        from pyrad.render.sources import SourceSet
        self.sources = SourceSet(self)
        self._result: np.ndarray | None = None
        self._pending: list[RayBatch] = []
        self._traced: list = []             # queue_traced(): (rays, their hits)
        self._collectors: dict = {}       # gather(): per work list, flushed at its end
        self.ray_count = 0
        self.meter = NULL_METER             # progress reports (pyrad.render.progress)
        refuse_unrendered(scene)            # a compiled scene from elsewhere, or an old one
        self._prepare_virtual_sources()

    # ----- the public entry ---------------------------------------------------------------

    def trace(self, batch: RayBatch, slots: int | None = None) -> np.ndarray:
        """Trace primary rays to completion; returns (slots, 3) summed values."""
        slots = int(batch.slot.max()) + 1 if slots is None and len(batch) else (slots or 0)
        return self.run_isolated(lambda: self.queue(batch), slots)

    def run_isolated(self, start, slots: int) -> np.ndarray:
        """Run ``start()`` (which queues rays or shades made-up hits) in a fresh work list,
        trace everything it starts to completion and return the (slots, 3) sums.

        The caller's own work list and sums are left untouched, so this nests: shadow tests
        with -dt/-dc, ambient records and rtrace -I all use it."""
        saved = (self._result, self._pending, self._traced, self._collectors)
        self._result = np.zeros((slots, 3))
        self._pending = []
        self._traced = []
        self._collectors = {}
        try:
            start()
            self._run_pending()
            while self._collectors:                 # gather(): flushed when no ray is left
                collectors, self._collectors = self._collectors, {}
                for collector in collectors.values():
                    collector.flush()
                self._run_pending()
            return self._result
        finally:
            self._result, self._pending, self._traced, self._collectors = saved

    def evaluate(self, batch: RayBatch) -> np.ndarray:
        """The value of each ray of ``batch`` (N,3), traced to completion now.

        The batch's slots are replaced by its row numbers and its coefficients by ones, so
        nothing reaches the caller's picture until the caller adds it."""
        return self.trace(batch.apart(), slots=len(batch))

    def evaluate_traced(self, batch: RayBatch, hits) -> np.ndarray:
        """Like evaluate(), for rays already intersected: ``hits`` is the tracer's answer
        (Tracer.nearest) for exactly these rays. Hits and misses are shaded in one work
        list, without tracing the batch again (the ambient calculation traces its sample
        rays itself: it needs their first-hit distances)."""
        fresh = batch.apart()
        return self.run_isolated(lambda: self._shade_step(fresh, hits), len(batch))

    def gather(self, key, factory):
        """The current work list's collector for ``key`` (made by ``factory()`` on first
        use in this work list). Its ``flush()`` is called once the work list has no rays
        left, before its sums are returned; it may add() to them and queue rays. A
        calculation that gathers its requests from many groups and steps this way runs
        them as one batch (the ambient calculation does)."""
        collector = self._collectors.get(key)
        if collector is None:
            collector = self._collectors[key] = factory()
        return collector

    # ----- what materials call --------------------------------------------------------------

    def add(self, shading: Shading, value: np.ndarray) -> None:
        """Add light leaving the hit points toward the rays (value (N,3), before coef)."""
        if not np.any(value):
            return        # nothing to add (e.g. the ambient term with -av 0 0 0)
        contribution = shading.rays.coef * value
        add_to_slots(self._result, shading.rays.slot, contribution)

    def spawn(self, shading: Shading, rtype: int, direction: np.ndarray, coef: np.ndarray,
              origin: np.ndarray | None = None, tmax=None, source=None, cext=None) -> None:
        """Queue child rays of the shading's rays (one per row), Radiance's rayorigin rules.

        ``cext`` (N,3): the medium the children travel in (default: the parent's)."""
        p = self.params
        child = spawn(shading.rays, shading.t, rtype,
                      shading.point if origin is None else origin, direction, coef,
                      p.max_depth, p.min_weight, self.rng, tmax=tmax, source=source,
                      cext=cext)
        if len(child):
            self._pending.append(child)

    def queue(self, batch: RayBatch) -> None:
        """Queue ready-made rays (e.g. shadow rays built by the source sampler)."""
        if len(batch):
            self._pending.append(batch)

    def queue_traced(self, batch: RayBatch, hits) -> None:
        """Queue rays already intersected (``hits``: Tracer.nearest's answer for them): the
        work list shades them at its next step without tracing them again."""
        if len(batch):
            self.ray_count += len(batch)
            self._traced.append((batch, hits))

    def direct(self, shading: Shading, brdf, known=None) -> None:
        """Source contributions: shadow rays toward every source sample, weighted by brdf.

        brdf(shading_rows, light_dir (M,3), omega (M,)) -> (M,3) coefficients (BRDF times
        cosine times solid angle), see pyrad.render.sources. known (N,3), optional: the
        value the material has found so far for each ray (the -dt threshold is relative
        to it, Radiance's r->rcol)."""
        self.sources.direct(shading, brdf, known)

    def shade_hits(self, shading: Shading, shade=None) -> np.ndarray:
        """Value (N,3) of hits found without tracing (a source sample on its own surface,
        Radiance's srcvalue; rtrace -I's made-up surface), shaded now with coefficient 1 by
        ``shade(ctx, shading)`` (default: their surfaces' modifiers), any child rays traced to
        completion; nothing reaches the caller's picture."""
        fresh = shading.apart()
        if shade is None:
            def start():
                self._shade_groups(fresh, self.scene.arrays["surface_modifier"][fresh.surface])
        else:
            def start():
                shade(self, fresh)
        return self.run_isolated(start, len(fresh))

    def shade_with_modifier(self, shading: Shading, modifier: int) -> None:
        """Shade rays as if the surface had this modifier (illum alternates, mixtures)."""
        self._shade_chain(shading, modifier)

    def ambient_value(self, shading: Shading) -> np.ndarray:
        """The ambient value for -ab 0 (Radiance's -av); (N,3)."""
        return np.broadcast_to(np.asarray(self.params.ambient_value, np.float64),
                               (len(shading), 3))

    def multambient(self, shading: Shading, coef: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Ambient light (N,3) leaving diffuse hits for coefficients ``coef`` and perturbed
        normals ``normal`` (Radiance's multambient: -av, or the irradiance cache with -ab);
        see pyrad.render.ambient."""
        return self.ambient.multambient(shading, coef, normal)

    def environment_irradiance(self):
        """The environment's irradiance provider for --diffuse-preview (made once; a
        UsageError when the environment has none): pyrad.render.diffuse_preview."""
        provider = getattr(self, "_environment_irradiance", None)
        if provider is None:
            from pyrad.render.diffuse_preview import find_environment_irradiance
            provider = self._environment_irradiance = find_environment_irradiance(
                self, self.params.diffuse_preview)
        return provider

    @property
    def ambient(self):
        """The ambient engine (pyrad.render.ambient), made on first use."""
        engine = getattr(self, "_ambient_engine", None)
        if engine is None:
            from pyrad.render.ambient import AmbientEngine
            engine = self._ambient_engine = AmbientEngine(self)
        return engine

    # ----- one step of the work list --------------------------------------------------------

    def _run_pending(self) -> None:
        """Trace and shade the work list until it is empty, a batch at a time. (Tracing the
        next batch on a helper thread while one is shaded was tried: the GIL hand-offs and
        the halved batches it needs cost more than the overlap gained, 14.7 s against
        13.4 s for the tutorial at 2400x2400.)"""
        while self._pending or self._traced:
            if self._traced:            # all rays queued traced, in one step
                traced, self._traced = self._traced, []
                rays = RayBatch.concatenate([r for r, _ in traced])
                hits = traced[0][1] if len(traced) == 1 else type(traced[0][1])(
                    *(np.concatenate([getattr(h, f.name) for _, h in traced])
                      for f in fields(traced[0][1])))
                self._shade_step(rays, hits)
                self.meter.tick()
                continue
            rays = self._next_piece()
            self.ray_count += len(rays)
            self._shade_step(rays, self.tracer.nearest(rays.origin, rays.direction, rays.tmax))
            self.meter.tick()           # a report may be due (a clock read otherwise)

    def _next_piece(self) -> RayBatch:
        """The next batch to trace: everything queued, as one batch (each step has a fixed
        cost in Python and in the tracer, whatever its size), at most MAX_BATCH rays. The
        rays are independent: the order they are traced in changes nothing but which random
        numbers they draw."""
        current = RayBatch.concatenate(self._pending)
        size = min(len(current), MAX_BATCH)
        self._pending = [current.subset(slice(size, None))] if size < len(current) else []
        return current.subset(slice(0, size))

    def _shade_step(self, rays: RayBatch, hits) -> None:
        hit = hits.hit
        if any_true(rays.cext):     # absorbing medium along the ray (Radiance's rayparticipate)
            rays.coef = rays.coef * extinction(rays.cext, np.where(hit, hits.t, np.inf))
        if not all_true(hit) and self.sources.has_distant:
            self._shade_misses(rays, (~hit).nonzero()[0])
        if any_true(hit):
            # one gather puts the hits in modifier order: every group is then a slice (views)
            index = hit.nonzero()[0]
            modifiers = self.scene.arrays["surface_modifier"][hits.surface[index]]
            # shadow rays after the others within each modifier's group: materials treat
            # them apart, and one run of rows is a view, not a copy (rays.selection)
            shadow = (rays.crtype[index] & np.uint8(SHADOW)) != 0
            order = modifier_order(modifiers, shadow)
            index, modifiers = index[order], modifiers[order]
            shading = Shading(rays.subset(index), hits.point.take(index, 0),
                              hits.normal.take(index, 0), hits.t.take(index),
                              hits.surface.take(index), hits.uv.take(index, 0))
            self._shade_sorted(shading, modifiers)

    def _shade_misses(self, rays: RayBatch, rows: np.ndarray) -> None:
        """Rays (these rows of the batch) that hit no surface may still see a distant source
        (Radiance's sourcehit). Fewer than GATHER_MISSES of them are gathered over the work
        list's steps and shaded together when it has no rays left: what a distant source
        gives a ray depends on nothing else in the work list, and its shading (the probe's
        .cal and picture in image-based lighting) costs about as much for a few rays as for
        a thousand, while deep glass paths make a dozen steps of a few rays each.

        A ray with a distance limit (rtrace -ld, view -va) ends at Radiance's aft clipping
        plane instead and sees nothing."""
        rows = rows[np.isinf(rays.tmax[rows])]
        if len(rows) >= GATHER_MISSES:
            self._shade_distant(rays, rows)
        elif len(rows):
            self.gather(MISSES, lambda: _GatheredMisses(self)).add(rays.subset(rows))

    def _shade_distant(self, rays: RayBatch, rows: np.ndarray | None = None) -> None:
        """Shade these rows of the rays (None: all) with the distant sources they see."""
        direction = rays.direction if rows is None else take_rows(rays.direction, rows)
        source = rays.source if rows is None else rays.source[rows]
        surface = self.sources.distant_surfaces(direction, source)
        seen = surface >= 0
        if not any_true(seen):
            return
        if rows is not None:
            rays, surface = rays.subset(rows[seen]), surface[seen]
        elif not all_true(seen):
            rays, surface = rays.subset(seen), surface[seen]
        n = len(rays)
        shading = Shading(rays, rays.origin + FHUGE * rays.direction, -rays.direction,
                          np.full(n, np.inf), surface, np.zeros((n, 2)))
        modifiers = self.scene.arrays["surface_modifier"][surface]
        self._shade_groups(shading, modifiers)

    def _shade_groups(self, shading: Shading, modifiers: np.ndarray) -> None:
        if len(modifiers) > 1 and any_true(modifiers[1:] < modifiers[:-1]):
            order = modifier_order(modifiers)
            shading, modifiers = shading.subset(order), modifiers[order]
        self._shade_sorted(shading, modifiers)

    def _shade_sorted(self, shading: Shading, modifiers: np.ndarray) -> None:
        """Shade hits sorted by modifier, one contiguous group (a view) per modifier."""
        if not len(modifiers):
            return
        bounds = (modifiers[1:] != modifiers[:-1]).nonzero()[0] + 1
        if not len(bounds):
            self._shade_chain(shading, int(modifiers[0]))
            return
        starts = [0, *bounds.tolist()]
        stops = [*bounds.tolist(), len(modifiers)]
        merged = self._merged_groups(modifiers, starts, stops)
        for start, stop in zip(starts, stops):
            modifier = int(modifiers[start])
            if modifier not in merged:
                self._shade_chain(shading.subset(slice(start, stop)), modifier)
            elif merged[modifier] is not None:
                self._shade_merged(shading, merged[modifier])

    def _merged_groups(self, modifiers, starts, stops) -> dict:
        """Small groups of hits whose modifiers are bare materials (no patterns) that can
        shade several modifiers' rows at once (equal ``merge_key``s and ``shade_together``,
        as plastic and metal of equal smoothness): each such modifier maps to its list
        of (model, start, stop) at its first member, to None at the others. A group costs
        a fixed ~0.5 ms of numpy calls whatever its size; in a record batch of a few dozen
        hemispheres (IBL, -ps 4) that was half its time. Large groups stay apart (merging
        copies their rows)."""
        if len(starts) < 2 or stops[-1] > MERGE_ROWS or self.params.irradiance:
            return {}
        families: dict = {}
        for start, stop in zip(starts, stops):
            modifier = int(modifiers[start])
            chain = self.chain(modifier)
            if chain.outer or chain.inner or chain.material < 0:
                continue
            model = self.model(chain.material)
            key = getattr(model, "merge_key", None)
            if key is not None:
                families.setdefault(key, []).append((modifier, model, start, stop))
        merged: dict = {}
        for members in families.values():
            if len(members) > 1:
                merged[members[0][0]] = [m[1:] for m in members]
                merged.update((m[0], None) for m in members[1:])
        return merged

    def _shade_merged(self, shading: Shading, members) -> None:
        """Shade the rows of several modifiers of one material family as one group."""
        rows = np.concatenate([np.arange(start, stop) for _, start, stop in members])
        models = [model for model, _, _ in members]
        models[0].shade_together(self, shading.subset(rows), models,
                                 [stop - start for _, start, stop in members])

    def _shade_chain(self, shading: Shading, modifier: int) -> None:
        chain = self.chain(modifier)
        if self.params.irradiance and chain.material >= 0:
            if self._irradiance_hack(shading, chain):
                return
        model = self.model(chain.material) if chain.material >= 0 else None
        # Emitting materials apply their own patterns, only to the light they emit: Radiance's
        # m_light calls raytexture() after its checks, so rays passing an illum to its
        # alternate never see the illum's pattern.
        own = getattr(model, "applies_own_patterns", False)
        self.apply_patterns(shading, chain.outer if own else chain.patterns)
        if model is None:
            self.spawn(shading, TRANS, shading.rays.direction, np.ones((len(shading), 3)))
            return
        model.shade(self, shading)

    def apply_patterns(self, shading: Shading, patterns) -> None:
        """Apply the patterns and textures with these modifier indices, in order."""
        for index in patterns:
            self.model(index).apply(self, shading)

    def _irradiance_hack(self, shading: Shading, chain: ModifierChain) -> bool:
        """-i: primary (and transmitted-primary) rays see every opaque, non-emitting surface
        as Radiance's white Lambertian "Lamb", so pixels are irradiance values."""
        crtype = shading.rays.crtype
        eligible = (crtype & ~np.uint8(PRIMARY | TRANS)) == 0
        if not any_true(eligible):
            return False
        info = TYPES[self.scene.modifiers[chain.material].type]
        model = self.model(chain.material)
        if info.light:
            return False
        if info.transparent:
            self.spawn(shading.subset(eligible), TRANS, shading.rays.direction[eligible],
                       np.ones((int(eligible.sum()), 3)))
        else:
            self.lambertian().shade(self, shading.subset(eligible))
        rest = ~eligible
        if any_true(rest):
            sub = shading.subset(rest)
            for index in chain.patterns:
                self.model(index).apply(self, sub)
            model.shade(self, sub)
        return True

    def lambertian(self):
        """Radiance's white Lambertian "Lamb" (plastic, reflectance PI): -i and rtrace -I."""
        if self._irradiance_model is None:
            kind, reals = IRRADIANCE_MATERIAL
            record = ModifierRecord(type=kind, name="Lambertian", kind="material",
                                    modifier=-1, strings=[], reals=list(reals))
            self._irradiance_model = make_model(record, self)
        return self._irradiance_model

    # ----- modifier records -> models and chains ---------------------------------------------

    def environment_variation(self) -> float | None:
        """The shortest length over which the light of a distant source may change with the
        point it lights (a probe sequence's spacing: a pattern's ``variation_length``), or
        None where the environment is the same everywhere, as Radiance assumes."""
        lengths = []
        modifiers = self.scene.arrays["surface_modifier"]
        for surface in self.sources.distant_source_surfaces:
            for index in self.chain(int(modifiers[surface])).patterns:
                length = getattr(self.model(index), "variation_length", None)
                if length is not None:
                    lengths.append(float(length))
        return min(lengths) if lengths else None

    def _prepare_virtual_sources(self) -> None:
        """Radiance makes virtual sources (mirror, prisms) when it starts, with -dr above 0:
        the models of those types are made now, so what they refuse is refused before any
        ray is traced, whether or not a ray would meet them."""
        if self.params.direct_relays <= 0:
            return
        for index, record in enumerate(self.scene.modifiers):
            if TYPES[record.type].virtual_light and implementation(record.type) is not None:
                self.model(index)

    def model(self, index: int):
        """The model of modifier ``index`` (made once, on first use)."""
        model = self._models.get(index)
        if model is None:
            model = self._models[index] = make_model(self.scene.modifiers[index], self)
        return model

    def chain(self, modifier: int) -> ModifierChain:
        """What shading a surface with this modifier means (made once, on first use)."""
        chain = self._chains.get(modifier)
        if chain is None:
            chain = self._chains[modifier] = modifier_chain(self.scene.modifiers, modifier)
            for index in chain.patterns:        # mixtures are not rendered yet
                record = self.scene.modifiers[index]
                if record.kind not in (PATTERN, TEXTURE):
                    raise unsupported(record)
        return chain
