"""Benchmark: the sunny probe at the tutorial's own settings, with and without mksource, pyrad
and Radiance side by side (a script, not a test; issue 16's "sunny probe at the tutorial's
settings" target).

    python benchmarks/bench_sunny_target.py [--repeat N] [--size N] [--cache DIR]

The scene is speed_accuracy.py's sunny one (the tutorial's IBL scene lit by a clear sky whose
sun is inside the probe), staged in the same --cache, with the same converged reference. Every
render uses the tutorial's rpict line (scenes/commands.sh: -x 800 -y 800 -ab 1 -ar 5000
-aa 0.08 -ad 128 -as 64 -st 0 -ss 1 -lw 0 -lr 8, -sj spelled -ss as Radiance 6 wants it), a
fresh seed each (-u+), the engines alternately --repeat times (default 2): median wall time
of the whole command and median RMS relative error after the 128x128 reduction.

Rows:
  Radiance, sun in the probe      the tutorial as a user runs it: the time to beat
  pyrad, sun in the probe         the same scene
  pyrad / Radiance, mksource      `pyrad mksource -t 1000` of the sunny scene (only the sun
                                  becomes a source), rendered by both engines; with --defaults
                                  also mksource's defaults (the top 2% of the probe: eleven
                                  sources here, the sun and the bright sky round it)
  Radiance, split scene           the reference's own scene (the probe without the sun plus
                                  gensky's sun as a source) at these settings: the floor any
                                  render of this picture reaches

Two error columns: RMS over all pixels, and RMS without the pixels where the reference itself
is not converged. Those are found from the reference alone: its two -ab 0 renders (36 rays a
pixel with no jitter, 256 with jitter) disagree there by more than half (relative difference
> 0.5). They are the sun's images in the steel and crystal balls and the pedestal's rounded
edges, far smaller than a pixel and millions of times brighter than it: a render with tens of
rays an output pixel finds or misses them by chance, and each such pixel costs about 1.6-2 in
relative difference whatever the lighting method.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import speed_accuracy as sa                       # noqa: E402  (also puts tests/ on the path)
import picture_compare as pc                      # noqa: E402
import timing                                     # noqa: E402
from bench_ambient import reduce_like             # noqa: E402
from pyrad.image.compare import relative_differences, summarize  # noqa: E402

TUTORIAL = ["-ab", "1", "-ar", "5000", "-aa", "0.08", "-ad", "128", "-as", "64", "-st", "0",
            "-ss", "1", "-lw", "0", "-lr", "8", "-vf", "camera.vp"]
UNCONVERGED = 0.5


def unconverged_pixels(engines, staged) -> np.ndarray:
    """(H, W) mask of the reduced reference's pixels whose two -ab 0 renders disagree."""
    parts = {}
    for part, ((bounces, supersample, jitter), _sign) in sa.REFERENCE_PARTS.items():
        if bounces == "0":
            picture, _ = sa.converged_part(engines, staged, "Radiance",
                                           sa.reference_words(bounces, supersample, jitter),
                                           print)
            parts[part] = pc.reduce_picture(engines.oracle, picture, staged.work)
    first, second = parts.values()
    return relative_differences(first, second).max(axis=2) > UNCONVERGED


def mksource_variant(staged, name: str, options: list[str]) -> str:
    """`pyrad mksource OPTIONS` of the sunny scene, written once to NAME.rad."""
    scene = staged.work / f"{name}.rad"
    if not scene.exists():
        with open(scene.with_suffix(".part"), "wb") as out:
            subprocess.run([sys.executable, "-m", "pyrad", "mksource", *options, "-o",
                            f"{name}_residual.hdr", staged.scene_file], cwd=staged.work,
                           stdout=out, check=True)
        scene.with_suffix(".part").replace(scene)
    return scene.name


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--size", type=int, default=800, help="picture size (tutorial: 800)")
    parser.add_argument("--cache", type=Path, default=sa.DEFAULT_CACHE)
    parser.add_argument("--defaults", action="store_true", help="also mksource's default "
                        "scene (eleven sources: the sun and the bright sky round it; both "
                        "engines take several times longer on it)")
    args = parser.parse_args()

    oracle = timing.Oracle()
    engines = sa.Engines(oracle)
    work = args.cache / "sunny"
    work.mkdir(parents=True, exist_ok=True)
    staged = sa.stage_sunny(oracle, work)
    reference, _ = sa.converged(engines, staged, "Radiance", print)
    mask = unconverged_pixels(engines, staged)

    scenes = {"sun in the probe": staged.scene_file,
              "mksource (defaults)": mksource_variant(staged, "target_mksource", []),
              "mksource -t 1000 (the sun alone)":
                  mksource_variant(staged, "target_mksource_t1000", ["-t", "1000"]),
              "split scene (the reference's)": staged.reference_file}
    rows = [("Radiance", "sun in the probe"), ("pyrad", "sun in the probe"),
            ("pyrad", "mksource -t 1000 (the sun alone)"),
            ("Radiance", "mksource -t 1000 (the sun alone)"),
            ("Radiance", "split scene (the reference's)")]
    if args.defaults:
        rows[2:2] = [("pyrad", "mksource (defaults)"), ("Radiance", "mksource (defaults)")]
    octrees = {(e, s): engines.octree(staged, e, scenes[s]) for e, s in rows}
    words = [*TUTORIAL, "-x", str(args.size), "-y", str(args.size), "-u+"]
    results = {row: [] for row in rows}
    started = time.time()
    for _ in range(args.repeat):
        for engine, scene in rows:
            out = work / f"target_{engine}.hdr"
            r = engines.render(engine, words, octrees[(engine, scene)], work, out)
            diff = relative_differences(reference, reduce_like(oracle, out, reference, work))
            r.update(rms=summarize(diff).rms, rms_converged=summarize(diff[~mask]).rms)
            results[(engine, scene)].append(r)
            print(f"  {engine:8s} {scene:34s} {r['seconds']:7.2f} s  RMS {r['rms']:.4f}  "
                  f"without unconverged {r['rms_converged']:.4f}", flush=True)

    yardstick = statistics.median(r["seconds"] for r in results[rows[0]])
    print(f"\n{' '.join(words)}; {args.repeat} renders a row, medians; "
          f"{time.time() - started:.0f} s in all")
    print(f"reference pixels not converged (their two -ab 0 renders differ by more than "
          f"{UNCONVERGED}): {int(mask.sum())} of {mask.size}\n")
    print("| engine | scene | wall s | time / Radiance's tutorial render | RMS | "
          "RMS without unconverged pixels |")
    print("|---|---|---|---|---|---|")
    for engine, scene in rows:
        got = results[(engine, scene)]
        seconds = statistics.median(r["seconds"] for r in got)
        rms = statistics.median(r["rms"] for r in got)
        kept = statistics.median(r["rms_converged"] for r in got)
        print(f"| {engine} | {scene} | {seconds:.1f} | {seconds / yardstick:.2f} | {rms:.4f} | "
              f"{kept:.4f} |")


if __name__ == "__main__":
    main()
