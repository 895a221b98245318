"""Helpers for the ambient conformance tests (tests/test_ambient_conformance.py) and the
ambient benchmark (benchmarks/bench_ambient.py):

- an overcast-sky light probe made BY RADIANCE (gensky -c, rpict -vta -vh 360 -vv 360 and
  pflip into angmap.cal's layout, with the view and flip of `pyrad demo`, whose orientation
  tests/test_first_run.py checks against Radiance), so both engines light the tutorial's IBL
  scene (scenes/scene_ibl.rad) with the same file;
- the tutorial's ambient settings and the converged no-cache reference settings;
- `ReferenceStore`: Radiance's pictures rendered once per session, kept in a scratch directory
  and keyed by their whole command line (plus the scene's contents), so several tests share them.

Nothing here imports the Radiance oracle: the callers pass a runner with `run(program, *args,
cwd=)` (tests/conftest.py's `Radiance`, or the benchmark's own).
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import frozen_references
from pyrad.commands.demo import PROBE_FLIP, PROBE_VIEW, scene_with_probe

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"

# gensky's skyfunc on a glow over two 180-degree sources: the sky above, the ground below
SKY_GLOWS = """\
skyfunc glow sky_glow
0
0
4 1 1 1 0

sky_glow source sky
0
0
4 0 0 1 180

sky_glow source ground
0
0
4 0 0 -1 180
"""

# gensky's world: x east, y north, z up. -c: CIE overcast sky (its distribution depends on
# altitude only, so the probe is symmetric about the tutorial's y axis); gensky wants a sun
# position even for -c (it sets the default brightness; -b 1 overrides it: zenith radiance 1,
# probe values between 0.16 (ground) and 1 like a photographed probe's).
OVERCAST_SKY = ("# CIE overcast sky for the ambient conformance probe (gensky's axes: x east, "
                "y north, z up)\n!gensky -ang 45 0 -c -b 1\n\n" + SKY_GLOWS)
PROBE_NAME = "overcast_probe.hdr"
PROBE_SIZE = 512
IBL_SCENE = "scene_ibl_overcast.rad"

# The tutorial's IBL rendering settings (scenes/commands.sh, the issue): -ab 1 plus these.
TUTORIAL = ["-ab", "1", "-ar", "5000", "-aa", "0.08", "-ad", "128", "-as", "64", "-st", "0",
            "-ss", "1", "-lw", "0", "-lr", "8"]
# The converged reference: no irradiance cache (every ambient value is its own 1024 rays),
# Russian roulette practically off, dense specular sampling; rendered 3x the final size with
# one sample per pixel and reduced by pfilt (CONVERGED_FILTER).
CONVERGED_AMBIENT = ["-aa", "0", "-ad", "1024", "-as", "0", "-lw", "1e-4", "-ss", "8",
                     "-st", "0", "-lr", "8"]
CONVERGED_FILTER = ["-1", "-x", "/3", "-y", "/3", "-r", "0.6"]


def converged_view(size: int) -> list:
    """-vf camera.vp at 3x the final size, one sample per pixel (then CONVERGED_FILTER)."""
    return ["-vf", "camera.vp", "-x", 3 * size, "-y", 3 * size, "-ps", 1]


def final_view(size: int) -> list:
    return ["-vf", "camera.vp", "-x", size, "-y", size]


def make_probe(radiance, work: Path, size: int = PROBE_SIZE) -> Path:
    """Radiance's overcast-sky angular-map probe in work/PROBE_NAME (kept if already there)."""
    work = Path(work)
    probe = work / PROBE_NAME
    if probe.exists():
        return probe
    (work / "overcast_sky.rad").write_text(OVERCAST_SKY)
    (work / "overcast_sky.oct").write_bytes(
        radiance.run("oconv", "overcast_sky.rad", cwd=work).stdout)
    raw = radiance.run("rpict", "-w", *PROBE_VIEW.split(), "-x", size, "-y", size, "-ps", 1,
                       "overcast_sky.oct", cwd=work).stdout
    (work / "overcast_probe_unflipped.hdr").write_bytes(raw)
    flipped = radiance.run("pflip", *PROBE_FLIP.split(), "overcast_probe_unflipped.hdr",
                           cwd=work).stdout
    tmp = probe.with_suffix(".part")
    tmp.write_bytes(flipped)
    tmp.replace(probe)
    return probe


def stage_ibl_scene(radiance, work: Path, probe_size: int = PROBE_SIZE) -> Path:
    """work/ with the tutorial's IBL scene lit by the overcast probe, camera.vp and the probe.
    Returns the scene file's path (IBL_SCENE)."""
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    make_probe(radiance, work, probe_size)
    (work / "camera.vp").write_bytes((SCENES / "camera.vp").read_bytes())
    scene = work / IBL_SCENE
    scene.write_text(scene_with_probe((SCENES / "scene_ibl.rad").read_text(), PROBE_NAME))
    return scene


def scene_digest(work: Path, names) -> str:
    """Hash of the files a render depends on (so a store entry is never used for a changed
    scene, probe or view file)."""
    digest = hashlib.sha256()
    for name in names:
        digest.update(name.encode() + b"\0" + (Path(work) / name).read_bytes() + b"\0")
    return digest.hexdigest()[:16]


class ReferenceStore:
    """Radiance's pictures, rendered on first request and kept for the session.

    An entry's key is the scene's digest plus the full command line (rpict's words, then
    pfilt's if the picture is filtered, plus a free `tag` for renders that differ only by
    their random seed, -u+), so a test asking for the same picture as another reuses it."""

    def __init__(self, radiance, directory: Path):
        self.radiance = radiance
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.renders = 0          # pictures actually rendered (for the tests' own report)
        self._last_seeded = -1    # the clock second the last -u+ render started in

    def _path(self, key: str) -> Path:
        return self.directory / (hashlib.sha256(key.encode()).hexdigest()[:20] + ".hdr")

    def rpict(self, octree: Path, digest: str, args, tag: str = "") -> Path:
        """Radiance's `rpict ARGS octree` (octree in the staged scene directory)."""
        words = [str(a) for a in args]
        key = f"{digest}|rpict {' '.join(words)}|{tag}"
        path = self._path(key)
        if not path.exists():
            def render() -> bytes:
                self.renders += 1
                return self.radiance.run("rpict", *words, Path(octree).name,
                                         cwd=Path(octree).parent).stdout
            if "-u+" in words:
                picture = frozen_references.seeded_render(key, self._seeded(render))
            else:
                picture = render()
            tmp = path.with_suffix(".part")
            tmp.write_bytes(picture)
            tmp.replace(path)
        return path

    def _seeded(self, render):
        """`render`, started in a clock second no other -u+ render of this store started in."""
        def in_a_new_second() -> bytes:
            self._next_seed_second()
            return render()
        return in_a_new_second

    def _next_seed_second(self) -> None:
        """Radiance seeds -u+ from the clock in whole seconds (srandom(time(0)) in rpmain.c):
        two renders started within one second would be the same "seed". Wait for a new
        second after the last -u+ render started."""
        while int(time.time()) == self._last_seeded:
            time.sleep(0.05)
        self._last_seeded = int(time.time())

    def filtered(self, octree: Path, digest: str, args, filter_args, tag: str = "") -> Path:
        """`rpict ARGS octree | pfilt FILTER_ARGS` (the big picture is stored too)."""
        big = self.rpict(octree, digest, args, tag)
        words = [str(a) for a in filter_args]
        path = self._path(f"{big.name}|pfilt {' '.join(words)}")
        if not path.exists():
            tmp = path.with_suffix(".part")
            tmp.write_bytes(self.radiance.run("pfilt", *words, big.resolve()).stdout)
            tmp.replace(path)
        return path

    def converged(self, octree: Path, digest: str, settings, size: int, tag: str = "") -> Path:
        """The converged reference at final size `size` (3x supersampled, filtered)."""
        return self.filtered(octree, digest, [*settings, *converged_view(size)],
                             CONVERGED_FILTER, tag)


def ambient_file_records(path: Path) -> int:
    """Records in a Radiance 6 ambient file (-af): header up to the empty line, the 2-byte
    magic number, then 67-byte records (src/rt/ambio.c; pyrad writes the same format)."""
    data = Path(path).read_bytes()
    end = data.find(b"\n\n")
    if end < 0:
        raise ValueError(f"{path}: no header end")
    return (len(data) - (end + 2) - 2) // 67
