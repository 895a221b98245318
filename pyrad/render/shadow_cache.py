"""Radiance's shadow obstruction cache (SHADCACHE, src/rt/srcobstr.c), for whole batches.

Each source keeps one blocker (a surface, or none) per cell. A distant source's cells are a
2*SHADCACHE square grid over the face of the scene's cube toward it (a shadow ray's cell is
where its origin projects along the source direction); a flat source's (polygon, ring) are
directions over its front hemisphere (a square for the top, two half-panels per side axis); a
spherical one's (sphere, cylinder) are the six faces of a direction cube. Spotlights, glows
(SPROX), skipped sources and virtual ones have no cache.

When a source is first used its cache is filled by casting a grid of rays from the cube face
(or from the source) away from the source, walking past hits that cannot be cached, for the
first MAX2SHADE sources only. Before a source sample that is its source's only part at this
point (si.np == 1) is sampled, the ray is intersected with its cell's blocker: if it meets it
(a local source: before the source itself), the sample is dropped as if it had no brightness.
A shadow test that misses, of a sample alone of its source among the point's samples, records
the surface its ray met first, if that can be cached (``cacheable``: Radiance's srcblocker).

Radiance does all this one ray after another. Here a batch of shadow rays reads the cache as
it was before the batch, and the blockers its misses found are recorded after it, the last
miss of a cell in the batch's order (hit point, then test order) winning. The pre-filled state
depends on the scene alone; SourceSet restores it with the hit statistics for every chunk of
pixels, so a picture does not depend on how many processes trace it.
"""

from __future__ import annotations

import numpy as np

from pyrad.render.source_shapes import DISTANT, FLAT, PROX, SKIP, SPOT
from pyrad.scene.chains import find_material
from pyrad.scene.compiled import OMARGIN, SURFACE_TYPES

SHADCACHE = 20                 # Radiance's cells per side
MAX2SHADE = 200                # sources beyond this many are not pre-filled
FTINY = 1e-6
MAX_WALK = 64                  # hits a pre-fill ray walks past before giving up
# Radiance's isopaque(): the material types given T_OPAQUE in initotypes.c
OPAQUE = frozenset({"light", "spotlight", "plastic", "metal", "plastic2", "metal2", "ashik2",
                    "plasfunc", "metfunc", "transfunc", "plasdata", "metdata", "transdata"})
# The surface kinds with a one-object ray test below. Instances and meshes (Radiance's volumes,
# never cached) are refused by pyrad's compiler; distant sources are no objects.
TESTED_KINDS = ("polygon", "sphere", "bubble", "cone", "cup", "cylinder", "tube", "ring")
NO_CACHE, DISTANT_CACHE, FLAT_CACHE, SPHERE_CACHE = 0, 1, 2, 3


def scene_cube(bounds) -> tuple[np.ndarray, float]:
    """The octree cube (origin, size) as oconv writes it (12 significant digits), which is
    what Radiance's renderers read back."""
    if bounds is None:
        return np.zeros(3), 0.0
    low = [v - OMARGIN for v in bounds[0]]
    high = [v + OMARGIN for v in bounds[1]]
    size = max(h - lo for lo, h in zip(low, high))
    origin = [(h + lo - size) * 0.5 for lo, h in zip(low, high)]
    return np.array([float("%.12g" % v) for v in origin]), float("%.12g" % size)


class ObjectTests:
    """Ray tests against one given surface per ray (Radiance's ofun[].funp), for the kinds
    in TESTED_KINDS, with the tracer's own geometry (its float32 triangles, its quadrics)."""

    def __init__(self, scene, tracer):
        self.tracer = tracer
        n = scene.surface_count
        kinds = np.asarray(scene.arrays["surface_type"])
        code = {name: i for i, name in enumerate(SURFACE_TYPES)}
        self.kind = kinds
        self.tested = np.isin(kinds, [code[k] for k in TESTED_KINDS])
        self._codes = code
        self._row = np.full(n, -1, np.int64)         # row in the tracer's quadric tables
        for table in (tracer.spheres, tracer.cones, tracer.rings):
            if len(table):
                self._row[np.asarray(table.surface, np.int64)] = np.arange(len(table))
        tri_surface = np.asarray(tracer.triangle_surface, np.int64)
        self._tri_order = np.argsort(tri_surface, kind="stable")
        counts = np.bincount(tri_surface, minlength=n)[:n] if len(tri_surface) else \
            np.zeros(n, np.int64)
        self._tri_count = counts
        self._tri_start = np.r_[0, np.cumsum(counts)[:-1]] if n else np.zeros(0, np.int64)
        self._normals = np.asarray(scene.arrays["triangle_normal"], np.float64) \
            if len(tri_surface) else np.zeros((0, 3))
        self._kernel_args = None

    def _kernel(self):
        """The tables of shadow_cache_numba's kernels, made on first use: per surface its
        family (-1: no test) and row in the stacked quadric rows; the triangles in surface
        order as float64 (P,3,3) with their normals."""
        if self._kernel_args is None:
            from pyrad.render import shadow_cache_numba as kernels
            c = self._codes
            family = np.full(len(self.kind), -1, np.int64)
            qrow = np.zeros(len(self.kind), np.int64)
            rows, offset = [np.zeros((0, 9))], 0
            for fam, codes, table in ((kernels.SPHERE, ("sphere", "bubble"), self.tracer.spheres),
                                      (kernels.CONE, ("cone", "cup", "cylinder", "tube"),
                                       self.tracer.cones),
                                      (kernels.RING, ("ring",), self.tracer.rings)):
                sel = np.isin(self.kind, [c[k] for k in codes]) & (self._row >= 0)
                family[sel] = fam
                qrow[sel] = self._row[sel] + offset
                if len(table):
                    r = table.kernel_rows()
                    rows.append(np.pad(r, ((0, 0), (0, 9 - r.shape[1]))))
                    offset += len(table)
            family[(self.kind == c["polygon"]) & (self._tri_count > 0)] = kernels.POLYGON
            tri = self._tri_order
            tri_v = np.ascontiguousarray(self.tracer.vertices[self.tracer.indices[tri]],
                                         np.float64).reshape(-1, 3, 3)
            tri_n = np.ascontiguousarray(self._normals[tri]).reshape(-1, 3) if len(tri) \
                else np.zeros((0, 3))
            self._kernel_args = (family, qrow, np.ascontiguousarray(np.concatenate(rows)),
                                 self._tri_start.astype(np.int64),
                                 self._tri_count.astype(np.int64), tri_v, tri_n)
        return self._kernel_args

    def intersect(self, surface, origins, dirs, tmax) -> np.ndarray:
        """Distance t in (FTINY, tmax) of each ray to its surface; inf where it misses."""
        from pyrad.render.shadow_cache_numba import object_t
        out = np.empty(len(surface))
        object_t(np.ascontiguousarray(surface, np.int64), *self._kernel(),
                 np.ascontiguousarray(origins, np.float64),
                 np.ascontiguousarray(dirs, np.float64),
                 np.ascontiguousarray(np.broadcast_to(tmax, len(surface)), np.float64), out)
        return out

    def blocked(self, obs, source_surface, local, origins, dirs) -> np.ndarray:
        """srcblocked for each ray: it meets obs (>= 0; -1: no blocker) and, where local, not
        its source_surface before it."""
        from pyrad.render.shadow_cache_numba import blocked_rays
        out = np.empty(len(obs), bool)
        blocked_rays(np.ascontiguousarray(obs, np.int64),
                     np.ascontiguousarray(source_surface, np.int64),
                     np.ascontiguousarray(local, bool), *self._kernel(),
                     np.ascontiguousarray(origins, np.float64),
                     np.ascontiguousarray(dirs, np.float64), out)
        return out

    def intersect_numpy(self, surface, origins, dirs, tmax) -> np.ndarray:
        """intersect() in numpy, one group of rays per kind (the reference of the kernel)."""
        t = np.full(len(surface), np.inf)
        kind = self.kind[surface]
        c = self._codes
        for codes, table in (((c["sphere"], c["bubble"]), self.tracer.spheres),
                             ((c["cone"], c["cup"], c["cylinder"], c["tube"]),
                              self.tracer.cones),
                             ((c["ring"],), self.tracer.rings)):
            idx = np.flatnonzero(np.isin(kind, codes))
            if len(idx):
                got = table.intersect(self._row[surface[idx]], origins[idx], dirs[idx],
                                      FTINY, np.inf)
                t[idx] = np.where(got < tmax[idx], got, np.inf)
        idx = np.flatnonzero(kind == c["polygon"])
        if len(idx):
            t[idx] = self._polygons(surface[idx], origins[idx], dirs[idx], tmax[idx])
        return t

    def _polygons(self, surface, origins, dirs, tmax) -> np.ndarray:
        """The polygon's triangles, each ray against all of its own (Moeller-Trumbore);
        a ray within FTINY of the polygon's plane misses, as in Radiance's o_face."""
        count = self._tri_count[surface]
        ray = np.repeat(np.arange(len(surface)), count)
        first = np.repeat(self._tri_start[surface], count)
        within = np.arange(len(ray)) - np.repeat(np.cumsum(count) - count, count)
        tri = self._tri_order[first + within]
        v = self.tracer.vertices[self.tracer.indices[tri]].astype(np.float64)   # (P,3,3)
        o, d = origins[ray], dirs[ray]
        e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o - v[:, 0]
            u = np.einsum("ij,ij->i", s, p) * inv
            q = np.cross(s, e1)
            w = np.einsum("ij,ij->i", d, q) * inv
            tt = np.einsum("ij,ij->i", e2, q) * inv
            facing = np.abs(np.einsum("ij,ij->i", d, self._normals[tri])) > FTINY
            ok = facing & (det != 0) & (u >= 0) & (w >= 0) & (u + w <= 1) & \
                (tt > FTINY) & (tt < tmax[ray])
        t = np.full(len(surface), np.inf)
        np.minimum.at(t, ray[ok], tt[ok])
        return t


class ShadowCache:
    """Every source's cells in one array (``obs``: the cached surface, -1 none)."""

    def __init__(self, ctx, sources, table):
        self.ctx = ctx
        scene = ctx.scene
        self.tests = ObjectTests(scene, ctx.tracer)
        self.table = table
        self.source_surface = np.array([s.surface for s in sources], np.int64)
        self.cacheable_surface = self._cacheable_surfaces(scene)
        ns = len(sources)
        flags = table.flags
        mode = np.where(flags & DISTANT, DISTANT_CACHE,
                        np.where(flags & FLAT, FLAT_CACHE, SPHERE_CACHE))
        self.mode = np.where(flags & (SKIP | PROX | SPOT), NO_CACHE, mode).astype(np.int64)
        s = SHADCACHE
        lengths = np.select([self.mode == DISTANT_CACHE, self.mode == FLAT_CACHE,
                             self.mode == SPHERE_CACHE],
                            [4 * s * s, 3 * s * s + (s & 1) * s * 4, 6 * s * s], 0)
        self.offset = np.r_[0, np.cumsum(lengths)[:-1]].astype(np.int64) if ns else \
            np.zeros(0, np.int64)
        self.length = lengths.astype(np.int64)
        self.usable = self.mode != NO_CACHE
        self.active = bool(self.usable.any())
        total = int(lengths.sum())
        self.pristine = np.full(total, -1, np.int64)
        self.obs = self.pristine.copy()
        self.filled = ~self.usable.copy()
        self._saved: list[np.ndarray] = []      # cells put aside (SourceSet.fresh_statistics)
        self._distant_frame(ns)
        self._sloc = np.ascontiguousarray(table.sloc, np.float64)
        self._all_distant = None        # every source with a cache is distant
        if (self.mode == FLAT_CACHE).any():
            u = table.ss[:, 0] / np.maximum(np.linalg.norm(table.ss[:, 0], axis=1),
                                            1e-300)[:, None]
            self.flat_u = u
            self.flat_v = np.cross(table.ss[:, 2], u)

    def _cacheable_surfaces(self, scene) -> np.ndarray:
        """srcblocker's tests that depend on the surface alone: a kind with a ray test, a
        modifier no antimatter clips, an opaque material."""
        mods = scene.modifiers
        clipped = set()
        surface_mod = np.asarray(scene.arrays["surface_modifier"])
        for m in np.unique(surface_mod[surface_mod >= 0]).tolist():
            material = find_material(mods, m)
            if material >= 0 and mods[material].type == "antimatter":
                clipped.update(v for v in mods[material].refs.values() if v >= 0)
        opaque = np.zeros(len(mods) + 1, bool)
        for m in range(len(mods)):
            material = find_material(mods, m)
            opaque[m] = material >= 0 and mods[material].type in OPAQUE and m not in clipped
        return self.tests.tested & opaque[np.where(surface_mod >= 0, surface_mod, len(mods))]

    def _distant_frame(self, ns: int) -> None:
        cuorg, cusize = scene_cube(self.ctx.scene.bounds)
        self.cusize = cusize
        self.d_ax = np.zeros(ns, np.int64)
        self.d_o = np.zeros((ns, 3))
        self.d_e = np.zeros((ns, 2))
        for i in np.flatnonzero(self.mode == DISTANT_CACHE).tolist():
            sloc = self.table.sloc[i]
            a = np.abs(sloc)
            ax = int(_largest_axis(a[None])[0])
            amax = a[ax]
            ax1, ax2 = (ax + 1) % 3, (ax + 2) % 3
            o = cuorg.copy()
            if sloc[ax] > 0:
                o[ax] += cusize
            if sloc[ax1] < 0:
                o[ax1] += cusize * sloc[ax1] / amax
            if sloc[ax2] < 0:
                o[ax2] += cusize * sloc[ax2] / amax
            self.d_ax[i], self.d_o[i] = ax, o
            with np.errstate(divide="ignore"):
                self.d_e[i] = [1.0 / (cusize * (1.0 + a[ax1] / amax)),
                               1.0 / (cusize * (1.0 + a[ax2] / amax))]

    # ----- cells -------------------------------------------------------------------------

    def cells(self, src, origin, direction) -> np.ndarray:
        """Index into ``obs`` of each shadow ray's cell (-1: none), Radiance's srcobstructp.
        Fills the caches of sources met for the first time."""
        src = np.asarray(src, np.int64)
        self._fill(src)
        local = np.full(len(src), -1, np.int64)
        mode = self.mode[src]
        for kind, method in ((DISTANT_CACHE, self._distant_cells),
                             (FLAT_CACHE, self._flat_cells), (SPHERE_CACHE, self._sphere_cells)):
            idx = np.flatnonzero(mode == kind)
            if len(idx):
                local[idx] = method(src[idx], origin[idx], direction[idx])
        return np.where(local >= 0, self.offset[src] + local, -1)

    def _distant_cells(self, src, origin, direction):
        from pyrad.render.shadow_cache_numba import distant_cells
        out = np.empty(len(src), np.int64)
        distant_cells(np.ascontiguousarray(src, np.int64),
                      np.ascontiguousarray(origin, np.float64), self.d_ax, self.d_o, self.d_e,
                      self._sloc, float(2 * SHADCACHE), out)
        return out

    def _distant_cells_numpy(self, src, origin, direction):
        """_distant_cells in numpy (the reference of the kernel)."""
        s2 = 2 * SHADCACHE
        ax = self.d_ax[src]
        rows = np.arange(len(src))
        ax1, ax2 = (ax + 1) % 3, (ax + 2) % 3
        sloc, o = self.table.sloc[src], self.d_o[src]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (o[rows, ax] - origin[rows, ax]) / sloc[rows, ax]
            c1 = np.trunc(s2 * self.d_e[src, 0] * (origin[rows, ax1] + t * sloc[rows, ax1]
                                                     - o[rows, ax1]))
            c2 = np.trunc(s2 * self.d_e[src, 1] * (origin[rows, ax2] + t * sloc[rows, ax2]
                                                     - o[rows, ax2]))
            ondx = s2 * c1 + c2
            ok = (t > FTINY) & (ondx >= 0) & (ondx < s2 * s2)
        return np.where(ok, np.where(ok, ondx, 0).astype(np.int64), -1)

    def _flat_cells(self, src, origin, direction):
        s = SHADCACHE
        half = ((s + 1) >> 1) * s
        k = s * (0.5 - FTINY)
        sd0 = -np.einsum("ij,ij->i", direction, self.flat_u[src])
        sd1 = -np.einsum("ij,ij->i", direction, self.flat_v[src])
        sd2 = -np.einsum("ij,ij->i", direction, self.table.ss[src, 2])
        m0, m1 = np.abs(sd0), np.abs(sd1)
        with np.errstate(divide="ignore", invalid="ignore"):
            top = s * np.trunc(k * (1 + sd0 / sd2)) + np.trunc(k * (1 + sd1 / sd2))
            side0 = s * s + (sd0 < 0) * half + s * np.trunc(k * (1 - sd2 / m0)) + \
                np.trunc(k * (1 + sd1 / m0))
            side1 = s * s + 2 * half + (sd1 < 0) * half + s * np.trunc(k * (1 - sd2 / m1)) + \
                np.trunc(k * (1 + sd0 / m1))
        ondx = np.where((sd2 >= m0) & (sd2 >= m1), top, np.where(m0 >= m1, side0, side1))
        ok = (sd2 >= 0) & np.isfinite(ondx)
        return np.where(ok, np.where(ok, ondx, 0).astype(np.int64), -1)

    def _sphere_cells(self, src, origin, direction):
        s = SHADCACHE
        k = s * (0.5 - FTINY)
        ax = _largest_axis(np.abs(direction))
        rows = np.arange(len(src))
        amax = np.abs(direction[rows, ax])
        d1 = direction[rows, (ax + 1) % 3] / amax
        d2 = direction[rows, (ax + 2) % 3] / amax
        ondx = 2 * s * s * ax + (direction[rows, ax] < 0) * s * s + \
            s * np.trunc(k * (1 + d1)) + np.trunc(k * (1 + d2))
        return ondx.astype(np.int64)

    # ----- reading and learning ----------------------------------------------------------

    def blocked(self, src, origin, direction) -> np.ndarray:
        """srcblocked: whether each shadow ray meets its cell's blocker (before its source,
        for a local source)."""
        src = np.asarray(src, np.int64)
        if self._distant_only(src):
            from pyrad.render.shadow_cache_numba import blocked_distant
            self._fill(src)
            out = np.empty(len(src), bool)
            blocked_distant(src, np.ascontiguousarray(origin, np.float64),
                            np.ascontiguousarray(direction, np.float64), self.d_ax, self.d_o,
                            self.d_e, self._sloc, float(2 * SHADCACHE), self.offset, self.obs,
                            *self.tests._kernel(), out)
            return out
        cell = self.cells(src, origin, direction)
        obs = np.where(cell >= 0, self.obs[np.maximum(cell, 0)], -1)
        return self.tests.blocked(obs, self.source_surface[src],
                                  self.mode[src] != DISTANT_CACHE, origin, direction)

    def _distant_only(self, src) -> bool:
        if self._all_distant is None:
            self._all_distant = bool((self.mode[self.usable] == DISTANT_CACHE).all())
        return self._all_distant or bool((self.mode[src] == DISTANT_CACHE).all())

    def learn(self, src, origin, direction, surface) -> None:
        """srcblocker for these misses, in order: record each ray's first-hit surface where
        it can be cached (the last of a cell wins)."""
        keep = surface >= 0
        keep[keep] = self.cacheable_surface[surface[keep]]
        keep &= self.usable[src] & (surface != self.source_surface[src])
        if not keep.any():
            return
        idx = np.flatnonzero(keep)
        if self._distant_only(src[idx]):
            from pyrad.render.shadow_cache_numba import record_distant
            self._fill(src[idx])
            record_distant(np.ascontiguousarray(src[idx], np.int64),
                           np.ascontiguousarray(origin[idx], np.float64), self.d_ax, self.d_o,
                           self.d_e, self._sloc, float(2 * SHADCACHE), self.offset,
                           np.ascontiguousarray(surface[idx], np.int64), self.obs)
            return
        cell = self.cells(src[idx], origin[idx], direction[idx])
        self._record(self.obs, cell, surface[idx])

    @staticmethod
    def _record(obs, cell, surface) -> None:
        ok = cell >= 0
        cell, surface = cell[ok], surface[ok]
        if len(cell):
            rev_cell = cell[::-1]
            uniq, last = np.unique(rev_cell, return_index=True)
            obs[uniq] = surface[::-1][last]

    def reset(self) -> None:
        self.obs = self.pristine.copy()

    def put_aside(self) -> None:
        self._saved.append(self.obs)
        self.reset()

    def take_back(self) -> None:
        self.obs = self._saved.pop()

    # ----- pre-filling (initobscache, castshadow) -----------------------------------------

    def _fill(self, src: np.ndarray) -> None:
        if self.filled[src].all():
            return
        for i in np.unique(src[~self.filled[src]]).tolist():
            self.filled[i] = True
            if i >= MAX2SHADE:
                continue
            origins, dirs = self._casts(i)
            cell, surface = self._cast_shadows(i, origins, dirs)
            start, stop = self.offset[i], self.offset[i] + self.length[i]
            self._record(self.pristine, cell, surface)
            # the working cells, and any put aside, have this source's pristine cells
            for obs in [self.obs, *self._saved]:
                obs[start:stop] = self.pristine[start:stop]

    def _casts(self, i: int):
        """The pre-fill rays of source i, in Radiance's order (its loops count down)."""
        s = SHADCACHE
        sloc = self.table.sloc[i]
        mode = self.mode[i]
        if mode == DISTANT_CACHE:
            ax = int(self.d_ax[i])
            ax1, ax2 = (ax + 1) % 3, (ax + 2) % 3
            ii, jj = np.meshgrid(np.arange(2 * s)[::-1], np.arange(2 * s)[::-1], indexing="ij")
            ii, jj = ii.ravel(), jj.ravel()
            origins = np.tile(self.d_o[i], (len(ii), 1))
            origins[:, ax1] += (ii + 0.5) / (2 * s * self.d_e[i, 0])
            origins[:, ax2] += (jj + 0.5) / (2 * s * self.d_e[i, 1])
            return origins, np.tile(-sloc, (len(ii), 1))
        if mode == FLAT_CACHE:
            n, u, v = self.table.ss[i, 2], self.flat_u[i], self.flat_v[i]
            origin = sloc + 0.01 * self.table.srad[i] * n
            ii, jj = np.meshgrid(np.arange(s)[::-1], np.arange(s)[::-1], indexing="ij")
            di, dj = 2.0 / s * (ii.ravel() + 0.5) - 1, 2.0 / s * (jj.ravel() + 0.5) - 1
            dirs = [n + di[:, None] * u + dj[:, None] * v]
            ii, jj = np.meshgrid(np.arange(s)[::-1], np.arange(s >> 1)[::-1], indexing="ij")
            di, dj = 2.0 / s * (ii.ravel() + 0.5) - 1, 1 - 2.0 / s * (jj.ravel() + 0.5)
            for a, b in ((u, v), (v, u)):           # k = 1, then k = 0
                d = a + di[:, None] * b + dj[:, None] * n
                d /= np.linalg.norm(d, axis=1, keepdims=True)
                mirrored = 2 * (d @ n)[:, None] * n - d
                dirs.append(np.stack([d, mirrored], axis=1).reshape(-1, 3))
            dirs = np.concatenate(dirs)
            dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
            return np.tile(origin, (len(dirs), 1)), dirs
        dirs = []
        ii, jj = np.meshgrid(np.arange(s)[::-1], np.arange(s)[::-1], indexing="ij")
        for k in range(5, -1, -1):
            ax, ax1, ax2 = k % 3, (k + 1) % 3, (k + 2) % 3
            d = np.zeros((s * s, 3))
            d[:, ax] = 1.0 if k < 3 else -1.0
            d[:, ax1] = 2.0 / s * (ii.ravel() + 0.5) - 1
            d[:, ax2] = 2.0 / s * (jj.ravel() + 0.5) - 1
            dirs.append(d)
        dirs = np.concatenate(dirs)
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        return sloc + 1.05 * self.table.srad[i] * dirs, dirs

    def _cast_shadows(self, i: int, origins, dirs):
        """castshadow for every ray: the cell and surface of the first cacheable blocker,
        walking past the others (cell -1 where there is none)."""
        m = len(origins)
        cell = np.full(m, -1, np.int64)
        surface = np.full(m, -1, np.int64)
        todo = np.arange(m)
        org = origins.copy()
        for _ in range(MAX_WALK):
            if not len(todo):
                break
            hits = self.ctx.tracer.nearest(org[todo], dirs[todo], None)
            hit = hits.hit
            surf = np.asarray(hits.surface, np.int64)
            good = hit & (surf != self.source_surface[i])
            good[good] = self.cacheable_surface[surf[good]]
            if good.any():
                g = todo[good]
                # the ray turned round, as if aimed at the source from one unit before the hit
                back = -dirs[g]
                cell[g] = self.cells(np.full(len(g), i), hits.point[good] + back, back)
                surface[g] = surf[good]
            walk = hit & ~good
            org[todo[walk]] = hits.point[walk] + FTINY * dirs[todo[walk]]
            todo = todo[walk]
        return cell, surface


def _largest_axis(a: np.ndarray) -> np.ndarray:
    """The axis of each row's largest component, ties to the higher axis (Radiance's loops
    count down and take a strictly larger one)."""
    ax = np.full(len(a), 2, np.int64)
    ax = np.where(a[:, 1] > a[:, 2], 1, ax)
    best = np.maximum(a[:, 1], a[:, 2])
    return np.where(a[:, 0] > best, 0, ax)
