"""Rays per second of pyrad's nearest-hit and shadow queries on a tutorial-like scene:
the numba backend and the numpy reference, 1 vs 2 threads, and the first call's JIT time.

Scene: a room (floor, walls, ceiling as boxes), a table and two boxes, three balls, and a
genworm-like chain of 200 spheres joined by 200 cones (radius varying along a helix), all
built here with numpy so the benchmark needs nothing but pyrad.  Rays: a 1000 x 1000 pinhole
view looking into the room (1M primary rays).  Then the same on the real tutorial scene
(scenes/scene.rad compiled by pyrad oconv, 1000 x 1000 rays of scenes/camera.vp), with shadow
rays from its hit points.

    python benchmarks/bench_trace.py [--rays N] [--repeat K] [--no-reference]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pyrad.geometry.cone import Cones
from pyrad.geometry.sphere import Spheres
from pyrad.render.trace import Tracer

BOX_FACES = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]


def box(lo, hi):
    """12 outward-facing triangles of an axis-aligned box (like genbox)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = np.array([[(hi if (k >> a) & 1 else lo)[a] for a in range(3)] for k in range(8)])
    tris = []
    for a, b, c, d in BOX_FACES:
        tris += [(a, b, c), (a, c, d)]
    return corners, np.array(tris)


def tutorial_like_scene(threads: int, backend: str = "numba") -> Tracer:
    boxes = [((-5, -5, -0.1), (5, 5, 0)), ((-5, -5, 3), (5, 5, 3.1)),      # floor, ceiling
             ((-5.1, -5, 0), (-5, 5, 3)), ((5, -5, 0), (5.1, 5, 3)),       # walls
             ((-5, 5, 0), (5, 5.1, 3)),
             ((-1, -1, 0.7), (1, 1, 0.75)),                                 # table top
             ((-0.95, -0.95, 0), (-0.85, -0.85, 0.7)), ((0.85, 0.85, 0), (0.95, 0.95, 0.7)),
             ((2, 2, 0), (3, 3, 1)), ((-3, 2, 0), (-2.5, 2.5, 2))]
    verts, tris, surf = [], [], []
    for k, (lo, hi) in enumerate(boxes):
        v, t = box(lo, hi)
        tris.append(t + sum(len(x) for x in verts))
        verts.append(v)
        surf.append(np.full(len(t), k))
    t = np.linspace(0, 1, 200)
    spine = np.column_stack([2.5 * np.cos(4 * np.pi * t), -2 + 1.5 * np.sin(4 * np.pi * t),
                             0.3 + 2.2 * t])
    radius = 0.08 + 0.04 * np.sin(6 * np.pi * t)
    balls_c = np.array([[0, 0, 1.0], [0.5, -0.3, 0.9], [-2, -3, 0.5]])
    balls_r = np.array([0.25, 0.15, 0.5])
    nb = len(boxes)
    spheres = Spheres.from_arrays(np.vstack([spine, balls_c]), np.concatenate([radius, balls_r]),
                                  np.zeros(203, bool), nb + np.arange(203))
    cones = Cones.from_arrays(spine[:-1], spine[1:], radius[:-1], radius[1:],
                              np.zeros(199, bool), nb + 203 + np.arange(199))
    return Tracer(np.vstack(verts), np.vstack(tris), np.concatenate(surf), spheres=spheres,
                  cones=cones, threads=threads, backend=backend)


def primary_rays(n: int):
    side = int(np.sqrt(n))
    u, v = np.meshgrid(np.linspace(-1, 1, side), np.linspace(-0.75, 0.75, side))
    eye = np.array([0.0, -4.8, 1.6])
    forward, right, up = np.array([0, 1.0, -0.15]), np.array([1.0, 0, 0]), np.array([0, 0.15, 1.0])
    dirs = forward + u.reshape(-1, 1) * right + v.reshape(-1, 1) * up
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    return np.broadcast_to(eye, dirs.shape).copy(), dirs


def timed(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


FIRST_CALL = """
import time, numpy as np, sys
sys.path.insert(0, {here!r})
from bench_trace import tutorial_like_scene, primary_rays
o, d = primary_rays(100)
tracer = tutorial_like_scene(1)
start = time.perf_counter()
tracer.nearest(o, d)
tracer.occluded(o, d, np.full(len(o), 3.0))
print(time.perf_counter() - start)
"""


def first_call_seconds() -> tuple[float, float]:
    """(compile, cached) seconds of the first nearest + occluded call in a fresh process:
    with an empty numba cache (JIT compilation), then again with the cache it wrote."""
    import os
    import pathlib
    import subprocess
    import sys
    import tempfile
    here = str(pathlib.Path(__file__).resolve().parent)
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        runs = [float(subprocess.run([sys.executable, "-c", FIRST_CALL.format(here=here)],
                                     env=env, check=True, capture_output=True,
                                     text=True).stdout) for _ in range(2)]
    return runs[0], runs[1]


def report(label, tracer, origins, dirs, repeat):
    n = len(origins)
    seconds, hits = timed(lambda: tracer.nearest(origins, dirs), repeat)
    kinds = np.bincount(hits.kind + 1, minlength=5)
    print(f"{label} nearest:  {seconds:6.2f} s  {n / seconds / 1e6:5.2f} Mrays/s"
          f"  (miss {kinds[0]}, triangle {kinds[1]}, sphere {kinds[2]}, cone {kinds[3]})")
    seconds, _ = timed(lambda: tracer.occluded(origins, dirs, np.full(n, 3.0)), repeat)
    print(f"{label} occluded: {seconds:6.2f} s  {n / seconds / 1e6:5.2f} Mrays/s")
    return hits


def tutorial_scene_rays(side: int):
    """The real tutorial scene (scenes/scene.rad through pyrad oconv) and side x side primary
    rays of scenes/camera.vp."""
    import pathlib
    import subprocess
    import sys
    import tempfile
    from pyrad.render.view import View
    from pyrad.scene.compiled import load
    scenes = pathlib.Path(__file__).resolve().parent.parent / "scenes"
    with tempfile.TemporaryDirectory() as tmp:
        octree = pathlib.Path(tmp) / "scene.oct"
        with open(octree, "wb") as out:
            subprocess.run([sys.executable, "-m", "pyrad", "oconv", "scene.rad"], cwd=scenes,
                           stdout=out, check=True)
        scene = load(str(octree))
    view = View()
    view.update_from_string((scenes / "camera.vp").read_text())
    x, y = np.meshgrid((np.arange(side) + 0.5) / side, (np.arange(side) + 0.5) / side)
    origins, dirs, _ = view.prepared().rays(x.ravel(), y.ravel())
    return scene, origins, dirs


def tutorial_report(side: int, reference: bool) -> None:
    scene, origins, dirs = tutorial_scene_rays(side)
    a = scene.arrays
    print(f"tutorial scene (scenes/scene.rad, camera.vp), {len(origins)} primary rays; "
          f"{len(a['triangles'])} triangles, {len(a['sphere_radius'])} spheres, "
          f"{len(a['cone_r0'])} cones; shadow rays: from each hit toward one direction")
    toward = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])
    runs = [("numba", 1), ("numba", 2)] + ([("numpy", 1)] if reference else [])
    for backend, threads in runs:
        tracer = Tracer.from_scene(scene, threads=threads)
        tracer.backend = backend
        tracer.nearest(origins[:100], dirs[:100])
        tracer.occluded(origins[:100], dirs[:100], np.inf)
        seconds, hits = timed(lambda: tracer.nearest(origins, dirs), 2 if backend == "numba" else 1)
        shadow = np.broadcast_to(toward, dirs.shape)
        shadow_s, _ = timed(lambda: tracer.occluded(hits.point, shadow, np.inf),
                            2 if backend == "numba" else 1)
        n = len(origins)
        print(f"{backend}, {threads} thread(s), nearest: {n / seconds / 1e6:5.2f} Mrays/s; "
              f"occluded (shadow rays): {n / shadow_s / 1e6:5.2f} Mrays/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the (slow) numpy reference backend")
    args = parser.parse_args()
    origins, dirs = primary_rays(args.rays)
    n = len(origins)
    print(f"{n} primary rays; 120 box triangles, 203 spheres, 199 cones")
    compile_s, cached_s = first_call_seconds()
    print(f"first call in a new process: {compile_s:5.2f} s with an empty numba cache "
          f"(JIT compilation), {cached_s:5.2f} s once cached")
    fast = None
    for threads in (1, 2):
        tracer = tutorial_like_scene(threads)
        tracer.nearest(origins[:100], dirs[:100])                 # load the compiled kernels
        tracer.occluded(origins[:100], dirs[:100], np.full(100, 3.0))
        fast = report(f"numba, {threads} thread(s),", tracer, origins, dirs, args.repeat)
    if not args.no_reference:
        for threads in (1, 2):
            tracer = tutorial_like_scene(threads, "numpy")
            ref = report(f"numpy, {threads} thread(s),", tracer, origins, dirs, 1)
            same = all(np.array_equal(getattr(ref, f), getattr(fast, f))
                       for f in ("kind", "primitive", "surface", "t", "point", "normal", "uv"))
            print(f"  numba and numpy hits identical: {same}")
    tutorial_report(int(np.sqrt(args.rays)), not args.no_reference)
    tracer = tutorial_like_scene(1)
    tmax = np.full(n, np.inf)
    seconds, (t_tri, _) = timed(lambda: tracer._triangles_compiled(origins, dirs, tmax), 1)
    print(f"  of which (numba, 1 thread) triangles, Embree + float64 re-intersection: "
          f"{seconds:5.2f} s")
    limit = np.where(np.isfinite(t_tri), np.nextafter(t_tri, -np.inf), tmax)
    tracer.quadrics.nearest_compiled(origins[:10], dirs[:10], 1e-6, limit[:10])   # load it
    seconds, _ = timed(lambda: tracer.quadrics.nearest_compiled(origins, dirs, 1e-6, limit), 1)
    print(f"  of which (numba, 1 thread) quadric BVH up to the triangle:              "
          f"{seconds:5.2f} s")


if __name__ == "__main__":
    main()
