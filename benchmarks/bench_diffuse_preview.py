"""Benchmark: --diffuse-preview sh|voronoi against the full ambient calculation (a script, not a
test; pyrad only, there is no Radiance counterpart).

    python benchmarks/bench_diffuse_preview.py [--size 160] [--probes 9] [--keep DIR]

A floor, a box and a ball lit by a sequence of --probes angular-map probes along a path (each a
smooth lobe whose direction turns along the path over a dim sky, made analytically:
tests/test_probe_tools.py's lobe_probe), nearest method. Rendered with rpict -ab 1 at --size:
-ab 0 (what rendering without ambient light costs), the tutorial's cache settings (-aa 0.08
-ad 128 -as 64 -ar 64), no cache (-aa 0 -ad 256), and the two previews (after `pyrad probeseq precompute`, whose time is listed apart); each against
a converged reference (-aa 0 -ad 2048 -as 0 -ps 1) by radcompare's measure over the whole
picture (tests/picture_compare.py). The previews' error is mostly what they leave out by
design: the box's and ball's shadows and contact darkening on the floor (no occlusion).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "benchmarks"))

import picture_compare as pc                 # noqa: E402
import timing                                # noqa: E402
from test_probe_tools import lobe_probe       # noqa: E402

SCENE = """
void probeseq env
7 red green blue path.seq angmap.cal u v
0
1 0
env glow env_glow 0 0 4 1 1 1 0
env_glow source sky 0 0 4 0 1 0 360
void plastic grey 0 0 5 0.6 0.5 0.4 0 0
void plastic white 0 0 5 0.8 0.8 0.8 0 0
grey polygon floor 0 0 12  -50 0 -50  -50 0 50  50 0 50  50 0 -50
!genbox white box 1 1 1 | xform -t -1.5 0 -0.5
white sphere ball 0 0 4 1 0.6 0 0.6
"""
VIEW = ["-vp", "0", "3", "6", "-vd", "0", "-0.45", "-1", "-vu", "0", "1", "0", "-vh", "50",
        "-vv", "50"]
RUNS = {
    "-ab 0 (no ambient light: the floor of the cost)": ["-ab", "0"],
    "cache (-aa 0.08 -ad 128 -as 64)": ["-ab", "1", "-aa", "0.08", "-ad", "128", "-as", "64",
                                        "-ar", "64"],
    "no cache (-aa 0 -ad 256)": ["-ab", "1", "-aa", "0", "-ad", "256", "-as", "0"],
    "--diffuse-preview sh": ["-ab", "1", "--diffuse-preview", "sh"],
    "--diffuse-preview voronoi": ["-ab", "1", "--diffuse-preview", "voronoi"],
}
REFERENCE = ["-ab", "1", "-aa", "0", "-ad", "2048", "-as", "0", "-ps", "1"]


def make_scene(directory: Path, probes: int) -> None:
    xs = np.linspace(-4, 4, probes)
    lines = []
    for k, x in enumerate(xs):
        angle = np.pi * k / max(probes - 1, 1)           # the lobe turns from +x to -x
        lobe_probe(directory / f"probe{k:03d}.hdr", (np.cos(angle), 0.6, 0.3 * np.sin(angle)))
        lines.append(f"{float(x)!r} 1 0 probe{k:03d}.hdr")
    (directory / "path.seq").write_text("\n".join(lines) + "\n")
    (directory / "scene.rad").write_text(SCENE)


def pyrad(*args: str) -> list[str]:
    return [sys.executable, "-m", "pyrad", *args]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=160)
    parser.add_argument("--probes", type=int, default=9)
    parser.add_argument("--keep", type=Path, help="keep the pictures in this directory")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_preview_"))
    try:
        make_scene(work, args.probes)
        size = ["-x", str(args.size), "-y", str(args.size)]
        timing.timed_render(pyrad("oconv", "scene.rad"), work / "scene.oct", work)
        seconds, _, _ = timing.timed_render(pyrad("probeseq", "precompute", "path.seq"),
                                            work / "precompute.txt", work)
        print(f"precompute ({args.probes} probes of 48x48): {seconds:.2f} s")
        seconds, peak, _ = timing.timed_render(
            pyrad("rpict", *VIEW, *size, *REFERENCE, "scene.oct"), work / "reference.hdr", work)
        print(f"reference -aa 0 -ad 2048: {seconds:.1f} s, {peak:.0f} MiB")
        reference = _read(work / "reference.hdr")
        print(f"\n| {args.size}x{args.size} | wall s | peak MiB | RMS | max |\n|---|---|---|---|---|")
        for name, options in RUNS.items():
            out = work / ("_".join(w.strip("-()") for w in name.split()[:2]) + ".hdr")
            seconds, peak, _ = timing.timed_render(pyrad("rpict", *VIEW, *size, *options,
                                                         "scene.oct"), out, work)
            result = pc.compare_arrays(reference, _read(out))
            print(f"| {name} | {seconds:.2f} | {peak:.0f} | {result.rms:.4f} | "
                  f"{result.max:.3f} |")
        if args.keep:
            args.keep.mkdir(parents=True, exist_ok=True)
            for picture in (p for p in work.glob("*.hdr") if not p.name.startswith("probe")):
                shutil.copy(picture, args.keep / picture.name)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _read(path: Path) -> np.ndarray:
    from pyrad.image import read_picture
    return read_picture(path)[0].astype(np.float64)


if __name__ == "__main__":
    main()
