"""The nearest-hit ray query: triangles through Embree, quadrics exactly, one answer per ray.

Polygons arrive triangulated (float32 vertices, int32 indices, each triangle tagged with the
surface it came from).  Spheres, cones and rings arrive as exact tables (pyrad.geometry.sphere,
.cone, .ring) and are never tessellated.  ``Tracer.nearest`` returns a ``Hits`` structure of
arrays; ``Tracer.occluded`` answers shadow rays.

Self-intersection policy (Radiance's, src/rt/raytrace.c rayreject): a hit counts only when
FTINY < t <= tmax, with FTINY = 1e-6 and t measured from the unmodified origin along the
(unit) direction.  Radiance starts a reflected or transmitted ray exactly at the parent's hit
point; the FTINY floor is what keeps it off its own surface.  Quadrics are solved in float64
and obey that rule directly.  Embree works in float32, so its answer is only a candidate:
  * the ray is handed to Embree from ``origin + FTINY * dir`` (Embree has no tnear argument);
  * the candidate triangle is re-intersected in float64 against the plane of its vertices,
    which gives the exact t, point and normal;
  * if that exact t is <= FTINY, Embree has re-found the surface the ray starts on (float32
    rounding of the origin put it on the wrong side); the ray is retraced from a start moved
    off that triangle's plane, ``s * S`` across it to the side the ray goes (and FTINY
    along), with S = 1 + max |origin component| and s = 1e-6, 1e-5, 1e-4, the largest
    float32 rounding of the origin being about 6e-8 S.  A float32 ray starting on the far
    side of the plane can never cross it again, however closely it grazes it: a push along
    the ray would move a ray leaving a wall at a grazing angle (a jittered sun) almost not
    at all off the wall, and all three retries found the wall again, so the ray was lost
    and saw the sky through a closed room.  A genuine triangle within that push of the
    plane is lost only on those retraced rays.
The float64 re-intersection makes triangle distances agree with Radiance to about float32
vertex rounding (1e-7 relative), far inside 1e-5.

Two backends compute the same answers bit for bit: ``backend="numba"`` runs the per-chunk work
after Embree in compiled kernels (pyrad.render.trace_kernels, quadric BVH in
pyrad.geometry.quadric_numba) that release the GIL, so the worker threads scale;
``backend="numpy"`` is the vectorized reference the tests compare it with.  The default,
``"auto"``, is numpy until the process has traced enough to repay loading numba (importing it
and loading the cached kernels cost about 0.4 s; a first compilation on a new machine several
seconds, once: the machine code is cached under __pycache__), then numba.  So a short rtrace
run never loads numba, and importing pyrad never does.
"""

from __future__ import annotations

import concurrent.futures
import sys
import threading
from dataclasses import dataclass

import numpy as np

from pyrad.errors import PyradError
from pyrad.geometry.cone import Cones
from pyrad.geometry.quadratic import FTINY, dot3
from pyrad.geometry.quadric_bvh import QuadricIndex
from pyrad.geometry.ring import Rings
from pyrad.geometry.sphere import Spheres
from pyrad.render.rays import all_true, any_true

MISS, TRIANGLE, SPHERE, CONE, RING = -1, 0, 1, 2, 3
RETRY_PUSH = (1e-6, 1e-5, 1e-4)
CHUNK = 1 << 12   # rays per work item: bounds memory and stays in cache (measured best)
BACKENDS = ("auto", "numba", "numpy")
# "auto" switches to numba once the numpy work so far is worth this many rays (each query
# counting as AUTO_QUERY_RAYS more: small queries cost the numpy traversal its rounds)
AUTO_SWITCH_RAYS = 100_000
AUTO_QUERY_RAYS = 250
_auto_effort = 0
_embree_started = False     # Embree (and its TBB threads) used in this process
EMBREE_FAR = np.float32(3e38)


@dataclass
class Hits:
    """Nearest hits of a batch of rays (structure of arrays, one entry per ray).

    kind: MISS, TRIANGLE, SPHERE, CONE (cone/cup/cylinder/tube) or RING.
    primitive: triangle index or row of the kind's table (-1 on a miss).
    surface: the caller's surface index of what was hit (-1 on a miss).
    t: distance along the unit direction (inf on a miss).
    point: origin + t dir, float64 (the origin on a miss, as rtrace -op prints it).
    normal: unit geometric normal with Radiance's orientation, not flipped toward the ray
        (zero on a miss, as rtrace -oN prints it).
    uv: barycentric (u, v) of triangle hits (Embree's, weight of vertex 1 and 2); 0 otherwise.
    """

    kind: np.ndarray
    primitive: np.ndarray
    surface: np.ndarray
    t: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    uv: np.ndarray

    @classmethod
    def allocate(cls, n: int) -> "Hits":
        return cls(np.full(n, MISS, np.int8), np.full(n, -1, np.int64),
                   np.full(n, -1, np.int32), np.full(n, np.inf), np.zeros((n, 3)),
                   np.zeros((n, 3)), np.zeros((n, 2)))

    @property
    def hit(self) -> np.ndarray:
        return self.kind != MISS


class Tracer:
    """Nearest-hit and shadow queries over one scene's triangles and quadrics."""

    def __init__(self, vertices=None, indices=None, triangle_surface=None, *,
                 spheres: Spheres | None = None, cones: Cones | None = None,
                 rings: Rings | None = None, triangle_normal=None, threads: int = 2,
                 backend: str = "auto"):
        self.vertices = np.zeros((0, 3), np.float32) if vertices is None else \
            np.ascontiguousarray(vertices, np.float32).reshape(-1, 3)
        self.indices = np.zeros((0, 3), np.int32) if indices is None else \
            np.ascontiguousarray(indices, np.int32).reshape(-1, 3)
        ntri = len(self.indices)
        self.triangle_surface = np.arange(ntri, dtype=np.int32) if triangle_surface is None \
            else np.asarray(triangle_surface, np.int32).reshape(-1)
        if len(self.triangle_surface) != ntri:
            raise PyradError(f"Tracer: {ntri} triangles but {len(self.triangle_surface)} "
                             "triangle surfaces")
        if ntri and (self.indices.min() < 0 or self.indices.max() >= len(self.vertices)):
            raise PyradError("Tracer: triangle index out of range of the vertex array")
        self.spheres = spheres if spheres is not None else Spheres.empty()
        self.cones = cones if cones is not None else Cones.empty()
        self.rings = rings if rings is not None else Rings.empty()
        self.threads = max(1, int(threads))
        if backend not in BACKENDS:
            raise PyradError(f"Tracer: unknown backend {backend!r} (use one of {BACKENDS})")
        self.backend = backend
        self._prepare_triangles(triangle_normal)
        # family k of the index is kind k + 1 (SPHERE, CONE, RING)
        self.quadrics = QuadricIndex([self.spheres, self.cones, self.rings])
        self._quadric_tables = (self.spheres, self.cones, self.rings)

    @classmethod
    def from_scene(cls, scene, threads: int = 2) -> "Tracer":
        """A tracer over a compiled scene's arrays (pyrad.scene.compiled.Scene)."""
        a = scene.arrays
        return cls(a["vertices"], a["triangles"], a["triangle_surface"],
                   triangle_normal=a["triangle_normal"],
                   spheres=Spheres.from_arrays(a["sphere_center"], a["sphere_radius"],
                                               a["sphere_inward"], a["sphere_surface"]),
                   cones=Cones.from_arrays(a["cone_p0"], a["cone_p1"], a["cone_r0"],
                                           a["cone_r1"], a["cone_inward"], a["cone_surface"]),
                   rings=Rings.from_arrays(a["ring_center"], a["ring_normal"], a["ring_r0"],
                                           a["ring_r1"], a["ring_surface"]),
                   threads=threads)

    def _prepare_triangles(self, polygon_normal) -> None:
        """Float64 planes of the triangles (for exact distances) and the normals reported:
        the polygon's own normal when given (Radiance shades a polygon with its plane's
        normal), else the triangle's, both by the right-hand rule of the vertex order."""
        v = self.vertices.astype(np.float64)[self.indices] if len(self.indices) else \
            np.zeros((0, 3, 3))
        cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])   # right hand: Radiance's side
        area2 = np.linalg.norm(cross, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.tri_normal = np.where(area2[:, None] > 0, cross / area2[:, None], 0.0)
        self.tri_offset = np.einsum("ij,ij->i", self.tri_normal, v[:, 0]) if len(v) else np.zeros(0)
        self.report_normal = self.tri_normal
        if polygon_normal is not None and len(v):
            given = np.asarray(polygon_normal, np.float64).reshape(-1, 3)
            length = np.linalg.norm(given, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                given = given / length[:, None]
            self.report_normal = np.where((length > 0)[:, None], given, self.tri_normal)
        self._embree = None
        self._embree_lock = threading.Lock()

    @property
    def embree(self):
        """Embree's scene of the triangles (None without triangles), built on first use, so
        that a tracer made before fork() gives each process its own: Embree's TBB threads do
        not survive a fork."""
        if self._embree is None and len(self.indices):
            with self._embree_lock:
                if self._embree is None:
                    from embreex import rtcore_scene
                    from embreex.mesh_construction import TriangleMesh
                    global _embree_started
                    _embree_started = True
                    scene = rtcore_scene.EmbreeScene()
                    TriangleMesh(scene, self.vertices, self.indices)
                    self._embree = scene
        return self._embree

    # ---- public queries -----------------------------------------------------------------
    def nearest(self, origins, dirs, tmax=None) -> Hits:
        """Nearest hit of each ray with FTINY < t <= tmax (tmax None or inf: unlimited)."""
        origins, dirs, tmax = self._check_rays(origins, dirs, tmax)
        hits = Hits.allocate(len(origins))
        chunk = self._nearest_chunk_compiled if self._compiled(len(origins)) else \
            self._nearest_chunk
        self._run_chunks(lambda s: chunk(origins[s], dirs[s], tmax[s], hits, s), len(origins))
        return hits

    def occluded(self, origins, dirs, tmax) -> np.ndarray:
        """True where something lies at FTINY < t < tmax (a shadow ray to a source at tmax)."""
        origins, dirs, tmax = self._check_rays(origins, dirs, tmax)
        result = np.zeros(len(origins), bool)

        def work(s):
            t = self._nearest_t(origins[s], dirs[s], tmax[s])[0]
            result[s] = t < tmax[s]

        def work_compiled(s):
            t_tri = self._triangles_compiled(origins[s], dirs[s], tmax[s])[0]
            self._kernels().finish_occluded(origins[s], dirs[s], tmax[s], t_tri,
                                            self.quadrics.kernel_arguments(), result[s])
        self._run_chunks(work_compiled if self._compiled(len(origins)) else work, len(origins))
        return result

    # ---- internals ----------------------------------------------------------------------
    @staticmethod
    def _check_rays(origins, dirs, tmax):
        origins = np.ascontiguousarray(origins, np.float64).reshape(-1, 3)
        dirs = np.ascontiguousarray(dirs, np.float64).reshape(-1, 3)
        if len(origins) != len(dirs):
            raise PyradError(f"Tracer: {len(origins)} origins but {len(dirs)} directions")
        if not (all_true(np.isfinite(origins)) and all_true(np.isfinite(dirs))):
            raise PyradError("Tracer: ray origins and directions must be finite")
        # read-only input would make numba compile (and cache) a second copy of each kernel
        origins = origins if origins.flags.writeable else origins.copy()
        dirs = dirs if dirs.flags.writeable else dirs.copy()
        tmax = np.full(len(origins), np.inf) if tmax is None else \
            np.broadcast_to(np.asarray(tmax, np.float64), (len(origins),)).copy()
        tmax[np.isnan(tmax)] = np.inf
        return origins, dirs, tmax

    def _run_chunks(self, work, n: int) -> None:
        run_threaded(work, [slice(i, min(i + CHUNK, n)) for i in range(0, n, CHUNK)],
                     self.threads)

    def _nearest_t(self, origins, dirs, tmax):
        """(t, kind, primitive) of the nearest hit of each ray of one chunk."""
        t_tri, tri = self._triangles(origins, dirs, tmax)
        limit = np.minimum(tmax, t_tri)   # quadrics must beat the triangle (ties: triangle)
        with np.errstate(invalid="ignore"):
            limit = np.where(np.isfinite(t_tri), np.nextafter(t_tri, -np.inf), limit)
        q = self.quadrics.nearest(origins, dirs, np.full(len(origins), FTINY), limit)
        use_q = q.family >= 0
        t = np.where(use_q, q.t, t_tri)
        kind = np.where(use_q, q.family.astype(np.int8) + SPHERE,
                        np.where(tri >= 0, TRIANGLE, MISS)).astype(np.int8)
        prim = np.where(use_q, q.row, tri)
        return t, kind, prim

    def _nearest_chunk(self, origins, dirs, tmax, hits: Hits, s: slice) -> None:
        t, kind, prim = self._nearest_t(origins, dirs, tmax)
        point = origins + np.where(np.isfinite(t), t, 0.0)[:, None] * dirs
        normal = np.zeros_like(point)
        surface = np.full(len(t), -1, np.int32)
        uv = np.zeros((len(t), 2))
        tri = kind == TRIANGLE
        normal[tri] = self.report_normal[prim[tri]]
        surface[tri] = self.triangle_surface[prim[tri]]
        if any_true(tri):
            uv[tri] = _barycentric(self.vertices, self.indices, prim[tri], point[tri])
        for k, table in zip((SPHERE, CONE, RING), self._quadric_tables):
            sel = kind == k
            if any_true(sel):
                normal[sel] = table.normals(prim[sel], point[sel])
                surface[sel] = table.surface[prim[sel]]
        hits.kind[s], hits.primitive[s], hits.surface[s] = kind, prim, surface
        hits.t[s], hits.point[s], hits.normal[s], hits.uv[s] = t, point, normal, uv

    def _triangles(self, origins, dirs, tmax):
        """Exact (float64) t and index of the nearest triangle hit, Embree finding it."""
        n = len(origins)
        t_best = np.full(n, np.inf)
        tri_best = np.full(n, -1, np.int64)
        if self.embree is None or n == 0:
            return t_best, tri_best
        scale = 1.0 + np.abs(origins).max(axis=1)
        todo = np.arange(n)
        push = np.full(n, FTINY)
        across = np.zeros((n, 3))       # retries: off the plane Embree found again
        for attempt in range(len(RETRY_PUSH) + 1):
            o, d, p = origins[todo], dirs[todo], push[todo]
            start = ((o + across[todo]) + p[:, None] * d).astype(np.float32)
            far = np.minimum((tmax[todo] - p) * (1 + 1e-6), EMBREE_FAR).astype(np.float32)
            far = np.maximum(far, np.float32(0))
            prim = self.embree.run(start, d.astype(np.float32), dists=far,
                                   query="INTERSECT").astype(np.int64)
            hit = prim >= 0
            t_exact = np.full(len(todo), np.inf)
            nrm = self.tri_normal[prim[hit]]
            with np.errstate(invalid="ignore", divide="ignore"):
                t_exact[hit] = (self.tri_offset[prim[hit]] - dot3(nrm, o[hit])) / dot3(nrm, d[hit])
            good = hit & (t_exact > FTINY) & (t_exact <= tmax[todo])
            t_best[todo[good]] = t_exact[good]
            tri_best[todo[good]] = prim[good]
            retry = hit & ~good & ~(t_exact > tmax[todo])
            if attempt == len(RETRY_PUSH) or not any_true(retry):
                break
            across[todo[retry]] = off_plane(self.tri_normal[prim[retry]], d[retry],
                                            RETRY_PUSH[attempt] * scale[todo[retry]])
            todo = todo[retry]
        return t_best, tri_best

    # ---- the compiled backend (same answers; pyrad.render.trace_kernels) -----------------
    def _compiled(self, n: int) -> bool:
        """Whether this query of n rays runs the numba kernels (see "auto" above)."""
        global _auto_effort
        if self.backend != "auto":
            return self.backend == "numba"
        if "pyrad.render.trace_kernels" in sys.modules:
            return True
        _auto_effort += n + AUTO_QUERY_RAYS
        return _auto_effort >= AUTO_SWITCH_RAYS

    def load_kernels(self) -> None:
        """Load the compiled backend now, without tracing a ray or building Embree: a process
        about to fork workers does it once for all of them (numba's first kernel costs about
        half a second to load). The "numpy" backend stays as it is."""
        if self.backend == "numpy":
            return
        k = self._kernels()
        rays, none = np.zeros((0, 3)), np.zeros(0)
        hits = Hits.allocate(0)
        k.finish_nearest(rays, rays, none, none, np.zeros(0, np.int64),
                         self.quadrics.kernel_arguments(), self._triangle_arguments(),
                         hits.kind, hits.primitive, hits.surface, hits.t, hits.point,
                         hits.normal, hits.uv)
        k.finish_occluded(rays, rays, none, none, self.quadrics.kernel_arguments(),
                          np.zeros(0, bool))

    @staticmethod
    def _kernels():
        from pyrad.render import trace_kernels   # imports numba: only when first needed
        return trace_kernels

    def _triangle_arguments(self):
        if getattr(self, "_tri_args", None) is None:
            c = np.ascontiguousarray
            self._tri_args = (self.vertices, self.indices, c(self.report_normal, np.float64),
                              c(self.triangle_surface))
        return self._tri_args

    def _nearest_chunk_compiled(self, origins, dirs, tmax, hits: Hits, s: slice) -> None:
        t_tri, tri = self._triangles_compiled(origins, dirs, tmax)
        self._kernels().finish_nearest(
            origins, dirs, tmax, t_tri, tri, self.quadrics.kernel_arguments(),
            self._triangle_arguments(), hits.kind[s], hits.primitive[s], hits.surface[s],
            hits.t[s], hits.point[s], hits.normal[s], hits.uv[s])

    def _triangles_compiled(self, origins, dirs, tmax):
        """_triangles with the ray preparation and float64 re-intersection compiled; the rare
        retried rays (see the module docstring) go round again in numpy-sized subsets."""
        n = len(origins)
        if self.embree is None or n == 0:
            return np.full(n, np.inf), np.full(n, -1, np.int64)
        k = self._kernels()
        start, dir32, far = k.embree_rays(origins, dirs, np.full(n, FTINY), tmax)
        prim = self.embree.run(start, dir32, dists=far, query="INTERSECT")
        t_best, tri_best, retry = k.exact_triangles(prim, origins, dirs, tmax, self.tri_normal,
                                                    self.tri_offset)
        todo = np.flatnonzero(retry)
        found_again = prim[todo].astype(np.int64)
        for push in RETRY_PUSH:
            if not todo.size:
                break
            o, d, tm = origins[todo], dirs[todo], tmax[todo]
            scale = 1.0 + np.abs(o).max(axis=1)
            moved = o + off_plane(self.tri_normal[found_again], d, push * scale)
            start, dir32, far = k.embree_rays(moved, d, np.full(len(todo), FTINY), tm)
            prim = self.embree.run(start, dir32, dists=far, query="INTERSECT")
            t, tri, retry = k.exact_triangles(prim, o, d, tm, self.tri_normal, self.tri_offset)
            t_best[todo], tri_best[todo] = t, tri
            todo, found_again = todo[retry], prim[retry].astype(np.int64)
        return t_best, tri_best


def off_plane(normal: np.ndarray, dirs: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Offsets (N,3) of ``distance`` across planes of these normals, to the side the rays
    go (for a retried ray: away from the plane Embree found again)."""
    side = np.where(dot3(normal, dirs) < 0.0, -1.0, 1.0)
    return (side * distance)[:, None] * normal


def embree_started() -> bool:
    """Whether this process has built an Embree scene (after which fork() is unsafe)."""
    return _embree_started


_POOLS: dict[int, concurrent.futures.ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()
POOL_PREFIX = "pyrad-trace"


def run_threaded(work, items: list, threads: int) -> None:
    """work(item) for every item, on the shared pool of ``threads`` threads (for work that
    releases the GIL: the compiled kernels). Called from one of the pool's own threads (a
    callback tracing more rays) it runs inline: waiting on the pool from inside it could
    deadlock it."""
    inside_pool = threading.current_thread().name.startswith(POOL_PREFIX)
    if threads == 1 or len(items) <= 1 or inside_pool:
        for item in items:
            work(item)
        return
    list(_pool(threads).map(work, items))


def _pool(threads: int) -> concurrent.futures.ThreadPoolExecutor:
    """One long-lived worker pool per thread count (starting threads per query costs more
    than a small batch's whole trace)."""
    with _POOLS_LOCK:
        if threads not in _POOLS:
            _POOLS[threads] = concurrent.futures.ThreadPoolExecutor(
                threads, thread_name_prefix=POOL_PREFIX)
        return _POOLS[threads]


def _barycentric(vertices, indices, tri, points):
    """(u, v) weights of vertices 1 and 2 at points in their triangles (float64)."""
    v = vertices.astype(np.float64)[indices[tri]]
    e1, e2, w = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], points - v[:, 0]
    d11, d12, d22 = dot3(e1, e1), dot3(e1, e2), dot3(e2, e2)
    w1, w2 = dot3(w, e1), dot3(w, e2)
    det = d11 * d22 - d12 * d12
    with np.errstate(invalid="ignore", divide="ignore"):
        u = (d22 * w1 - d12 * w2) / det
        vv = (d11 * w2 - d12 * w1) / det
    return np.nan_to_num(np.stack([u, vv], axis=1))
