"""Benchmark: one setting's spread over seeds, pyrad against Radiance, with as many seeds as it
takes to tell them apart (a script, not a test).

    python benchmarks/seed_spread.py [--scene sunny] [--method "no cache"] [--seeds 30]
                                     [--size 256] [--keep DIR] [--cache DIR] [--out FILE]

speed_accuracy.py renders each method's spread setting (Ladder.spread) with five seeds per
engine, which cannot resolve a ratio of the errors' standard deviations below about x6.8
(seed_statistics.compare_spreads). This renders one scene and method of it the same way (the
scene speed_accuracy.py staged in --cache, its converged reference, the same words, -u+, both
engines alternately, Radiance never twice in one clock second) --seeds times each, and
reports the RMS relative errors' spread, its ratio with the ratio's 95 % interval, and the
count of sun hits a render: pixels brighter than HIT_FACTOR times the reference there (an
ambient ray that found a bright spot of the probe by chance). If the pixels' random numbers
are independent the count is binomial, practically Poisson: variance over mean near 1.

Pictures are kept in --keep (default: a fresh directory in /tmp); one already there is
reused, so a run can be extended or the report redone.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "benchmarks"))

import picture_compare as pc                     # noqa: E402
import seed_statistics                           # noqa: E402
import speed_accuracy as sa                      # noqa: E402
import timing                                    # noqa: E402
from bench_ambient import reduce_like             # noqa: E402

HIT_FACTOR = 10.0
ENGINES = ("pyrad", "Radiance")


def hit_count(picture: np.ndarray, reference: np.ndarray) -> int:
    """Pixels of a full-size render above HIT_FACTOR x the reduced reference's pixel that
    covers them (a sun hit is thousands of times the sunlit value; the reference's own
    highlights raise its threshold where they are)."""
    rows = np.arange(picture.shape[0]) * reference.shape[0] // picture.shape[0]
    cols = np.arange(picture.shape[1]) * reference.shape[1] // picture.shape[1]
    local = reference.mean(axis=2)[np.ix_(rows, cols)]
    return int(np.count_nonzero(picture.mean(axis=2) > HIT_FACTOR * np.maximum(local, 1e-3)))


def ratio_interval(comparison, confidence: float = 0.95) -> tuple[float, float]:
    """The interval of the true std ratio given the measured one (normal values)."""
    tail = 0.5 * (1 - confidence)
    d1, d2 = comparison.seeds[0] - 1, comparison.seeds[1] - 1
    upper = math.sqrt(seed_statistics.f_quantile(1 - tail, d1, d2))
    lower = math.sqrt(seed_statistics.f_quantile(tail, d1, d2))
    return comparison.ratio / upper, comparison.ratio / lower


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="sunny", choices=sorted(sa.SCENES))
    parser.add_argument("--method", default="no cache",
                        choices=[m.family for m in sa.METHODS])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--keep", type=Path)
    parser.add_argument("--cache", type=Path, default=sa.DEFAULT_CACHE)
    parser.add_argument("--out", type=Path, help="append the report to this file")
    args = parser.parse_args()
    oracle = timing.Oracle()
    engines = sa.Engines(oracle)
    work = args.cache / args.scene
    if not (work / "camera.vp").exists():
        sys.exit(f"{work}: not staged; run benchmarks/speed_accuracy.py --scenes {args.scene}")
    staged = sa.SCENES[args.scene](oracle, work)
    reference, _ = sa.converged(engines, staged, "Radiance", print)
    settings = next(m.spread for m in sa.METHODS if m.family == args.method)
    keep = args.keep or Path(tempfile.mkdtemp(prefix="seed_spread_"))
    keep.mkdir(parents=True, exist_ok=True)
    octrees = {e: engines.octree(staged, e, staged.scene_file) for e in ENGINES}
    words = [*sa.COMMON, *settings, "-x", str(args.size), "-y", str(args.size),
             "-vf", "camera.vp", "-u+"]
    rms = {e: [] for e in ENGINES}
    hits = {e: [] for e in ENGINES}
    for k in range(args.seeds):
        for engine in ENGINES:
            picture = keep / f"{engine}_{k:02d}.hdr"
            if not picture.exists():
                part = keep / f"{engine}.part"
                engines.render(engine, words, octrees[engine], work, part)
                part.replace(picture)
            reduced = reduce_like(oracle, picture, reference, keep)
            rms[engine].append(pc.compare_arrays(reference, reduced).rms)
            hits[engine].append(hit_count(pc.picture_values(oracle, picture), reference))
            print(f"{engine} seed {k}: RMS {rms[engine][-1]:.4f}, {hits[engine][-1]} hits",
                  flush=True)
    spread = seed_statistics.compare_spreads(rms["pyrad"], rms["Radiance"])
    low, high = ratio_interval(spread)
    lines = [f"## {staged.title}, {args.method} `{' '.join(settings)}`, {args.size}x"
             f"{args.size}, {args.seeds} seeds each", "",
             f"Command: `python benchmarks/seed_spread.py --scene {args.scene} --method "
             f"'{args.method}' --seeds {args.seeds} --size {args.size}`", ""]
    for engine in ENGINES:
        r, h = np.array(rms[engine]), np.array(hits[engine])
        lines.append(f"- {engine}: RMS mean {r.mean():.4f}, std {r.std(ddof=1):.4f}, "
                     f"{r.min():.4f}-{r.max():.4f}; sun hits a render (pixels over "
                     f"{HIT_FACTOR:g}x the reference) mean {h.mean():.1f}, variance "
                     f"{h.var(ddof=1):.1f} (variance / mean {h.var(ddof=1) / h.mean():.2f})")
    lines.append(f"- std ratio x{spread.ratio:.2f} (95 % interval {low:.2f}-{high:.2f}): "
                 f"pyrad's std {spread.verdict()}")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        with open(args.out, "a") as out:
            out.write(text + "\n")


if __name__ == "__main__":
    main()
