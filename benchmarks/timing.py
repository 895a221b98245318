"""Shared by the benchmark scripts: run one render and measure it."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TIME = "/usr/bin/time"
REPO = Path(__file__).resolve().parent.parent


class Oracle:
    """Radiance's binaries from pyradiance, run as tests/conftest.py runs them (RAYPATH: the
    current directory, Radiance's library, then pyrad's cal/ for files Radiance lacks)."""

    def __init__(self):
        spec = importlib.util.find_spec("pyradiance")
        if spec is None or spec.origin is None:
            sys.exit("pyradiance is not installed: no Radiance to compare with")
        base = Path(spec.origin).parent
        self.bindir, self.libdir = base / "bin", base / "lib"

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["RAYPATH"] = os.pathsep.join([".", str(self.libdir), str(REPO / "cal")])
        env["PATH"] = f"{self.bindir}{os.pathsep}{env.get('PATH', '')}"
        return env

    def run(self, program, *args, cwd=None, input=None):
        result = subprocess.run([str(self.bindir / program), *map(str, args)], cwd=cwd,
                                input=input, capture_output=True, env=self.env())
        if result.returncode != 0:
            sys.exit(f"Radiance {program} failed: {result.stderr.decode(errors='replace')}")
        return result

    def oconv(self, files, octree: Path) -> Path:
        """oconv FILES into ``octree`` (run in the octree's directory)."""
        octree.write_bytes(self.run("oconv", *files, cwd=octree.parent).stdout)
        return octree


def timed_render(command: list[str], output: Path, cwd: Path,
                 env=None) -> tuple[float, float, int]:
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
