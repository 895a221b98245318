"""Benchmark: pyrad rpict against Radiance's rpict on the tutorial scene (a script, not a test).

    python benchmarks/bench_rpict.py [--size 2400] [--big 4000] [--skip-big]

Compiles scenes/scene.rad with pyrad oconv and with Radiance's oconv, then renders
`rpict -vf camera.vp -x N -y N -ps 1 -ss 8 -ab 0` with both in fresh processes (under GNU time,
for peak resident memory) and prints wall seconds, rays per second (the ray counts both report
with -t) and their agreement (both pictures reduced to about 128x128 by box filtering, then
Radiance's relative-difference rule: RMS and maximum of |a-b|/((a+b)/2), denominator floored at
0.007 of the mean). pyrad runs twice: with its default worker processes (one per CPU) and
with PYRAD_PROCESSES=1. pyrad's start-up (loading the compiled scene and building Embree) is timed
on its own line. The last line is the peak memory of both at --big x --big.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pyrad.image import read_picture

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import timed_render  # noqa: E402  (benchmarks/timing.py)

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"
GREY = np.array([0.2651, 0.6701, 0.0648])   # Radiance's CIE RGB brightness weights


def radiance_dirs() -> tuple[Path, Path]:
    spec = importlib.util.find_spec("pyradiance")
    if spec is None or spec.origin is None:
        sys.exit("pyradiance is not installed: no Radiance rpict to compare with")
    base = Path(spec.origin).parent
    return base / "bin", base / "lib"


def radiance_env() -> dict[str, str]:
    bindir, libdir = radiance_dirs()
    env = dict(os.environ)
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    env["RAYPATH"] = os.pathsep.join([".", str(REPO / "cal"), str(libdir)])
    return env


def compile_scenes(workdir: Path) -> tuple[Path, Path]:
    ours, theirs = workdir / "scene.poct", workdir / "scene.oct"
    with open(ours, "wb") as out:
        subprocess.run([sys.executable, "-m", "pyrad", "oconv", "scene.rad"], cwd=SCENES,
                       stdout=out, check=True)
    with open(theirs, "wb") as out:
        subprocess.run(["oconv", "scene.rad"], cwd=SCENES, stdout=out, check=True,
                       env=radiance_env())
    return ours, theirs


def render(command: list[str], output: Path, env=None) -> tuple[float, float, int]:
    """(wall seconds, peak resident MiB, rays traced) of one render run in scenes/."""
    return timed_render(command, output, SCENES, env)


def startup_seconds(scene: Path) -> tuple[float, float]:
    """pyrad's load of the compiled scene, and building its Embree scene and sources."""
    from pyrad.render.integrator import RenderContext
    from pyrad.scene.compiled import load
    start = time.perf_counter()
    loaded = load(scene)
    loaded_at = time.perf_counter()
    RenderContext(loaded)
    return loaded_at - start, time.perf_counter() - loaded_at


def _reduce(rgb: np.ndarray, size: int = 128) -> np.ndarray:
    h, w = rgb.shape[:2]
    fy, fx = max(1, h // size), max(1, w // size)
    rgb = rgb[:h // fy * fy, :w // fx * fx]
    return rgb.reshape(h // fy, fy, w // fx, fx, 3).mean(axis=(1, 3))


def agreement(ours: Path, theirs: Path) -> str:
    a, _ = read_picture(ours)
    b, _ = read_picture(theirs)
    if a.shape != b.shape:
        return f"SIZE {a.shape} vs {b.shape}"
    a, b = _reduce(a), _reduce(b)
    worst = np.zeros(a.shape[:2])
    for fa, fb in ((a @ GREY, b @ GREY), (a.max(-1), b.max(-1))):
        floor = 0.007 * max(float(fb.mean()), 1e-30)
        worst = np.maximum(worst, np.abs(fa - fb) / np.maximum((abs(fa) + abs(fb)) / 2, floor))
    return f"rms {np.sqrt((worst ** 2).mean()):.4f} max {worst.max():.4f}"


def rpict_words(size: int) -> list[str]:
    return ["-vf", "camera.vp", "-x", str(size), "-y", str(size), "-ps", "1", "-ss", "8",
            "-ab", "0", "-t", "100000"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=2400)
    parser.add_argument("--big", type=int, default=4000)
    parser.add_argument("--skip-big", action="store_true", help="skip the peak-memory run")
    args = parser.parse_args()
    bindir, _ = radiance_dirs()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        ours, theirs = compile_scenes(work)
        load_s, build_s = startup_seconds(ours)
        print(f"pyrad start-up: load {load_s:.3f} s, Embree + sources {build_s:.3f} s")
        print(f"{'rpict ' + ' '.join(rpict_words(args.size)):<70}")
        print(f"{'':10}{'seconds':>10}{'rays':>14}{'rays/s':>12}{'peak MiB':>10}")
        results = {}
        pyrad = [sys.executable, "-m", "pyrad", "rpict"]
        for name, command, scene, env in (
                ("pyrad", pyrad, ours, None),
                ("pyrad 1p", pyrad, ours, {**os.environ, "PYRAD_PROCESSES": "1"}),
                ("Radiance", [str(bindir / "rpict")], theirs, radiance_env())):
            picture = work / f"{name}.hdr"
            seconds, peak, rays = render([*command, *rpict_words(args.size), str(scene)],
                                         picture, env)
            results[name] = (seconds, picture)
            print(f"{name:10}{seconds:10.2f}{rays:14d}{rays / seconds:12.0f}{peak:10.0f}")
        ratio = results["pyrad"][0] / results["Radiance"][0]
        single = results["pyrad 1p"][0] / results["Radiance"][0]
        print(f"pyrad/Radiance wall time: {ratio:.2f}x (one process: {single:.2f}x); agreement "
              f"{agreement(results['pyrad'][1], results['Radiance'][1])}")
        # Radiance's own spread at these settings: another seed (-u) against the first render
        other = work / "radiance_u.hdr"
        render([str(bindir / "rpict"), *rpict_words(args.size), "-u", str(theirs)], other,
               radiance_env())
        print(f"Radiance -u against Radiance (its own noise): "
              f"{agreement(other, results['Radiance'][1])}")
        if args.skip_big:
            return
        for name, command, scene, env in (
                ("pyrad", [sys.executable, "-m", "pyrad", "rpict"], ours, None),
                ("Radiance", [str(bindir / "rpict")], theirs, radiance_env())):
            seconds, peak, _ = render([*command, *rpict_words(args.big), str(scene)],
                                      work / "big.hdr", env)
            print(f"{args.big}x{args.big} {name}: peak {peak:.0f} MiB, {seconds:.1f} s")


if __name__ == "__main__":
    main()
