"""Render a fixed set of pictures and rtrace outputs with one pyrad checkout, or compare two sets.

A refactoring must not change what pyrad computes: this script renders the tutorial's scenes
(traditional lighting; image-based lighting at the tutorial's settings; -ab 2) with fixed seeds
(-u-) in one and two processes, and rtrace outputs of a fixed set of rays, into a directory.
Run it for the commit before the change and for the change, then compare the two directories
byte for byte:

    git worktree add /tmp/before HEAD~1
    python benchmarks/picture_identity.py render --source /tmp/before --out /tmp/id_before
    python benchmarks/picture_identity.py render --source . --out /tmp/id_after
    python benchmarks/picture_identity.py compare /tmp/id_before /tmp/id_after

Each render's wall time is printed, so the same run gives the speed of both checkouts.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"
TUTORIAL = "-ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8"
PROBE_VIEW = "-vta -vp 0 0 0 -vd 0 -1 0 -vu 0 0 1 -vh 360 -vv 360"

# name -> (scene, rpict options, processes)
RENDERS = {
    "traditional_p1": ("scene.oct", "-x 200 -y 200", 1),
    "traditional_p2": ("scene.oct", "-x 200 -y 200", 2),
    "ibl_p1": ("ibl.oct", f"-x 160 -y 160 -ab 1 {TUTORIAL}", 1),
    "ibl_p2": ("ibl.oct", f"-x 160 -y 160 -ab 1 {TUTORIAL}", 2),
    "ab2_p1": ("scene.oct", "-x 96 -y 96 -ab 2 -aa .15 -ad 256 -as 64 -ar 32", 1),
    "ab2_p2": ("scene.oct", "-x 96 -y 96 -ab 2 -aa .15 -ad 256 -as 64 -ar 32", 2),
}
# name -> (scene, rtrace options)
TRACES = {
    "rtrace_traditional": ("scene.oct", "-ov -h"),
    "rtrace_values": ("scene.oct", "-oLNMpnwdv -h -ab 1 -aa 0 -ad 64"),
    "rtrace_ibl": ("ibl.oct", f"-ov -h -ab 1 {TUTORIAL}"),
    "rtrace_irradiance": ("ibl.oct", "-I+ -ov -h -ab 1 -aa 0 -ad 128"),
}


def _pyrad(source: Path, work: Path, args: str, processes: int = 1, stdin: bytes | None = None,
           out: Path | None = None) -> float:
    env = dict(os.environ, PYTHONPATH=str(source), PYRAD_PROCESSES=str(processes))
    command = [sys.executable, "-m", "pyrad", *args.split()]
    start = time.perf_counter()
    result = subprocess.run(command, cwd=work, env=env, input=stdin, capture_output=True)
    elapsed = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"pyrad {args}: {result.stderr.decode(errors='replace')}")
    if out is not None:
        out.write_bytes(result.stdout)
    return elapsed


def _rays(count: int = 400) -> bytes:
    """Rays from inside the tutorial's scene in random directions (fixed seed)."""
    rng = np.random.default_rng(20261219)
    origin = rng.uniform((-2, 0.1, -2), (10, 4, 4), (count, 3))
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    return "".join(" ".join(f"{v:.6f}" for v in (*o, *d)) + "\n"
                   for o, d in zip(origin, direction)).encode()


def render(source: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    work = out / "work"
    work.mkdir(exist_ok=True)
    for name in ("scene.rad", "scene_ibl.rad", "camera.vp", "sunset_sky.rad"):
        shutil.copy(SCENES / name, work / name)
    _pyrad(source, work, "oconv sunset_sky.rad", out=work / "sky.oct")
    _pyrad(source, work, f"rpict -x 128 -y 128 {PROBE_VIEW} sky.oct", out=work / "raw.hdr")
    _pyrad(source, work, "pflip -c -h raw.hdr", out=work / "beach_probe.hdr")
    _pyrad(source, work, "oconv scene.rad", out=work / "scene.oct")
    _pyrad(source, work, "oconv scene_ibl.rad", out=work / "ibl.oct")
    for name, (scene, options, processes) in RENDERS.items():
        seconds = _pyrad(source, work, f"rpict -u- -vf camera.vp {options} {scene}",
                         processes, out=out / f"{name}.hdr")
        print(f"{name:22s} {seconds:7.2f} s")
    rays = _rays()
    for name, (scene, options) in TRACES.items():
        seconds = _pyrad(source, work, f"rtrace -u- {options} {scene}", stdin=rays,
                         out=out / f"{name}.txt")
        print(f"{name:22s} {seconds:7.2f} s")


def compare(first: Path, second: Path) -> int:
    names = sorted(p.name for p in first.iterdir() if p.is_file())
    different = 0
    for name in names:
        a, b = first / name, second / name
        same = b.exists() and _body(a) == _body(b)
        different += not same
        print(f"{name:26s} {'identical' if same else 'DIFFERENT'}")
    return 1 if different else 0


def _body(path: Path) -> bytes:
    """A file's bytes without the picture header (which records the command line)."""
    data = path.read_bytes()
    if path.suffix == ".hdr":
        end = data.index(b"\n\n")
        resolution = data.index(b"\n", end + 2)
        return data[resolution:]
    return data


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    verbs = parser.add_subparsers(dest="verb", required=True)
    run = verbs.add_parser("render")
    run.add_argument("--source", type=Path, default=REPO)
    run.add_argument("--out", type=Path, required=True)
    check = verbs.add_parser("compare")
    check.add_argument("first", type=Path)
    check.add_argument("second", type=Path)
    args = parser.parse_args()
    if args.verb == "render":
        render(args.source.resolve(), args.out.resolve())
        return 0
    return compare(args.first, args.second)


if __name__ == "__main__":
    sys.exit(main())
