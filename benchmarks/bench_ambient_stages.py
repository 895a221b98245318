"""Benchmark: where pyrad's ambient calculation spends its time (a script, not a test).

    python benchmarks/bench_ambient_stages.py [--size 200] [--ab 1] [--dir DIR]

Stages the tutorial's IBL scene (scenes/scene_ibl.rad) lit by an overcast-sky probe that
Radiance renders (gensky -c, rpict -vta, pflip, as `pyrad demo` makes its probe), then renders
it in this process with pyrad's rpict at the tutorial's ambient settings and prints the wall
seconds of the ambient stages (the gathered requests computed at the end of a work list, or
with -ab 1 after the pixels, lookups, record making, sample tracing and shading, Hessian
analysis), the counts that explain them (flushes of gathered requests, record batches, sample
batches, rays, records) and Radiance's rpict wall time on the same scene and settings.
(benchmarks/bench_ambient.py is the end-to-end comparison with error measures.)
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import importlib.util
import io
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SKY = ("!gensky -ang 45 0 -c -b 1\nskyfunc glow sky_glow\n0\n0\n4 1 1 1 0\n"
       "sky_glow source sky\n0\n0\n4 0 0 1 180\nsky_glow source ground\n0\n0\n4 0 0 -1 180\n")
SETTINGS = "-ad 128 -as 64 -aa .08 -ar 5000 -st 0 -ss 1 -lw 0 -lr 8"


def radiance_env() -> dict:
    spec = importlib.util.find_spec("pyradiance")
    if spec is None or spec.origin is None:
        sys.exit("pyradiance is not installed: no Radiance to make the probe with")
    base = Path(spec.origin).parent
    return dict(os.environ, PATH=f"{base / 'bin'}{os.pathsep}{os.environ['PATH']}",
                RAYPATH=os.pathsep.join([".", str(base / "lib"), str(REPO / "cal")]))


def stage(work: Path, env: dict) -> None:
    from pyrad.commands.demo import PROBE_FLIP, PROBE_VIEW, scene_with_probe
    work.mkdir(parents=True, exist_ok=True)
    (work / "sky.rad").write_text(SKY)
    steps = ["oconv sky.rad > sky.oct",
             f"rpict -w {PROBE_VIEW} -x 512 -y 512 -ps 1 sky.oct > probe_unflipped.hdr",
             f"pflip {PROBE_FLIP} probe_unflipped.hdr > probe.hdr"]
    for step in steps:
        subprocess.run(step, shell=True, cwd=work, env=env, check=True)
    (work / "camera.vp").write_bytes((REPO / "scenes" / "camera.vp").read_bytes())
    text = scene_with_probe((REPO / "scenes" / "scene_ibl.rad").read_text(), "probe.hdr")
    (work / "scene.rad").write_text(text)
    subprocess.run("oconv scene.rad > radiance.oct", shell=True, cwd=work, env=env, check=True)


def timed(owner, name: str, times: collections.Counter, counts: collections.Counter):
    """Wrap owner.name to add its wall time (outermost calls only) and calls to the tallies."""
    original = getattr(owner, name)
    depth = [0]

    def wrapper(*args, **kwargs):
        counts[name] += 1
        depth[0] += 1
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            depth[0] -= 1
            if depth[0] == 0:
                times[name] += time.perf_counter() - start
    setattr(owner, name, wrapper)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=200)
    ap.add_argument("--ab", type=int, default=1)
    ap.add_argument("--dir", default="/tmp/pyrad-bench-ambient-stages")
    opts = ap.parse_args()
    work = Path(opts.dir)
    env = radiance_env()
    if not (work / "radiance.oct").exists():
        stage(work, env)
    os.chdir(work)
    os.environ["RAYPATH"] = os.pathsep.join([".", str(REPO / "cal")])
    from pyrad.cli import main as pyrad_main
    Path("pyrad.oct").write_bytes(subprocess.run(
        [sys.executable, "-m", "pyrad", "oconv", "scene.rad"], check=True,
        capture_output=True).stdout)
    from pyrad.render import ambient
    from pyrad.render.ambient import cache, sampling
    from pyrad.render.parallel import deferred
    times, counts = collections.Counter(), collections.Counter()
    timed(ambient._GatheredRequests, "flush", times, counts)
    timed(deferred.DeferredAmbientSampler, "_add_ambient", times, counts)
    timed(ambient.AmbientEngine, "_make_records", times, counts)
    timed(cache.AmbientCache, "lookup", times, counts)
    timed(sampling, "trace_samples", times, counts)
    timed(sampling, "_analyse", times, counts)
    add_records = cache.AmbientCache.add_records

    def counting_add(self, records):
        counts["records"] += len(records)
        return add_records(self, records)
    cache.AmbientCache.add_records = counting_add
    view = f"-vf camera.vp -x {opts.size} -y {opts.size} -ab {opts.ab} {SETTINGS}"
    args = ["rpict", "-t", "10000", *view.split(), "pyrad.oct"]
    err = io.StringIO()
    start = time.perf_counter()
    with open(os.devnull, "wb") as null, contextlib.redirect_stderr(err):
        sys.stdout = io.TextIOWrapper(null)
        try:
            pyrad_main(args)
        finally:
            sys.stdout = sys.__stdout__
    total = time.perf_counter() - start
    rays = [line for line in err.getvalue().splitlines() if "rays" in line][-1:]
    start = time.perf_counter()
    subprocess.run(f"rpict {view} radiance.oct > radiance.hdr", shell=True, env=env, check=True)
    radiance = time.perf_counter() - start
    print(f"{opts.size}x{opts.size} -ab {opts.ab} {SETTINGS}")
    print(f"pyrad rpict {total:.1f} s wall in this process; Radiance rpict {radiance:.1f} s")
    for name in ("flush", "_add_ambient", "lookup", "_make_records", "trace_samples",
                 "_analyse"):
        print(f"  {name:15s} {times[name]:7.2f} s  {counts[name]:6d} calls")
    print(f"  records made {counts['records']}")
    print("  " + (rays[0] if rays else "(no ray count)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
