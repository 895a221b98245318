"""Benchmark: does the irradiance cache blur what a probe sequence varies? (a script, not a test)

    python benchmarks/bench_probeseq_cache.py --out DIR [--size 256] [--ad 512]

On the probe-sequence ground truth (scenes/probeseq/make_dataset.py; DIR holds a dataset it
made, e.g. `python scenes/probeseq/make_dataset.py --out DIR`), each sequence-lit variant is
rendered without a cache (-aa 0, the dataset's own setting) and with the tutorial's cache
settings (-aa 0.08 -ar 5000) and a coarser one (-aa 0.15), the rest the same: wall seconds and
the RMS relative error over object pixels against the reference (the objects in the real
yard), and each cache render's error over the no-cache render's. Issue 15 asks for at most
1.2x. pyrad only: Radiance has no probeseq. Renders run in this process, one after another.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "scenes" / "probeseq"))

import make_dataset as md          # noqa: E402  (scenes/probeseq/make_dataset.py)

CACHES = {"-aa 0": {}, "-aa 0.08 -ar 5000": dict(aa=0.08, ar=5000),
          "-aa 0.15 -ar 5000": dict(aa=0.15, ar=5000)}


def measure(out: Path, settings) -> list[tuple]:
    rgb, header = md.reference_picture(out, settings)
    reference = md.reduce(rgb, header)
    mask = md.object_mask(out, settings)
    rows = []
    for variant in md.VARIANTS:
        if variant.method == "single":
            continue
        scene = md.lit_scene(out, variant, settings.probes)
        for label, options in CACHES.items():
            started = time.perf_counter()
            rgb, header = md.render_picture(scene, settings, **options)
            seconds = time.perf_counter() - started
            rows.append((variant.name, label, md.object_rms(reference, md.reduce(rgb, header),
                                                            mask), seconds))
            print(f"  {variant.name} {label}: {rows[-1][2]:.4f} ({seconds:.1f} s)", flush=True)
    return rows


def print_table(rows) -> None:
    no_cache = {name: rms for name, label, rms, _ in rows if label == "-aa 0"}
    print(f"\n{'variant':22s} {'settings':18s} {'rms':>7s} {'/ -aa 0':>8s} {'seconds':>8s}")
    for name, label, rms, seconds in rows:
        print(f"{name:22s} {label:18s} {rms:7.4f} {rms / no_cache[name]:7.3f}x {seconds:8.1f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="a dataset make_dataset made")
    parser.add_argument("--size", type=int, default=md.FULL.size)
    parser.add_argument("--ad", type=int, default=md.FULL.divisions)
    parser.add_argument("--probes", type=int, default=md.FULL.probes)
    args = parser.parse_args()
    settings = md.Settings(probes=args.probes, size=args.size, divisions=args.ad)
    print_table(measure(args.out.resolve(), settings))
    return 0


if __name__ == "__main__":
    sys.exit(main())
