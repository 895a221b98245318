"""pyrad demo: the README's first run — a sunset light probe and the tutorial's IBL scene.

Every step is one of pyrad's Radiance commands, run as its own process and printed as the
shell line it is, so the user sees exactly what to type to do it by hand:

1. the sky: scenes/sunset_sky.rad (pyrad's own gensky, a clear sky without the sun disc);
2. the light probe: ``rpict -vta -vh 360 -vv 360`` from the scene centre, flipped with
   ``pflip -c -h`` into the layout the tutorial's angmap.cal reads (PROBE_VIEW below);
3. the tutorial's IBL scene (scenes/scene_ibl.rad, the probe in place of beach_probe.hdr)
   rendered at the tutorial's settings, filtered with pfilt, converted to PNG.
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

from pyrad.errors import PyradError, UsageError
from pyrad.options import parse_int
from pyrad.searchpath import builtin_directories

HELP = """\
usage: pyrad demo [--size N] [--ab N] [--probe-size N] [--dir DIR]

Make a light probe of a clear sunset sky with pyrad's gensky and rpict (-vta -vh 360 -vv 360),
render the tutorial's image-based-lighting scene with it at the tutorial's settings
(-ab 1 -ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8, -x 800 -y 800), expose it
with pfilt and write DIR/render.hdr and DIR/render.png. Every step is printed as the command
line it runs; the intermediate files are in DIR/first_run/.

  --size N        picture size, -x N -y N (default 800, the tutorial's; 200 is a quick look)
  --ab N          ambient bounces (default 1, the tutorial's; 0 renders without the ambient
                  calculation, lit only by what is seen directly and in mirrors)
  --probe-size N  light probe resolution (default 512)
  --dir DIR       where render.hdr and render.png go (default: the current directory)

Not supported (rejected with a message): none (a pyrad command, not a Radiance program).
"""

# The tutorial's world is y-up and angmap.cal maps world direction +z to the probe's centre,
# +x to its right and +y up (u = .5 + Dx*r, v = .5 + Dy*r, r growing with acos(Dz)). gensky's
# world is z-up (x east, y north). The probe puts the tutorial's +z at sky south (-y), its +y
# at the zenith and its +x at east (a rotation: sky = (x, -z, y) of tutorial), so the
# tutorial's camera, looking along -x, looks west into the sunset. rpict looking south with the zenith up has west on its
# right; angmap has +x (east) on the right, as a mirror ball seen from outside does, so the
# picture is flipped left-right. -c keeps the standard scanline order: without it the flip is
# only recorded, and a reader that honours the orientation (colorpict) would undo it.
PROBE_VIEW = "-vta -vp 0 0 0 -vd 0 -1 0 -vu 0 0 1 -vh 360 -vv 360"
PROBE_FLIP = "-c -h"
TUTORIAL_SETTINGS = "-ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8"
PROBE_NAME = "sunset_probe.hdr"


def _parse(argv: list[str]) -> dict:
    opts = {"size": 800, "ab": 1, "probe_size": 512, "dir": "."}
    i = 0
    while i < len(argv):
        word = argv[i]
        key = {"--size": "size", "--ab": "ab", "--probe-size": "probe_size",
               "--dir": "dir"}.get(word)
        if key is None:
            raise UsageError(f"unknown option '{word}' (pyrad demo --help lists them)")
        if i + 1 >= len(argv):
            raise UsageError(f"option {word} needs a value")
        value = argv[i + 1]
        opts[key] = value if key == "dir" else parse_int(value, word)
        if key != "dir" and opts[key] < (0 if key == "ab" else 1):
            raise UsageError(f"option {word} {value}: out of range")
        i += 2
    return opts


def _data_file(name: str) -> Path:
    for directory in builtin_directories():
        candidate = directory / name
        if candidate.exists():
            return candidate
    raise PyradError(f"pyrad's own {name} is missing from this installation")


class Steps:
    """Runs pyrad commands in a work directory, printing each as its shell line."""

    def __init__(self, workdir: Path):
        self.workdir = workdir
        self.times: list[tuple[str, float]] = []

    def run(self, line: str) -> None:
        """Run ``pyrad WORDS [< in] [> out]`` (the only redirections used here)."""
        words = shlex.split(line)
        stdout_name = stdin_name = None
        if ">" in words:
            k = words.index(">")
            stdout_name, words = words[k + 1], words[:k] + words[k + 2:]
        if "<" in words:
            k = words.index("<")
            stdin_name, words = words[k + 1], words[:k] + words[k + 2:]
        print(f"$ pyrad {line}", flush=True)
        started = time.time()
        status = self._spawn(words, stdin_name, stdout_name)
        self.times.append((words[0], time.time() - started))
        if status != 0:
            hint = ""
            if words[0] == "rpict" and status in (1, 2):
                hint = " (pyrad demo --ab 0 renders without the ambient calculation)"
            raise PyradError(f"step 'pyrad {line}' failed with exit status {status}{hint}")

    def _spawn(self, words, stdin_name, stdout_name) -> int:
        command = [sys.executable, "-m", "pyrad", *words]
        out_path = self.workdir / stdout_name if stdout_name else None
        tmp = out_path.with_name(out_path.name + ".part") if out_path else None
        stdin = open(self.workdir / stdin_name, "rb") if stdin_name else subprocess.DEVNULL
        stdout = open(tmp, "wb") if tmp else None
        try:
            status = subprocess.call(command, cwd=self.workdir, stdin=stdin, stdout=stdout)
        finally:
            for stream in (stdin, stdout):
                if hasattr(stream, "close"):
                    stream.close()
        if tmp is not None:
            if status == 0:
                tmp.replace(out_path)
            else:
                tmp.unlink(missing_ok=True)
        return status


def scene_with_probe(text: str, probe: str) -> str:
    """scene_ibl.rad's text with ``probe`` in place of the tutorial's beach_probe.hdr."""
    if text.count("beach_probe.hdr") != 1:
        raise PyradError("scene_ibl.rad should name beach_probe.hdr exactly once")
    return text.replace("beach_probe.hdr", probe)


def main(argv: list[str]) -> int:
    opts = _parse(argv)
    outdir = Path(opts["dir"])
    work = outdir / "first_run"
    work.mkdir(parents=True, exist_ok=True)
    for name in ("sunset_sky.rad", "camera.vp"):
        shutil.copyfile(_data_file(name), work / name)
    (work / "scene_sunset.rad").write_text(
        scene_with_probe(_data_file("scene_ibl.rad").read_text(), PROBE_NAME))
    started = time.time()
    steps = Steps(work)
    n = opts["probe_size"]
    print(f"pyrad demo: working in {work}/", flush=True)
    steps.run("oconv sunset_sky.rad > sky.oct")
    steps.run(f"rpict -w {PROBE_VIEW} -x {n} -y {n} -ps 1 sky.oct > probe_unflipped.hdr")
    steps.run(f"pflip {PROBE_FLIP} probe_unflipped.hdr > {PROBE_NAME}")
    steps.run("oconv scene_sunset.rad > scene.oct")
    size = opts["size"]
    steps.run(f"rpict -x {size} -y {size} -t 30 -ab {opts['ab']} {TUTORIAL_SETTINGS} "
              "-vf camera.vp scene.oct > render_unfiltered.hdr")
    steps.run("pfilt render_unfiltered.hdr > render.hdr")
    steps.run("ra_png render.hdr render.png")
    for name in ("render.hdr", "render.png"):
        shutil.move(str(work / name), str(outdir / name))
    elapsed = time.time() - started
    print(f"\npyrad demo: done in {elapsed:.1f} s "
          f"({', '.join(f'{name} {t:.1f} s' for name, t in steps.times)})")
    print(f"  picture:     {outdir / 'render.hdr'} (Radiance RGBE; pyrad getinfo shows its "
          f"history)\n  PNG:         {outdir / 'render.png'}\n"
          f"  light probe: {work / PROBE_NAME}")
    return 0
