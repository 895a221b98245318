"""Benchmark: pyrad pfilt against Radiance's pfilt on a 4000x4000 picture (a script, not a test).

    python benchmarks/bench_pfilt.py [--size 4000]

Makes the picture with pyrad's writer (gradient, noise, a bright spot), then runs each case with
pyrad and with Radiance's pfilt (pyradiance's bin/pfilt) in fresh processes and prints seconds,
peak memory (maximum resident set, from /usr/bin/time) and the ratio pyrad/Radiance, plus how well the
two outputs agree (RMS and maximum relative difference of grey and largest channel).
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pyrad.image import read_picture, write_picture
from pyrad.image.pfilt import CIE_RGB_BRIGHT

TIME = "/usr/bin/time"  # GNU time: a small parent, so %M is the command's own peak
CASES = [
    "-x 1000 -y 1000 -r 0.6",
    "-x /4 -y /4",
    "-x 999 -y 999 -r 0.6",  # no exact ratio: per-pixel Gaussian weights
]


def radiance_pfilt() -> Path:
    spec = importlib.util.find_spec("pyradiance")
    if spec is None or spec.origin is None:
        sys.exit("pyradiance is not installed: no Radiance pfilt to compare with")
    return Path(spec.origin).parent / "bin" / "pfilt"


def make_picture(path: Path, size: int) -> None:
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:size, 0:size].astype(np.float32) / size
    rgb = np.empty((size, size, 3), np.float32)
    rgb[..., 0] = 0.1 + x
    rgb[..., 1] = 3 * y
    rgb[..., 2] = rng.random((size, size), dtype=np.float32) * 2
    c = size // 2
    rgb[c - 3:c + 3, c - 3:c + 3] = 5000.0
    write_picture(path, rgb)


def run(cmd: list[str]) -> tuple[float, float, bytes]:
    """(seconds, peak resident MiB of the command (GNU time's %M), its stdout)."""
    with tempfile.TemporaryFile() as out, tempfile.NamedTemporaryFile() as mem:
        start = time.perf_counter()
        proc = subprocess.run([TIME, "-f", "%M", "-o", mem.name, *cmd], stdout=out,
                              stderr=subprocess.PIPE)
        seconds = time.perf_counter() - start
        if proc.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed: {proc.stderr.decode(errors='replace')}")
        peak_kib = float(Path(mem.name).read_text().split()[-1])
        out.seek(0)
        return seconds, peak_kib / 1024.0, out.read()


def agreement(ours: bytes, theirs: bytes) -> str:
    a, _ = read_picture(io.BytesIO(ours))
    b, _ = read_picture(io.BytesIO(theirs))
    if a.shape != b.shape:
        return f"SIZE {a.shape} vs {b.shape}"
    grey = np.array(CIE_RGB_BRIGHT)
    worst = np.zeros(a.shape[:2])
    for fa, fb in ((a @ grey, b @ grey), (a.max(-1), b.max(-1))):
        floor = 0.007 * max(float(fb.mean()), 1e-30)
        worst = np.maximum(worst, np.abs(fa - fb) / np.maximum((abs(fa) + abs(fb)) / 2, floor))
    return f"rms {np.sqrt((worst ** 2).mean()):.5f} max {worst.max():.5f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4000)
    args = parser.parse_args()
    pfilt = radiance_pfilt()
    with tempfile.TemporaryDirectory() as tmp:
        picture = Path(tmp) / "big.hdr"
        make_picture(picture, args.size)
        print(f"input {args.size}x{args.size}, {picture.stat().st_size / 2**20:.0f} MiB")
        print(f"{'options':<24} {'Radiance s':>10} {'pyrad s':>8} {'ratio':>6} "
              f"{'Radiance MiB':>12} {'pyrad MiB':>9}  agreement")
        for options in CASES:
            words = options.split()
            r_sec, r_mem, theirs = run([str(pfilt), *words, str(picture)])
            p_sec, p_mem, ours = run([sys.executable, "-m", "pyrad", "pfilt", *words,
                                      str(picture)])
            print(f"{options:<24} {r_sec:>10.2f} {p_sec:>8.2f} {p_sec / r_sec:>6.2f} "
                  f"{r_mem:>12.0f} {p_mem:>9.0f}  {agreement(ours, theirs)}")


if __name__ == "__main__":
    main()
