"""Benchmark: the ambient calculation, pyrad rpict against Radiance's rpict (a script, not a test).

    python benchmarks/bench_ambient.py [--size 800] [--ref-size 128] [--repeat N] [--ab N]
                                       [--seeds] [--profile]

The tutorial's IBL scene (scenes/scene_ibl.rad) lit by an overcast-sky angular-map probe that
Radiance makes (tests/ibl_probe.py), rendered at the tutorial's settings
(-ab 1 -ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -ss 1 -lw 0 -lr 8, -vf camera.vp -x N -y N) by
both engines in fresh processes in the same run. For each: wall seconds, rays (rpict -t's
count), ambient records (the -af file each writes, counted from Radiance 6's record format),
peak resident memory (GNU time) and the error against a converged Radiance reference (no
cache: -aa 0 -ad 1024 -as 0 -lw 1e-4 -ss 8, 3x supersampled, pfilt -1 -x /3 -y /3 -r 0.6, at
--ref-size): the reference reduced by the oracle's pfilt -1 -r 1 -x 128 -y 128 -pa 1, each
render by pfilt -1 -r 1 to exactly that size, then radcompare's rule (tests/picture_compare.py).
--repeat N renders with each engine N times, alternately, and gives the ratio of the median
times (on a machine shared with other work the speed drifts by 10-20% within minutes) and the
range of each engine's errors; with --seeds every render has its own seed (-u+).
--ab N renders with N ambient bounces instead of the tutorial's one; there is no converged
reference then (no cache at -ab 2 is 1024 x 1024 rays a pixel), so no error columns: the
conformance tests (tests/test_ambient_conformance.py) hold -ab 2 and 3 to Radiance's spread.
--profile then runs pyrad's render once more under cProfile (at --profile-size) and prints
its most expensive functions.
"""

from __future__ import annotations

import argparse
import io
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

import ibl_probe as ibl            # noqa: E402  (tests/ helpers: the probe, the settings)
import picture_compare as pc       # noqa: E402
import timing                      # noqa: E402  (benchmarks/timing.py)



def timed_render(command: list[str], output: Path, cwd: Path, env=None) -> dict:
    """timing.timed_render as a dict: seconds, peak (MiB), rays."""
    seconds, peak, rays = timing.timed_render(command, output, cwd, env)
    return {"seconds": seconds, "peak": peak, "rays": rays}


def render_options(size: int, bounces: int = 1) -> list[str]:
    """The tutorial's settings and view at ``bounces`` ambient bounces."""
    words = list(ibl.TUTORIAL)
    words[words.index("-ab") + 1] = str(bounces)
    return [*words, *map(str, ibl.final_view(size))]


def tutorial_words(size: int, ambfile: str, seeds: bool = False, bounces: int = 1
                   ) -> list[str]:
    """The render's options; with ``seeds`` -u+ (a new random seed each run: Radiance seeds
    from the clock in seconds, and its renders here are half a minute apart)."""
    return [*render_options(size, bounces), *(["-u+"] if seeds else []),
            "-t", "100000", "-af", ambfile]


def profile_pyrad(work: Path, size: int, top: int = 25) -> str:
    """pyrad's rpict under cProfile (python -m cProfile, a fresh process): the top functions
    by own time and by cumulative time."""
    words = [*ibl.TUTORIAL, *map(str, ibl.final_view(size)), "pyrad.oct"]
    with open(work / "profile.hdr", "wb") as out:
        subprocess.run([sys.executable, "-m", "cProfile", "-o", "pyrad.prof", "-m", "pyrad",
                        "rpict", *words], cwd=work, stdout=out, check=True)
    text = io.StringIO()
    stats = pstats.Stats(str(work / "pyrad.prof"), stream=text)
    stats.sort_stats("tottime").print_stats(top)
    stats.sort_stats("cumulative").print_stats(top)
    return text.getvalue()


def render_once(oracle, work: Path, name: str, command: list[str], octree: str, env,
                size: int, ref_values, seeds: bool = False, bounces: int = 1) -> dict:
    """One tutorial-settings render: seconds, peak, rays, records, rms and max error (NaN
    without a reference)."""
    ambfile = work / f"{name}.amb"
    ambfile.unlink(missing_ok=True)
    picture = work / f"{name}.hdr"
    r = timed_render([*command, *tutorial_words(size, ambfile.name, seeds, bounces), octree],
                     picture, work, env)
    r["records"] = ibl.ambient_file_records(ambfile)
    r["rms"] = r["max"] = float("nan")
    if ref_values is not None:
        error = pc.compare_arrays(ref_values, reduce_like(oracle, picture, ref_values, work))
        r["rms"], r["max"] = error.rms, error.max
    return r


def converged_reference(oracle, work: Path, args):
    """The converged -ab 1 reference reduced by the measure (made by Radiance; with --keep a
    reference.hdr already there is reused)."""
    started = time.perf_counter()
    reference = work / "reference.hdr"
    if not (args.keep and reference.exists()):
        big = pc.radiance_rpict(oracle, work / "radiance.oct",
                                ["-ab", "1", *ibl.CONVERGED_AMBIENT,
                                 *ibl.converged_view(args.ref_size)],
                                work / "reference_big.hdr")
        pc.radiance_pfilt(oracle, big, ibl.CONVERGED_FILTER, reference)
    print(f"converged reference ({args.ref_size}px final, Radiance): "
          f"{time.perf_counter() - started:.1f} s")
    return pc.reduce_picture(oracle, reference, work)


def reduce_like(oracle, picture: Path, reference, work: Path):
    """The measure's reduction (pfilt -1 -r 1) of a picture to exactly the reduced reference's
    size: a picture of another resolution rounds the 128 reduction to another height
    (200x133 -> 128x80, the reference's 384x256 -> 128x81), so the size is given (-pa 0)."""
    height, width = reference.shape[:2]
    out = work / (picture.stem + ".reduced.hdr")
    out.write_bytes(oracle.run("pfilt", "-1", "-r", "1", "-x", width, "-y", height, "-pa", "0",
                               picture.resolve()).stdout)
    return pc.picture_values(oracle, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=800, help="picture size (tutorial: 800)")
    parser.add_argument("--ref-size", type=int, default=128,
                        help="converged reference's final size (3x that is rendered)")
    parser.add_argument("--probe-size", type=int, default=ibl.PROBE_SIZE)
    parser.add_argument("--repeat", type=int, default=1, help="render with each engine this "
                        "many times, alternately (a machine shared with other work drifts in "
                        "speed): medians and their ratio")
    parser.add_argument("--seeds", action="store_true", help="render with -u+ (a new seed "
                        "each run), so that --repeat shows each engine's spread of errors")
    parser.add_argument("--ab", type=int, default=1, help="ambient bounces (tutorial: 1; "
                        "other than 1: no converged reference, no error columns)")
    parser.add_argument("--profile", action="store_true", help="profile pyrad's render")
    parser.add_argument("--profile-size", type=int, default=200)
    parser.add_argument("--keep", type=Path, help="work in this directory and keep it (a "
                        "reference.hdr there is reused: same --ref-size and probe!)")
    args = parser.parse_args()
    oracle = timing.Oracle()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        scene = ibl.stage_ibl_scene(oracle, work, args.probe_size)
        pc.radiance_oconv(oracle, work, scene.name, name="radiance.oct")
        with open(work / "pyrad.oct", "wb") as out:
            subprocess.run([sys.executable, "-m", "pyrad", "oconv", scene.name], cwd=work,
                           stdout=out, check=True)
        ref_values = converged_reference(oracle, work, args) if args.ab == 1 else None
        print(f"rpict {' '.join(render_options(args.size, args.ab))}")
        print(f"{'':12}{'seconds':>7}{'rays':>12}{'rays/s':>10}{'records':>9}"
              f"{'peak MiB':>10}{'RMS vs ref':>12}{'max':>8}")
        engines = (("pyrad", [sys.executable, "-m", "pyrad", "rpict"], "pyrad.oct", None),
                   ("Radiance", [str(oracle.bindir / "rpict")], "radiance.oct", oracle.env()))
        results = {name: [] for name, *_ in engines}
        for run in range(args.repeat):          # alternately: drifts in speed hit both
            for name, command, octree, env in engines:
                r = render_once(oracle, work, name, command, octree, env, args.size,
                                ref_values, args.seeds, args.ab)
                results[name].append(r)
                label = name if args.repeat == 1 else f"{name} #{run + 1}"
                print(f"{label:12}{r['seconds']:7.2f}{r['rays']:12d}"
                      f"{r['rays'] / r['seconds']:10.0f}{r['records']:9d}{r['peak']:10.0f}"
                      f"{r['rms']:12.4f}{r['max']:8.3f}")
        ours = [r["seconds"] for r in results["pyrad"]]
        theirs = [r["seconds"] for r in results["Radiance"]]
        ratio = statistics.median(ours) / statistics.median(theirs)
        if args.repeat == 1:
            print(f"pyrad/Radiance wall time: {ratio:.2f}x")
        else:
            pairs = [a / b for a, b in zip(ours, theirs)]
            print(f"pyrad/Radiance wall time: {ratio:.2f}x (medians of {args.repeat} runs "
                  f"each: {statistics.median(ours):.1f} s and {statistics.median(theirs):.1f} s;"
                  f" run by run {min(pairs):.2f}x to {max(pairs):.2f}x)")
            if ref_values is not None:
                for name in results:
                    rms = [r["rms"] for r in results[name]]
                    print(f"{name} RMS vs ref: median {statistics.median(rms):.4f} "
                          f"({min(rms):.4f}-{max(rms):.4f})")
        if args.profile:
            print(f"\npyrad profile at {args.profile_size}px:")
            print(profile_pyrad(work, args.profile_size))


if __name__ == "__main__":
    main()
