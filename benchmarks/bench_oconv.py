"""Benchmark: parse + compile a 1,000,800-polygon scene with pyrad oconv and Radiance's oconv.

The scene is the brief's ``!genbox m b 1 1 1 | xform -a 400 -t 2 0 0 -a 417 -t 0 2 0`` (400 x 417
boxes of 6 faces), measured two ways in the same run: as that inline command in the scene file
(pyrad runs genbox and xform in-process; Radiance's oconv runs them through a shell pipe), and
written out once as .rad text by Radiance's genbox and xform, which both oconvs then read. Each command runs in its own process; time is wall clock, memory the child's peak RSS
(wait4). Usage: python benchmarks/bench_oconv.py [--boxes-x 400 --boxes-y 417]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))


def run_measured(argv: list[str], stdin_path=None, stdout_path=None, env=None, cwd=None):
    """(seconds, peak RSS in MB, return code) of one command in its own process."""
    stdin = open(stdin_path, "rb") if stdin_path else subprocess.DEVNULL
    stdout = open(stdout_path, "wb") if stdout_path else subprocess.DEVNULL
    start = time.perf_counter()
    proc = subprocess.Popen(argv, stdin=stdin, stdout=stdout, stderr=subprocess.PIPE,
                            env=env, cwd=cwd)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    err = proc.stderr.read().decode(errors="replace")
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({code}): {err}")
    return seconds, usage.ru_maxrss / 1024.0


def make_scene(path: Path, nx: int, ny: int, radiance) -> str:
    header = "void plastic m\n0\n0\n5 .5 .5 .5 0 0\n"
    pipeline = f"genbox m b 1 1 1 | xform -a {nx} -t 2 0 0 -a {ny} -t 0 2 0"
    path.write_text(header)
    if radiance is None:
        raise SystemExit("Radiance (pyradiance) is needed to write the benchmark scene")
    with open(path, "ab") as f:
        f.write(radiance.shell(pipeline))
    return pipeline


def compare(label: str, scene: Path, tmp: Path, radiance) -> None:
    """One row pair: pyrad oconv and Radiance's oconv on the same scene file."""
    ours_t, ours_m = run_measured([sys.executable, "-m", "pyrad", "oconv", str(scene)],
                                  stdout_path=tmp / "ours.oct")
    print(f"{label}: pyrad oconv    {ours_t:7.2f} s  peak {ours_m:7.0f} MB  "
          f"output {(tmp / 'ours.oct').stat().st_size / 1e6:.0f} MB")
    if radiance is None:
        return
    theirs_t, theirs_m = run_measured([str(radiance.bindir / "oconv"), str(scene)],
                                      stdout_path=tmp / "theirs.oct", env=radiance.env())
    print(f"{label}: Radiance oconv {theirs_t:7.2f} s  peak {theirs_m:7.0f} MB  "
          f"output {(tmp / 'theirs.oct').stat().st_size / 1e6:.0f} MB")
    print(f"{label}: ratio pyrad/Radiance: time {ours_t / theirs_t:.2f}x, "
          f"memory {ours_m / theirs_m:.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--boxes-x", type=int, default=400)
    parser.add_argument("--boxes-y", type=int, default=417)
    args = parser.parse_args()
    from conftest import Radiance, _radiance_dirs
    dirs = _radiance_dirs()
    radiance = Radiance(*dirs) if dirs else None
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scene = tmp / "boxes.rad"
        pipeline = make_scene(scene, args.boxes_x, args.boxes_y, radiance)
        polygons = 6 * args.boxes_x * args.boxes_y
        print(f"scene: {pipeline}  ({polygons:,} polygons, "
              f"{scene.stat().st_size / 1e6:.0f} MB of .rad text)")
        inline = tmp / "inline.rad"
        inline.write_text("void plastic m\n0\n0\n5 .5 .5 .5 0 0\n!" + pipeline + "\n")
        compare("inline command", inline, tmp, radiance)
        compare("written-out text", scene, tmp, radiance)
        start = time.perf_counter()
        from pyrad.scene.compiled import load
        loaded = load(tmp / "ours.oct")
        n = len(loaded.triangles)
        print(f"pyrad load of the compiled scene: {time.perf_counter() - start:.3f} s "
              f"({n:,} triangles)")


if __name__ == "__main__":
    main()
