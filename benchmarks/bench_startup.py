"""Benchmark: how long each pyrad command takes from start to finish on small inputs, beside
Radiance's program doing the same (a script, not a test; issue 17).

    python benchmarks/bench_startup.py [--repeat 7] [--sizes 64,512] [--only pfilt]

Shell scripts of many pfilt/pflip/pvalue/getinfo lines pay each command's start-up on every
line. For every command this runs pyrad (``python -m pyrad ...``, a fresh process, as a shim or
the console script would) and Radiance's binary (pyradiance's bin/, found as
timing.Oracle finds it) in turn, ``--repeat`` times, and prints the
medians of the wall time and of the CPU time (user + system, of the child alone: steadier than
the wall time when other work shares the machine), and the ratios pyrad/Radiance. Pictures
(64x64 and 512x512 by default) are made by Radiance's pcomb; the scene is a small one (two
spheres, a polygon, a light). Python's byte-code cache is allowed (PYTHONDONTWRITEBYTECODE is
removed: an installed pyrad has its .pyc files) and each command runs once before it is
timed, so numba's cache, where a command uses it, is warm.

The first lines are the floors: the interpreter alone, and the interpreter importing numpy
(every picture command needs numpy).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import timing                      # benchmarks/timing.py

SCENE = """\
void plastic red 0 0 5 .7 .1 .1 0 0
void light bright 0 0 3 100 100 100
bright sphere lamp 0 0 4 0 0 4 .5
red sphere ball 0 0 4 0 0 0 1
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon floor 0 0 12 -5 -5 -1 5 -5 -1 5 5 -1 -5 5 -1
"""
VIEW = ["-vp", "0", "-8", "2", "-vd", "0", "1", "-0.2"]

# (label, pyrad words, Radiance words or None, per picture size?)  {pic} {oct} {rad} {out}
COMMANDS = [
    ("getinfo", ["getinfo", "{pic}"], ["getinfo", "{pic}"], True),
    ("getinfo -d", ["getinfo", "-d", "{pic}"], ["getinfo", "-d", "{pic}"], True),
    ("pflip -h", ["pflip", "-h", "{pic}"], ["pflip", "-h", "{pic}"], True),
    ("pfilt -x /2 -y /2", ["pfilt", "-x", "/2", "-y", "/2", "{pic}"],
     ["pfilt", "-x", "/2", "-y", "/2", "{pic}"], True),
    ("pfilt -x /4 -y /4 -r .6", ["pfilt", "-x", "/4", "-y", "/4", "-r", ".6", "{pic}"],
     ["pfilt", "-x", "/4", "-y", "/4", "-r", ".6", "{pic}"], True),
    ("pfilt -1 -e +1", ["pfilt", "-1", "-e", "+1", "{pic}"],
     ["pfilt", "-1", "-e", "+1", "{pic}"], True),
    ("pvalue -h -H", ["pvalue", "-h", "-H", "{pic}"], ["pvalue", "-h", "-H", "{pic}"], True),
    ("pvalue -h -H -b -df", ["pvalue", "-h", "-H", "-b", "-df", "{pic}"],
     ["pvalue", "-h", "-H", "-b", "-df", "{pic}"], True),
    ("ra_tiff", ["ra_tiff", "{pic}", "{out}.tif"], ["ra_tiff", "{pic}", "{out}.tif"], True),
    ("ra_png", ["ra_png", "{pic}", "{out}.png"], None, True),
    ("ra_exr", ["ra_exr", "{pic}", "{out}.exr"], None, True),
    ("ximage (PNG)", ["ximage", "--no-window", "--png", "{out}.png", "{pic}"], None, True),
    ("pyrad --version", ["--version"], None, False),
    ("genbox", ["genbox", "m", "box", "1", "2", "3"], ["genbox", "m", "box", "1", "2", "3"],
     False),
    ("gensky 3 21 12", ["gensky", "3", "21", "12"], ["gensky", "3", "21", "12"], False),
    ("xform -rz 30", ["xform", "-rz", "30", "{rad}"], ["xform", "-rz", "30", "{rad}"], False),
    ("oconv (small scene)", ["oconv", "{rad}"], ["oconv", "{rad}"], False),
    ("rtrace -ab 0 (1 ray)", ["rtrace", "-ab", "0", "{oct}"], ["rtrace", "-ab", "0", "{oct}"],
     False),
    ("rpict -ab 0 64x64", ["rpict", *VIEW, "-x", "64", "-y", "64", "-ab", "0", "{oct}"],
     ["rpict", *VIEW, "-x", "64", "-y", "64", "-ab", "0", "{oct}"], False),
]
RAY = b"0 -8 2 0 1 -0.2\n"


def timed(command: list[str], cwd: Path, env: dict, stdin: bytes | None) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the child) of one run; output discarded."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(command, cwd=cwd, env=env, input=stdin, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(command)} failed ({proc.returncode}):\n"
                 f"{proc.stderr.decode(errors='replace')}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def make_inputs(folder: Path, sizes: list[int], bindir: Path, env: dict) -> None:
    for size in sizes:
        expr = (f"ro=x/{size}+rand(x*7+y*13)*.2;go=y/{size}*3;bo=rand(x+y*{size})*2"
                f"+if(1-((x-{size // 2})^2+(y-{size // 3})^2)/9,500,0)")
        data = subprocess.run([str(bindir / "pcomb"), "-x", str(size), "-y", str(size), "-e",
                               expr], capture_output=True, check=True, env=env).stdout
        (folder / f"p{size}.hdr").write_bytes(data)
    (folder / "scene.rad").write_text(SCENE)
    with open(folder / "radiance.oct", "wb") as out:
        subprocess.run([str(bindir / "oconv"), "scene.rad"], cwd=folder, stdout=out,
                       check=True, env=env)
    with open(folder / "pyrad.oct", "wb") as out:
        subprocess.run([sys.executable, "-m", "pyrad", "oconv", "scene.rad"], cwd=folder,
                       stdout=out, check=True, env=env)


def fill(words: list[str], size: int | None, engine: str) -> list[str]:
    names = {"{pic}": f"p{size}.hdr", "{oct}": f"{engine}.oct", "{rad}": "scene.rad",
             "{out}": f"out_{engine}"}
    filled = []
    for word in words:
        for key, value in names.items():
            word = word.replace(key, value)
        filled.append(word)
    return filled


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs of each (median shown)")
    parser.add_argument("--sizes", default="64,512", help="picture sizes (default 64,512)")
    parser.add_argument("--only", default="", help="only commands whose label contains this")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    oracle = timing.Oracle()
    bindir, env = oracle.bindir, oracle.env()
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    python = [sys.executable]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        make_inputs(folder, sizes, bindir, env)
        rows = [("python -c pass", [*python, "-c", "pass"], None, None),
                ("python -c 'import numpy'", [*python, "-c", "import numpy"], None, None)]
        for label, ours, theirs, per_size in COMMANDS:
            if args.only and args.only not in label:
                continue
            for size in (sizes if per_size else [None]):
                name = f"{label} {size}x{size}" if size else label
                rows.append((name, [*python, "-m", "pyrad", *fill(ours, size, "pyrad")],
                             [str(bindir / theirs[0]), *fill(theirs[1:], size, "radiance")]
                             if theirs else None, RAY if "rtrace" in label else None))
        print(f"{args.repeat} runs each, medians; CPU = user + system time of the process; "
              f"ratio = pyrad / Radiance\n")
        header = (f"{'command':<34} {'pyrad s':>8} {'Radiance s':>10} {'ratio':>7} "
                  f"{'pyrad CPU':>9} {'Rad. CPU':>8} {'ratio':>7}")
        print(header)
        print("-" * len(header))
        for name, ours, theirs, stdin in rows:
            timed(ours, folder, env, stdin)            # warm: byte code, numba's cache
            if theirs:
                timed(theirs, folder, env, stdin)
            mine, radiance = [], []
            for _ in range(args.repeat):
                mine.append(timed(ours, folder, env, stdin))
                if theirs:
                    radiance.append(timed(theirs, folder, env, stdin))
            wall = statistics.median(w for w, _ in mine)
            cpu = statistics.median(c for _, c in mine)
            if radiance:
                rwall = statistics.median(w for w, _ in radiance)
                rcpu = statistics.median(c for _, c in radiance)
                print(f"{name:<34} {wall:8.3f} {rwall:10.3f} {wall / rwall:6.0f}x "
                      f"{cpu:9.3f} {rcpu:8.3f} {cpu / max(rcpu, 1e-3):6.0f}x", flush=True)
            else:
                print(f"{name:<34} {wall:8.3f} {'—':>10} {'':>7} {cpu:9.3f}", flush=True)


if __name__ == "__main__":
    main()
