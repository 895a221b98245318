"""Light sources: which surfaces are sources, rays that reach distant ones, direct lighting.

Follows Radiance's src/rt/source.c. ``marksources``: a surface is a light source when the first
material of its modifier chain is light, illum, spotlight or glow, its colour is not black, and
(for glow on anything but a distant `source`) its radius is positive; a glow's radius limits
which points it lights (SPROX). Glow on a distant source is kept but marked SKIP: rays can see
it, the direct calculation never samples it. Spheres, polygons, rings (discs), cylinders and
distant sources can be sources (pyrad.render.source_shapes: Radiance's setsource per type);
any other surface type with a light material is an error, as in Radiance. Sources inside
instances or meshes are not sources (Radiance only looks at the scene's own surfaces).

``direct(shading, brdf)`` is Radiance's direct(): the samples of every source (pyrad.render.
source_samples, -ds/-dj) get a coefficient from the material's ``brdf`` callback and a potential
contribution (coefficient times the source's radiance there, the light material shading the
sample point on the source itself, patterns included: Radiance's srcvalue). Then the shadow
test strategy (-dt, -dc): per hit point the samples are sorted by potential, tested in that
order until what remains untested in a window of ncnts^dc samples falls below -dt (divided by
the ray weight) times the value found so far; the first two are always tested. Untested samples
are added at their potential times the hit rate estimated from the tested ones and each
source's running hit statistics. Shadow rays are traced through everything (glass, transparent
illum) by the integrator: where no test decision needs a result (all samples of a point are
certainly tested, e.g. -dt 0 or few samples) they are queued and run with the rest of the work
list; otherwise they are evaluated synchronously with ``ctx.evaluate``.

Differences from Radiance, all in what it does per ray and pyrad per batch: source hit
statistics (nhits/ntests) are updated per batch of shadow tests, not per ray, and so is
Radiance's shadow (obstructor) cache (pyrad.render.shadow_cache), which drops samples of a
source behind the blocker it last found in that direction; it is not made at all where it
cannot change a value (SourceSet._shadow_cache_can_matter). -dr and -dp are accepted: Radiance uses them only for virtual sources
(mirror, prism1, prism2 relays and their pretest); they take effect once pyrad has those
materials.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, fields

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.render import source_shapes as shapes
from pyrad.render.interaction import Shading
from pyrad.render.rays import SHADOW, RayBatch, intensity as largest, take_rows
from pyrad.render.source_samples import MAXSPART, SourceTable, sample_sources
from pyrad.render.source_shapes import CYLINDER, FLAT, PROX, SKIP, SPOT
from pyrad.scene.chains import find_material
from pyrad.scene.types import TYPES

LIGHT_REALS = {"light": 3, "illum": 3, "spotlight": 7, "glow": 4}
FTINY = 1e-6
MIN_SHADOW_TESTS = 2           # Radiance's MINSHADCNT
AIM_REQUIRED = 100             # Radiance's AIMREQT
# Rounds of the shadow test loop traced one by one before the rest is traced ahead
# (_TracedAhead): the first round tests every point's brightest samples, after which most
# points in the light are done.
SPECULATE_AFTER = 1
MAX_PAIRS = 1 << 20            # (hit, source) pairs sampled at once: bounds memory
# Radiance's bright(): luminance weights of its default RGB primaries
BRIGHT = np.array([0.265074126, 0.670114631, 0.064811243])


def bright(color: np.ndarray) -> np.ndarray:
    return color @ BRIGHT


@dataclass
class Source:
    surface: int            # surface index in the scene
    material: int           # modifier index of its light material
    kind: str               # surface type: "source" (distant), "sphere", "polygon", "ring", ...
    skip: bool              # visible but never sampled (glow on a distant source, bad spot)
    shape: shapes.SourceShape | None = None
    # distant sources
    direction: np.ndarray | None = None
    solid_angle: float = 0.0
    transparent_illum: bool = False   # illum with no alternate material (Radiance's transillum)


class SourceSet:
    """The scene's light sources, in Radiance's order (scene order of their surfaces)."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.sources: list[Source] = []
        self._surface_to_source: dict[int, int] = {}
        self._find_sources()
        self._lookup = np.full(len(ctx.scene.arrays["surface_type"]), -1, np.int64)
        for s, i in self._surface_to_source.items():
            self._lookup[s] = i
        self.table = self._build_table()
        self._source_surface = None      # surface of each source, made when first needed
        self._weak = None                # illum or glow, per source (weak())
        self._distant_kind = None        # distant or not, per source (_is_distant())
        self._stopping = None            # per modifier: stops shadow rays (1), not (0)
        self._shadow_cache = False       # made when first needed (shadow_cache)
        self.reset_statistics()
        # aiming credit (Radiance's sa.success): the second failure is reported (fourth for
        # cylinders)
        self.aim_credit = np.array([(4 if s.kind == "cylinder" else 2) * AIM_REQUIRED - 1
                                    for s in self.sources], np.int64)
        distant = [i for i, s in enumerate(self.sources) if s.kind == "source"]
        self._distant_index = np.array(distant, np.int64)
        if distant:
            self._distant_dir = np.array([self.sources[i].direction for i in distant])
            self._distant_omega = np.array([self.sources[i].solid_angle for i in distant])
            self._distant_skip = np.array([self.sources[i].skip for i in distant])
            self._distant_trans = np.array([self.sources[i].transparent_illum
                                            for i in distant])
            self._distant_surface = np.array([self.sources[i].surface for i in distant])

    # ----- building the table ---------------------------------------------------------------

    def _find_sources(self) -> None:
        scene = self.ctx.scene
        from pyrad.scene.compiled import SURFACE_TYPES
        types = scene.arrays["surface_type"]
        mods = scene.arrays["surface_modifier"]
        light_material = self._light_material_of_modifiers()
        candidates = np.flatnonzero((mods >= 0) & (light_material[np.maximum(mods, 0)] >= 0))
        rng = self.ctx.rng if self.ctx.params.uncorrelated else None
        found, weak = 0, 0
        polygons = self._polygon_vertex_ranges(
            [int(s) for s in candidates if SURFACE_TYPES[int(types[s])] == "polygon"])
        for surface in candidates.tolist():
            kind = SURFACE_TYPES[int(types[surface])]
            if kind in ("instance", "mesh"):
                continue
            material = int(light_material[mods[surface]])
            record = scene.modifiers[material]
            if record.type == "glow" and kind != "source" and record.reals[3] <= FTINY:
                weak += 1            # a glow with no radius lights only through -ab
                continue
            source = self._make_source(surface, kind, material, record, rng, polygons)
            self._surface_to_source[surface] = len(self.sources)
            self.sources.append(source)
            found += not source.skip
            weak += source.skip and record.type == "glow"
        if not found and not (weak and self.ctx.params.ambient_bounces > 0):
            warn("no light sources found")

    def _light_material_of_modifiers(self) -> np.ndarray:
        """For each modifier: its first material's index if that is an emitting material with
        a non-black colour (checking its argument count, as marksources does), else -1."""
        mods = self.ctx.scene.modifiers
        result = np.full(max(len(mods), 1), -1, np.int64)
        for index in range(len(mods)):
            material = find_material(mods, index)
            if material < 0:
                continue
            record = mods[material]
            if not TYPES[record.type].light:
                continue
            if len(record.reals) != LIGHT_REALS[record.type]:
                raise SceneError(f"{record.type} '{record.name}': bad # arguments",
                                 record.file, record.line)
            if max(record.reals[:3]) <= FTINY:
                continue
            result[index] = material
        return result

    def _polygon_vertex_ranges(self, surfaces: list[int]) -> dict[int, np.ndarray]:
        """Vertex lists of polygon surfaces: compile keeps each polygon's vertices together,
        in order, and its triangles use exactly those."""
        if not surfaces:
            return {}
        a = self.ctx.scene.arrays
        tri_surface = np.asarray(a["triangle_surface"])
        wanted = np.isin(tri_surface, surfaces)
        rows = np.flatnonzero(wanted)
        tris = np.asarray(a["triangles"])[rows]
        owner = tri_surface[rows]
        order = np.argsort(owner, kind="stable")
        owner, tris = owner[order], tris[order]
        bounds = np.flatnonzero(np.diff(owner)) + 1
        vertices = np.asarray(a["vertices"], np.float64)
        result = {}
        for group in np.split(np.arange(len(owner)), bounds):
            if len(group):
                lo, hi = int(tris[group].min()), int(tris[group].max())
                result[int(owner[group[0]])] = vertices[lo:hi + 1]
        return result

    def _make_source(self, surface, kind, material, record, rng, polygons) -> Source:
        scene = self.ctx.scene
        where = (f"{kind} '{scene.surface_name(surface)}'", *self._file_line(surface))
        a = scene.arrays
        if kind == "source":
            row = _row_of(a["source_surface"], surface)
            shape = shapes.distant_source(a["source_direction"][row],
                                          float(a["source_angle"][row]), where, rng)
        elif kind == "sphere":
            row = _row_of(a["sphere_surface"], surface)
            shape = shapes.sphere_source(a["sphere_center"][row], float(a["sphere_radius"][row]),
                                         where)
        elif kind == "polygon":
            if surface not in polygons:
                raise SceneError(f"{where[0]}: zero source area", *where[1:])
            shape = shapes.polygon_source(polygons[surface], where, rng)
        elif kind == "ring":
            row = _row_of(a["ring_surface"], surface)
            shape = shapes.ring_source(a["ring_center"][row], a["ring_normal"][row],
                                       float(a["ring_r0"][row]), float(a["ring_r1"][row]),
                                       where, rng)
        elif kind == "cylinder":
            row = _row_of(a["cone_surface"], surface)
            shape = shapes.cylinder_source(a["cone_p0"][row], a["cone_p1"][row],
                                           float(a["cone_r0"][row]), where, rng, warn)
        else:
            raise SceneError(f"{where[0]}: illegal material '{record.name}' (a {kind} cannot "
                             "be a light source)", *where[1:])
        source = Source(surface, material, kind, skip=False, shape=shape)
        if record.type == "glow":
            shape.flags |= PROX
            if kind == "source":
                shape.flags |= SKIP
        elif record.type == "spotlight":
            self._make_spot(source, record, where)
        if record.type == "illum":
            alternate = record.strings[0] if record.strings else "void"
            source.transparent_illum = alternate == "void"
        if kind == "source":
            source.direction = shape.sloc
            source.solid_angle = shape.ss2
        source.skip = bool(shape.flags & SKIP)
        return source

    def _make_spot(self, source: Source, record, where) -> None:
        """makespot/checkspot: the cone's solid angle, axis and focus distance."""
        shape = source.shape
        if source.kind == "source":
            warn(f"{where[0]}: distant source is a spotlight")
        if record.reals[3] <= FTINY:
            raise SceneError(f"spotlight '{record.name}': zero angle", record.file, record.line)
        aim = np.asarray(record.reals[4:7], np.float64)
        flen = float(np.linalg.norm(aim))
        if flen == 0.0:
            raise SceneError(f"spotlight '{record.name}': zero focus vector", record.file,
                             record.line)
        size = 2 * math.pi * (1 - math.cos(math.radians(record.reals[3]) / 2))
        shape.flags |= SPOT
        shape.geometry["spot"] = (aim / flen, size, flen)
        if shape.flags & FLAT:
            d = float(np.dot(aim / flen, shape.snorm))
            edge = 1 - size / (2 * math.pi)
            if not (d > FTINY or 1 - FTINY - d * d < edge * edge):
                warn(f"{where[0]}: invalid spotlight direction")
                shape.flags |= SKIP

    def _file_line(self, surface: int):
        a = self.ctx.scene.arrays
        f = int(a["surface_file"][surface])
        line = int(a["surface_line"][surface])
        return (self.ctx.scene.files[f] if f >= 0 else None, line if line >= 0 else None)

    def _build_table(self) -> SourceTable:
        s = len(self.sources)
        table = SourceTable(np.zeros((s, 3)), np.zeros((s, 3, 3)), np.zeros(s), np.zeros(s),
                            np.zeros(s, np.int64), np.full(s, np.inf), np.zeros((s, 3)),
                            np.zeros(s), np.zeros(s), np.zeros(s, bool))
        for i, source in enumerate(self.sources):
            shape = source.shape
            table.sloc[i], table.ss[i] = shape.sloc, shape.ss
            table.ss2[i], table.srad[i], table.flags[i] = shape.ss2, shape.srad, shape.flags
            if shape.flags & PROX:
                table.prox[i] = self.ctx.scene.modifiers[source.material].reals[3]
            if shape.flags & SPOT:
                table.spot_aim[i], table.spot_size[i], table.spot_flen[i] = \
                    shape.geometry["spot"]
            table.sampled[i] = not source.skip
        return table

    def weak(self, source: np.ndarray) -> np.ndarray:
        """Whether each source (index >= 0) is an illum or a glow: Radiance's weaksrcmat(),
        the sources a shadow ray may not reach through another illum (illumblock)."""
        if self._weak is None:
            mods = self.ctx.scene.modifiers
            self._weak = np.array([mods[s.material].type in ("illum", "glow")
                                   for s in self.sources] + [False], bool)
        return self._weak[np.where(source >= 0, source, len(self.sources))]

    def source_of_surface(self, surface: np.ndarray) -> np.ndarray:
        """Source index of each surface (-1 where the surface is no source)."""
        return self._lookup[surface]

    # ----- rays that hit nothing ------------------------------------------------------------

    def distant_hit(self, rays: RayBatch) -> np.ndarray:
        """Surface index of the distant source each ray sees (-1: none); Radiance's sourcehit.

        A ray aimed at a source (shadow ray) checks only that source. Otherwise the first
        distant source whose solid angle contains the ray wins; glows (SKIP) serve only as
        a fallback, and a transparent illum (no alternate) is seen by no such ray."""
        return self.distant_surfaces(rays.direction, rays.source)

    @property
    def has_distant(self) -> bool:
        return len(self._distant_index) > 0

    @property
    def distant_source_surfaces(self) -> list[int]:
        """The surface rows of the distant sources (the environment)."""
        return [self.sources[i].surface for i in self._distant_index.tolist()]

    def distant_surfaces(self, direction: np.ndarray, source: np.ndarray) -> np.ndarray:
        """distant_hit for rays given by their directions (N,3) and aimed sources (N,)."""
        n = len(source)
        result = np.full(n, -1, np.int64)
        if not len(self._distant_index) or n == 0:
            return result
        cosines = direction @ self._distant_dir.T                        # (n, k)
        inside = 2 * np.pi * (1 - cosines) <= self._distant_omega          # (n, k)
        rays_source = source
        aimed = rays_source >= 0
        if aimed.any():
            k_of_source = np.full(len(self.sources), -1, np.int64)
            k_of_source[self._distant_index] = np.arange(len(self._distant_index))
            rows = np.flatnonzero(aimed)
            k = k_of_source[rays_source[rows]]
            ok = k >= 0
            rows, k = rows[ok], k[ok]
            seen = inside[rows, k]
            result[rows[seen]] = self._distant_surface[k[seen]]
        free = np.flatnonzero(~aimed)
        if len(free):
            usable = inside[free] & ~self._distant_skip & ~self._distant_trans
            first = np.where(usable.any(axis=1), usable.argmax(axis=1), -1)
            glow = inside[free] & self._distant_skip
            fallback = np.where(glow.any(axis=1), glow.argmax(axis=1), -1)
            chosen = np.where(first >= 0, first, fallback)
            seen = chosen >= 0
            result[free[seen]] = self._distant_surface[chosen[seen]]
        return result

    # ----- direct lighting ------------------------------------------------------------------

    def direct(self, shading, brdf, known: np.ndarray | None = None) -> None:
        """Add the sources' light reflected by the hits (Radiance's direct()).

        brdf(rows, ldir (M,3), omega (M,)) -> (M,3): the material's BRDF times cosine times
        solid angle toward each sample (rows index ``shading``). ``known`` (N,3), optional, is
        the value the material has already found for each ray (Radiance's r->rcol when
        direct() is called); the -dt threshold is relative to it."""
        found = self._direct(shading, brdf, known, synchronous=False)
        rows = np.flatnonzero(largest(np.abs(found)) > 0.0) if len(found) else found
        if len(rows):
            self.ctx.add(shading.subset(rows), found[rows])

    def direct_now(self, shading, brdf, known: np.ndarray | None = None) -> np.ndarray:
        """The same as ``direct`` but every shadow ray is traced now and the direct value of
        each row (N,3, before the rays' coefficients) is returned instead of added."""
        return self._direct(shading, brdf, known, synchronous=True)

    def _direct(self, shading, brdf, known, synchronous: bool) -> np.ndarray:
        n = len(shading)
        found = np.zeros((n, 3))
        if n == 0 or not self.table.sampled.any():
            return found
        per_row = max(1, int(self.table.sampled.sum()))
        step = max(1, MAX_PAIRS // per_row)
        for start in range(0, n, step):
            stop = min(n, start + step)
            self._direct_rows(shading, brdf, known, start, stop, synchronous, found)
        return found

    def _direct_rows(self, shading, brdf, known, start, stop, synchronous, found) -> None:
        params = self.ctx.params
        rays = shading.rays
        samples = sample_sources(self.table, shading.point[start:stop],
                                 rays.weight[start:stop], params.direct_sampling,
                                 params.direct_jitter, self.ctx.rng)
        if not len(samples):
            return
        row = samples.row + start
        src, direction, omega = samples.source, samples.direction, samples.omega
        cache = self.shadow_cache
        if cache is not None:
            # where each sample stands in its point's list (Radiance's srccnt), and whether
            # it is the first or last of its source there: which misses may teach the cache
            m = len(row)
            index = np.arange(m)
            first = np.ones(m, bool)
            np.not_equal(row[1:], row[:-1], out=first[1:])
            place = index - np.maximum.accumulate(np.where(first, index, 0))
            first[1:] |= src[1:] != src[:-1]
            where = np.empty((3, m), np.int64)
            where[0] = first
            where[1, :-1] = first[1:]
            where[1, -1] = True
            where[2] = place
            keep = self._not_blocked(shading, row, src, direction, samples.parts)
            if keep is not None:
                row, src, direction, omega = row[keep], src[keep], direction[keep], omega[keep]
                where = where[:, keep]
                if not len(row):
                    return
        coef = np.asarray(brdf(row, direction, omega), np.float64)
        useful = largest(coef) > 0.0
        if not useful.any():
            return
        if not useful.all():
            row, src, direction, coef = row[useful], src[useful], direction[useful], coef[useful]
            if cache is not None:
                where = where[:, useful]
        batch = self._shadow_rays(shading, row, src, direction, coef)
        potential = self._potential(batch, src) * coef
        worth = bright(potential) > 0.0
        if not worth.any():
            return
        if not worth.all():
            row, src, coef, potential = row[worth], src[worth], coef[worth], potential[worth]
            batch = batch.subset(worth)
            if cache is not None:
                where = where[:, worth]
        lone = None
        if cache is not None:
            # Radiance's test: the sample is first of its source in the point's list and
            # last of it, or at or past the count of samples with any brightness (ncnts)
            # less one; only those of sources with a cache may teach it
            first, last, place = where[0] != 0, where[1] != 0, where[2]
            ncnts = np.bincount(row, minlength=len(shading))
            lone = first & (last | (place >= ncnts[row] - 1)) & cache.usable[src]
        self._test_shadows(shading, known, row, src, coef, potential, batch, synchronous,
                           found, lone)

    def _not_blocked(self, shading, row, src, direction, parts):
        """The samples the shadow cache does not drop (None: all of them): those of sources
        in one part here whose ray meets their cell's cached blocker are dropped."""
        cache = self.shadow_cache
        if cache is None:
            return None
        check = (parts == 1) & cache.usable[src]
        if check.all():             # a sky of distant sources: every sample
            blocked = cache.blocked(src, np.take(shading.point, row, axis=0), direction)
            return ~blocked if blocked.any() else None
        if not check.any():
            return None
        idx = np.flatnonzero(check)
        blocked = cache.blocked(src[idx], np.take(shading.point, row[idx], axis=0),
                                direction[idx])
        if not blocked.any():
            return None
        keep = np.ones(len(row), bool)
        keep[idx[blocked]] = False
        return keep

    @property
    def shadow_cache(self):
        """The sources' shadow cache (pyrad.render.shadow_cache; None if no source can have
        one), made when first needed."""
        if self._shadow_cache is False:
            self._shadow_cache = None
            if self._shadow_cache_can_matter():
                from pyrad.render.shadow_cache import ShadowCache
                cache = ShadowCache(self.ctx, self.sources, self.table)
                self._shadow_cache = cache if cache.active else None
        return self._shadow_cache

    def _shadow_cache_can_matter(self) -> bool:
        """Whether the shadow cache can change any value of this scene and these options.

        In Radiance's direct() the cache only drops samples that a shadow test would find
        blocked. A dropped sample adds nothing to the point; a tested miss adds nothing
        either, but it counts in its source's ntests and in the point's ncnts, and so in
        the hit rates that estimate untested samples. Untested samples exist only where
        the test loop breaks: at a sample of rank sn >= MINSHADCNT whose window of the
        potential left (cntord[sn].brt, less cntord[sn+nshadcheck].brt) is below
        ourthresh * bright(r->rcol), ourthresh = shadthresh / r->rweight. The window is
        a sum of positive potentials, so nothing is ever left untested when
          - -dt is 0 (ourthresh * bright(rcol) is then 0, never above a window; a negative
            -dt is not enough, with a negative value found so far), or
          - no point can have more than MINSHADCNT samples: sources and virtual sources
            not skipped, counting MAXSPART for those partit() may split (flat ones and
            cylinders, with -ds above FTINY; distant sources and spheres are nopart(),
            always one part).
        Every sample of every point is then tested, a dropped sample and a tested miss
        give the same value, and no estimate ever reads the statistics: the cache is not
        made at all (no pre-fill, no checks, no learning, no early tracing)."""
        params = self.ctx.params
        if params.direct_threshold == 0.0:
            return False
        table = self.table
        sampled = np.asarray(table.sampled, bool)
        if params.direct_sampling > FTINY:
            divisible = (table.flags & (FLAT | CYLINDER)) != 0
            parts = np.where(divisible, MAXSPART, 1)
        else:
            parts = np.ones(len(sampled), np.int64)
        return int(parts[sampled].sum()) > MIN_SHADOW_TESTS

    def _shadow_rays(self, shading, row, src, direction, coef) -> RayBatch:
        """Shadow rays (Radiance's rayorigin(SHADOW)): from the hit toward each sample."""
        parent = shading.rays
        rw = np.minimum(largest(coef), 1.0)
        return RayBatch(np.take(shading.point, row, axis=0),
                        np.ascontiguousarray(direction), np.full(len(row), np.inf),
                        np.take(parent.coef, row, axis=0) * coef, parent.weight[row] * rw,
                        (parent.depth[row] + 1).astype(np.int16),
                        np.full(len(row), SHADOW, np.uint8), parent.crtype[row] | np.uint8(SHADOW),
                        parent.slot[row], src.astype(np.int32))

    def _potential(self, batch: RayBatch, src: np.ndarray) -> np.ndarray:
        """Each shadow ray's value if nothing is in the way (Radiance's srcvalue): the ray
        meets its source's surface (and only it), which is shaded by its own modifiers."""
        m = len(batch)
        if m and src.min() == src.max():        # one source: no grouping, no copies
            index = int(src[0])
            hit, t, point, normal = shapes.aim(self.sources[index].shape, batch.origin,
                                               batch.direction)
            self._count_aims(index, hit)
        elif m and self._all_distant(src):      # distant sources: one test for all
            hit, t, point, normal = shapes.aim_distant(self.table.sloc[src],
                                                       self.table.ss2[src], batch.origin,
                                                       batch.direction)
            self._count_all_aims(src, hit)
        else:
            hit = np.zeros(m, bool)
            t = np.zeros(m)
            point = np.zeros((m, 3))
            normal = np.zeros((m, 3))
            for index in np.unique(src).tolist():
                group = np.flatnonzero(src == index)
                h, tt, p, nn = shapes.aim(self.sources[index].shape, batch.origin[group],
                                          batch.direction[group])
                hit[group], t[group], point[group], normal[group] = h, tt, p, nn
                self._count_aims(index, h)
        value = np.zeros((m, 3))
        if not hit.any():
            return value
        if self._source_surface is None:
            self._source_surface = np.array([s.surface for s in self.sources], np.int64)
        surface = self._source_surface[src]
        if hit.all():
            shading = Shading(batch, point, normal, t, surface, np.zeros((m, 2)))
            return self.ctx.shade_hits(shading)
        index = np.flatnonzero(hit)
        shading = Shading(batch.subset(index), point[index], normal[index], t[index],
                          surface[index], np.zeros((len(index), 2)))
        value[index] = self.ctx.shade_hits(shading)
        return value

    def reset_statistics(self) -> None:
        """Forget the shadow tests' hit counts (Radiance keeps them over a whole picture; rpict
        restarts them for each chunk of pixels, which is what keeps a picture the same however
        many processes trace its chunks, pyrad.render.parallel). Radiance starts every
        source at a 50% hit probability (newsource)."""
        self.tests = np.full(len(self.sources), 2.0)
        self.hits = np.full(len(self.sources), 1.0)
        if self._shadow_cache:
            self._shadow_cache.reset()      # the blockers learned go too; pre-filled ones stay

    @contextlib.contextmanager
    def fresh_statistics(self):
        """reset_statistics() for a while: the statistics (and shadow cache) are put back
        afterwards."""
        saved = self.tests, self.hits
        cache = self.shadow_cache
        if cache is not None:
            cache.put_aside()
        self.tests = np.full(len(self.sources), 2.0)
        self.hits = np.full(len(self.sources), 1.0)
        try:
            yield
        finally:
            self.tests, self.hits = saved
            if cache is not None:
                cache.take_back()

    def _all_distant(self, src: np.ndarray) -> bool:
        return bool(self._is_distant(src).all())

    def _count_all_aims(self, src: np.ndarray, hit: np.ndarray) -> None:
        """_count_aims for samples of several sources (src, in sample order)."""
        if hit.all():           # every source earns a credit per sample: one bincount
            earned = np.bincount(src, minlength=len(self.sources))
            self.aim_credit = np.where(self.aim_credit >= 0, self.aim_credit + earned,
                                       self.aim_credit)
            return
        for index in np.unique(src).tolist():
            self._count_aims(index, hit[src == index])

    def _count_aims(self, index: int, hit: np.ndarray) -> None:
        """srcvalue's aiming check: each hit earns one credit, each miss costs AIMREQT; the
        source is reported once when its credit runs out (samples outside a concave polygon
        or off a source's edge)."""
        credit = self.aim_credit[index]
        if credit < 0 or hit.all():
            if credit >= 0:
                self.aim_credit[index] = credit + len(hit)
            return
        running = credit + np.cumsum(np.where(hit, 1, -AIM_REQUIRED))
        if running.min() < 0:
            warn(f"aiming failure for light source \"{self.ctx.scene.surface_name(self.sources[index].surface)}\"")
            self.aim_credit[index] = -1
        else:
            self.aim_credit[index] = int(running[-1])

    # ----- the shadow testing strategy (-dt, -dc) --------------------------------------------

    def _test_shadows(self, shading, known, row, src, coef, potential, batch, synchronous,
                      found, lone) -> None:
        params = self.ctx.params
        lessons = _Lessons()
        if not synchronous and _at_most_per_row(row, len(shading), MIN_SHADOW_TESTS):
            self._queue(batch, row, lone, lessons)  # a point's first two are always tested
            self._learn(lessons)
            return
        order = np.lexsort((-bright(potential), row))
        plan = _TestPlan(row[order], bright(potential[order]), params.direct_certainty,
                         params.direct_threshold / shading.rays.weight,
                         np.zeros(len(shading)) if known is None else bright(known))
        certain = plan.all_certainly_tested()
        if certain.all() and not synchronous:
            self._queue(batch, row, lone, lessons)  # nothing to decide: run with the rest
            self._learn(lessons)
            return
        row, src, coef, potential = row[order], src[order], coef[order], potential[order]
        if lone is not None:
            lone = lone[order]
        batch = batch.subset(order)
        if certain.any():
            idx = np.flatnonzero(certain)
            if synchronous:
                value, _, first_hit = self._shadow_values(batch.subset(idx), src[idx],
                                                          coef[idx], potential[idx])
                np.add.at(found, row[idx], value)
                if lone is not None:
                    learner = lone[idx] & (bright(value) <= FTINY)
                    lessons.add(row, batch, idx[learner], first_hit[learner])
            else:
                self._queue(batch.subset(idx), row[idx],
                            None if lone is None else lone[idx], lessons)
        if not certain.all():
            found += self._run_tests(plan, ~certain, src, coef, potential, batch, lone,
                                     lessons)
        self._learn(lessons)

    def _queue(self, batch, row, lone, lessons) -> None:
        """Queue shadow rays for the work list. Where the shadow cache may learn from them
        they are traced here (the work list shades them without tracing them again) and
        those that meet a surface first that it can cache are lessons: such a surface gives
        a shadow ray nothing (an opaque material, or another source's light)."""
        if lone is None or not lone.any():
            self.ctx.queue(batch)
            return
        hits = self.ctx.tracer.nearest(batch.origin, batch.direction, batch.tmax)
        self.ctx.queue_traced(batch, hits)
        lessons.add(row, batch, np.flatnonzero(lone), np.asarray(hits.surface, np.int64)[lone])

    def _learn(self, lessons: "_Lessons") -> None:
        if lessons.parts and self.shadow_cache is not None:
            self.shadow_cache.learn(*lessons.gathered())

    def _shadow_values(self, batch, src, coef, potential):
        """Trace shadow rays now (through glass, illum...): (their values times coefficients,
        each source's hit ratio right after each test, the surface each ray met first).
        Keeps the sources' hit statistics, updated in the order of the tests as Radiance does
        one test after another."""
        value, first_hit = self._trace_shadows(batch, coef, potential)
        return value, self._record_tests(src, bright(value) > FTINY), first_hit

    def _trace_shadows(self, batch, coef, potential):
        """The shadow rays' values times their coefficients, traced now; zero where a ray
        brings nothing (a hit is a value above FTINY); and the surface each ray met first
        (-1: none). A shadow ray's value depends on nothing but the ray (no random draw:
        spawn never rolls for shadow rays), so rays may be traced before their test is
        decided and the value kept.

        Most rays need no shading: one that meets nothing on its way to a distant source
        brings its potential (srcvalue shaded that very ray's arrival), one that meets a
        surface stopping shadow rays (plastic, metal) brings nothing; only the others
        (glass, illum, local sources' own surfaces, media) are shaded by the integrator."""
        ctx = self.ctx
        hits = ctx.tracer.nearest(batch.origin, batch.direction, batch.tmax)
        ctx.ray_count += len(batch)
        hit = hits.hit
        free = ~hit & self._is_distant(batch.source) & ~batch.cext.any(axis=1)
        value = np.where(free[:, None], potential, 0.0)
        rest = ~free
        if hit.any():
            rest &= ~(hit & self._stops_shadow_rays(hits.surface))
        if rest.any():
            idx = np.flatnonzero(rest)
            value[idx] = ctx.evaluate_traced(batch.subset(idx), _hit_rows(hits, idx)) * coef[idx]
        return (np.where((bright(value) > FTINY)[:, None], value, 0.0),
                np.asarray(hits.surface, np.int64))

    def _is_distant(self, source: np.ndarray) -> np.ndarray:
        """Whether each aimed source index (-1: none) is a distant source."""
        if self._distant_kind is None:
            self._distant_kind = np.array([s.kind == "source" for s in self.sources] + [False],
                                          bool)
        return self._distant_kind[np.where(source >= 0, source, len(self.sources))]

    def _stops_shadow_rays(self, surface: np.ndarray) -> np.ndarray:
        """Whether each hit surface (-1: none) stops every shadow ray whatever else: its
        modifier chain ends in a material that gives them nothing (``stops_shadow_rays``).
        Known per modifier once a ray has met it."""
        modifiers = self.ctx.scene.arrays["surface_modifier"]
        if self._stopping is None:
            self._stopping = np.full(len(self.ctx.scene.modifiers) + 1, -1, np.int8)
        modifier = np.where(surface >= 0, modifiers[np.maximum(surface, 0)], -1)
        modifier = np.where(modifier >= 0, modifier, len(self._stopping) - 1)
        for m in np.unique(modifier[self._stopping[modifier] < 0]).tolist():
            self._stopping[m] = m < len(self._stopping) - 1 and self._chain_stops_shadows(m)
        return self._stopping[modifier] == 1

    def _chain_stops_shadows(self, modifier: int) -> bool:
        chain = self.ctx.chain(modifier)
        return chain.material >= 0 and bool(
            getattr(self.ctx.model(chain.material), "stops_shadow_rays", False))

    def _record_tests(self, src, got):
        """Count these tests (in order) in their sources' hit statistics; returns each
        source's hit ratio right after each test."""
        order = np.argsort(src, kind="stable")
        s, g = src[order], got[order].astype(np.float64)
        starts = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])
        lengths = np.diff(np.r_[starts, len(s)])
        rank = np.arange(len(s)) - np.repeat(starts, lengths)
        cum_hits = np.cumsum(g)
        hits_in_group = cum_hits - np.repeat(np.r_[0.0, cum_hits][starts], lengths)
        ratio = np.empty(len(src))
        ratio[order] = (self.hits[s] + hits_in_group) / (self.tests[s] + rank + 1)
        np.add.at(self.tests, src, 1.0)
        np.add.at(self.hits, src[got], 1.0)
        return ratio

    def _run_tests(self, plan: "_TestPlan", selected, src, coef, potential,
                   batch, lone, lessons) -> np.ndarray:
        """Test shadows of the selected samples' rows in Radiance's order; returns the direct
        value found for every shading row (tested hits plus estimated untested samples).
        The tested misses of lone samples go to ``lessons`` for the shadow cache."""
        n_rows = len(plan.base)
        found = np.zeros((n_rows, 3))
        value = np.zeros((len(src), 3))
        tested = np.zeros(len(src), bool)
        hit = np.zeros(len(src), bool)
        hits_so_far = plan.base.copy()
        hit_weight = np.zeros(n_rows)
        active = selected.copy()                 # samples of rows still being tested
        ahead = _TracedAhead(self, batch, coef, potential)
        while active.any():
            todo = plan.next_tests(active, hits_so_far)
            if not todo.any():
                break
            idx = np.flatnonzero(todo)
            result = ahead.values(idx, plan.may_test_later(active))
            got = bright(result) > FTINY
            ratio_after = self._record_tests(src[idx], got)
            value[idx] = result
            tested[idx] = True
            hit[idx] = got
            # Radiance's hwt: the hit ratio of each tested sample's source after its test
            np.add.at(hit_weight, plan.row[idx], ratio_after)
            np.add.at(hits_so_far, plan.row[idx[got]], bright(result[got]))
            active &= ~plan.stopped_rows(active, todo)
        if lone is not None:
            missed = np.flatnonzero(tested & ~hit & lone)
            if len(missed):
                lessons.add(plan.row, batch, missed, ahead.first_hit[missed])
        rows = plan.row
        ratio = self.hits / self.tests
        np.add.at(found, rows[tested & hit], value[tested & hit])
        row_hits = np.bincount(rows[tested & hit], minlength=n_rows)
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(hit_weight > FTINY, row_hits / np.where(hit_weight > FTINY,
                                                                     hit_weight, 1), 0.5)
        untested = selected & ~tested
        prob = np.minimum(rate[rows[untested]] * ratio[src[untested]], 1.0)
        np.add.at(found, rows[untested], potential[untested] * prob[:, None])
        return found


class _Lessons:
    """Misses the shadow cache learns from, gathered over one call of the test strategy and
    put in the order of their hit points. Within a point the order does not matter: its lone
    samples are of different sources, whose cells are apart."""

    def __init__(self):
        self.parts = []

    def add(self, row, batch: RayBatch, idx: np.ndarray, surface: np.ndarray) -> None:
        """The samples ``idx`` of ``batch`` (their hit points ``row[idx]``)."""
        if len(idx):
            self.parts.append((row[idx], batch.source[idx].astype(np.int64),
                               batch.origin[idx], batch.direction[idx], surface))

    def gathered(self):
        row, src, origin, direction, surface = (np.concatenate(a) for a in zip(*self.parts))
        order = np.argsort(row, kind="stable")
        return src[order], origin[order], direction[order], surface[order]


class _TracedAhead:
    """Shadow values for Radiance's test loop, traced ahead of its decisions.

    The loop (SourceSet._run_tests) decides after each round of tests which samples are
    tested next; tracing each round apart costs a whole work list per round (glass, the
    environment's shading), and with many sources a point in shadow of the brightest takes
    a round for nearly every further sample. So the first SPECULATE_AFTER rounds trace what
    they test, and the next traces every sample its rows may still test; later rounds find
    their values here. The decisions, the tests counted and so the picture are the same as
    tracing round by round; only rays a row stops before are traced in vain."""

    def __init__(self, sources: "SourceSet", batch: RayBatch, coef: np.ndarray,
                 potential: np.ndarray):
        self.sources, self.batch, self.coef, self.potential = sources, batch, coef, potential
        self.value = np.zeros((len(batch), 3))
        self.first_hit = np.full(len(batch), -1, np.int64)
        self.traced = np.zeros(len(batch), bool)
        self.rounds = 0

    def values(self, idx: np.ndarray, later: np.ndarray) -> np.ndarray:
        """The values of samples ``idx`` (sorted); ``later`` marks the samples later rounds
        may test."""
        missing = idx[~self.traced[idx]]
        if len(missing):
            self.rounds += 1
            if self.rounds > SPECULATE_AFTER:
                missing = np.union1d(missing, np.flatnonzero(later & ~self.traced))
            self.value[missing], self.first_hit[missing] = self.sources._trace_shadows(
                self.batch.subset(missing), self.coef[missing], self.potential[missing])
            self.traced[missing] = True
        return self.value[idx]


class _TestPlan:
    """The samples of many hit points, sorted per point by potential (descending), with what
    Radiance's test loop needs: rank, count, window sums (tail of nshadcheck samples)."""

    def __init__(self, row, brt, certainty, threshold_per_row, base):
        self.row = row
        self.brt = brt
        m = len(row)
        starts = np.flatnonzero(np.r_[True, row[1:] != row[:-1]]) if m else np.zeros(0, int)
        lengths = np.diff(np.r_[starts, m])
        first = np.repeat(starts, lengths)
        self.rank = np.arange(m) - first
        self.count = np.repeat(lengths, lengths)
        check = np.floor(self.count.astype(np.float64) ** certainty + 0.5).astype(np.int64)
        cum = np.cumsum(brt)
        seg_total = np.repeat(cum[starts + lengths - 1], lengths)
        tail = seg_total - cum + brt                        # sum of brt from here to the end
        ahead = np.arange(m) + check
        has_ahead = self.rank + check < self.count
        tail_ahead = np.where(has_ahead, tail[np.minimum(ahead, m - 1)], 0.0)
        self.window = tail - tail_ahead
        self.before = cum - brt - np.repeat(np.r_[0.0, cum][starts], lengths)
        self.threshold = threshold_per_row[row]
        self.base = base
        self.tested_upto = np.zeros(m, bool)

    def stop_here(self, hits_before: np.ndarray) -> np.ndarray:
        return (self.rank >= MIN_SHADOW_TESTS) & \
            (self.window < self.threshold * hits_before)

    def all_certainly_tested(self) -> np.ndarray:
        """Samples of rows whose every sample is tested whatever the shadow results: even if
        all earlier tests hit, the untested remainder never falls below the threshold."""
        could_stop = self.stop_here(self.base[self.row] + self.before)
        row_could = np.bincount(self.row[could_stop], minlength=len(self.base)) > 0
        return ~row_could[self.row]

    def next_tests(self, active: np.ndarray, hits_so_far: np.ndarray) -> np.ndarray:
        """The samples certainly tested next, given the results so far: from each active
        row's first untested sample up to where stopping becomes possible."""
        pending = active & ~self.tested_upto
        if not pending.any():
            return pending
        # upper bound of the value found before each pending sample: all pending ones hit
        idx = np.flatnonzero(pending)
        first_pending = self._first_of_row(idx)
        upper = hits_so_far[self.row[idx]] + self.before[idx] - self.before[first_pending]
        could = self.stop_here_at(idx, upper)
        # a row stops at its first sample that could stop; testing goes up to there, and
        # when that is the first pending sample the stop is certain (exact hits before it)
        blocked = np.zeros(len(idx), bool)
        if could.any():
            rows_c = self.row[idx[could]]
            first_stop = np.full(len(self.base), np.iinfo(np.int64).max)
            np.minimum.at(first_stop, rows_c, self.rank[idx[could]])
            blocked = self.rank[idx] >= first_stop[self.row[idx]]
        todo = np.zeros(len(self.row), bool)
        todo[idx[~blocked]] = True
        self._stopping = np.zeros(len(self.base), bool)
        stop_now = blocked & (idx == first_pending)
        self._stopping[self.row[idx[stop_now]]] = True
        self.tested_upto |= todo
        return todo

    def may_test_later(self, active: np.ndarray) -> np.ndarray:
        """After next_tests: the samples a later round may still test (untested, of rows
        not stopping now)."""
        return active & ~self.tested_upto & ~self._stopping[self.row]

    def stopped_rows(self, active: np.ndarray, todo: np.ndarray) -> np.ndarray:
        """Samples of rows that are finished: stopped by the threshold or fully tested."""
        done_row = self._stopping.copy()
        remaining = np.bincount(self.row[active & ~self.tested_upto], minlength=len(self.base))
        done_row |= remaining == 0
        return done_row[self.row]

    def stop_here_at(self, idx, hits_before):
        return (self.rank[idx] >= MIN_SHADOW_TESTS) & \
            (self.window[idx] < self.threshold[idx] * hits_before)

    def _first_of_row(self, idx: np.ndarray) -> np.ndarray:
        """For each index (sorted), the first index of its row within ``idx``."""
        rows = self.row[idx]
        starts = np.r_[True, rows[1:] != rows[:-1]]
        return np.maximum.accumulate(np.where(starts, idx, 0))


def _hit_rows(hits, index: np.ndarray):
    """These rows of a tracer's answer (Tracer.nearest's Hits)."""
    return type(hits)(*(take_rows(getattr(hits, f.name), index) for f in fields(hits)))


def _at_most_per_row(row: np.ndarray, n_rows: int, limit: int) -> bool:
    """Whether no row number occurs more than ``limit`` times."""
    return len(row) <= limit or int(np.bincount(row, minlength=n_rows).max()) <= limit


def _row_of(column: np.ndarray, surface: int) -> int:
    rows = np.flatnonzero(np.asarray(column) == surface)
    return int(rows[0])
