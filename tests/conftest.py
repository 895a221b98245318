"""Shared test fixtures: running pyrad's commands and the Radiance oracle.

The oracle is Radiance 6 as shipped in the pyradiance package (its bin/ and lib/ directories).
Tests use its binaries as independent truth; pyrad itself never does. When pyradiance is absent
the oracle tests skip, except when PYRAD_REQUIRE_ORACLE=1 (set by .ci/run): then a missing oracle
is a failure, so CI can never pass by skipping them silently.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"
CAL = REPO / "cal"


def pytest_configure(config):
    """pyrad's disk cache (pyrad.disk_cache) in a directory of this test run, shared by its
    workers and the commands they start, so no test reads what another checkout or an
    earlier pyrad left in the user's cache, and the suite leaves nothing there."""
    if "PYRAD_CACHE_DIR" not in os.environ:
        os.environ["PYRAD_CACHE_DIR"] = str(config.rootpath / ".pytest_cache" / "pyrad_disk")


def _radiance_dirs() -> tuple[Path, Path] | None:
    spec = importlib.util.find_spec("pyradiance")
    if spec is None or spec.origin is None:
        return None
    base = Path(spec.origin).parent
    bindir, libdir = base / "bin", base / "lib"
    if not (bindir / "oconv").exists():
        return None
    return bindir, libdir


class Radiance:
    """Runs Radiance's real programs (the oracle)."""

    def __init__(self, bindir: Path, libdir: Path):
        self.bindir = bindir
        self.libdir = libdir

    def env(self, cwd: Path | None = None) -> dict[str, str]:
        env = dict(os.environ)
        # Radiance's own library first, so the oracle runs its own rayinit.cal and
        # skybright.cal; pyrad's cal/ after it only supplies files Radiance lacks (angmap.cal).
        env["RAYPATH"] = os.pathsep.join([".", str(self.libdir), str(CAL)])
        env["PATH"] = str(self.bindir) + os.pathsep + env.get("PATH", "")
        return env

    def run(self, program: str, *args, input: bytes | None = None, cwd=None,
            check: bool = True) -> subprocess.CompletedProcess:
        cmd = [str(self.bindir / program), *map(str, args)]
        result = subprocess.run(cmd, input=input, capture_output=True, cwd=cwd,
                                env=self.env(), timeout=600)
        if check and result.returncode != 0:
            raise AssertionError(f"Radiance {program} failed ({result.returncode}): "
                                 f"{result.stderr.decode(errors='replace')}")
        return result

    def shell(self, command: str, cwd=None, input: bytes | None = None) -> bytes:
        """Run a shell pipeline of Radiance programs (for generators inside scenes)."""
        result = subprocess.run(command, shell=True, input=input, capture_output=True,
                                cwd=cwd, env=self.env(), timeout=600)
        if result.returncode != 0:
            raise AssertionError(f"Radiance pipeline failed: {command}\n"
                                 f"{result.stderr.decode(errors='replace')}")
        return result.stdout


@pytest.fixture(scope="session")
def radiance() -> Radiance:
    dirs = _radiance_dirs()
    if dirs is None:
        if os.environ.get("PYRAD_REQUIRE_ORACLE") == "1":
            pytest.fail("Radiance oracle (pyradiance) is required here but not installed")
        pytest.skip("Radiance oracle (pyradiance) not installed")
    return Radiance(*dirs)


def run_pyrad(*args, input: bytes | None = None, cwd=None, env=None,
              check: bool = False) -> subprocess.CompletedProcess:
    """Run `pyrad ARGS` as a user would (a fresh process), capturing bytes."""
    full_env = dict(os.environ)
    if env:
        full_env.update(env)
    cmd = [sys.executable, "-m", "pyrad", *map(str, args)]
    result = subprocess.run(cmd, input=input, capture_output=True, cwd=cwd, env=full_env,
                            timeout=600)
    if check and result.returncode != 0:
        raise AssertionError(f"pyrad {' '.join(map(str, args))} failed ({result.returncode}): "
                             f"{result.stderr.decode(errors='replace')}")
    return result


@pytest.fixture
def pyrad_cli():
    return run_pyrad
