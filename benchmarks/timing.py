"""Shared by the benchmark scripts: run one render and measure it."""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TIME = "/usr/bin/time"


def timed_render(command: list[str], output: Path, cwd: Path, env=None) -> tuple[float, float, int]:
    """Run one render under GNU time, its picture to ``output``: (wall seconds, peak resident
    MiB, rays traced as its last -t report says, 0 without one)."""
    with tempfile.NamedTemporaryFile() as mem, open(output, "wb") as out:
        start = time.perf_counter()
        proc = subprocess.run([TIME, "-f", "%M", "-o", mem.name, *command], stdout=out,
                              stderr=subprocess.PIPE, cwd=cwd, env=env)
        seconds = time.perf_counter() - start
        err = proc.stderr.decode(errors="replace")
        if proc.returncode != 0:
            sys.exit(f"{' '.join(command)} failed:\n{err}")
        peak = float(Path(mem.name).read_text().split()[-1]) / 1024.0
    counts = re.findall(r"(\d+) rays, 100\.00%", err)
    return seconds, peak, int(counts[-1]) if counts else 0
