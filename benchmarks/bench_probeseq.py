"""Benchmark: virtual objects lit by probe sequences against the ground truth (a script, not a
test).

    python benchmarks/bench_probeseq.py [--size 512] [--ad 256] [--probes 81]
                                        [--probe-size 256] [--skip-probes] [--memory-only]
                                        [--ladder 64,16] [--skip-memory]

The probe-sequence ground truth (scenes/probeseq/make_dataset.py: a yard whose slatted fence
throws oblique bars of sun across the probe path) rendered at --size by separate processes,
each under GNU time: the reference (the objects in the real yard) and the objects lit by one
central probe (colorpict), by the straight path's sequence with nearest and projection, by
pyrad mksource's scene of the straight path (the sun a distant light source whose strength is
looked up along the path, the residual sequence for the ambient rays; mksource itself, a few
seconds once, is not in the render's time, as oconv is not), projection and mksource again at
each --ladder -ad (their errors and times against each other printed last), and by
the mirror-ball captures with projection and reprojection (probeseq methods 0, 1, 2), and
the straight path's scene with --diffuse-preview sh (spherical-harmonic irradiance from the
sequence instead of the ambient calculation). Radiance
renders what it can render: the reference and the single probe. For each: wall seconds, peak
resident memory and the RMS relative error over object pixels against pyrad's reference
(radcompare's measure after the 128x128 reduction; Radiance's reference is itself compared
with pyrad's, the conformance of the ground truth).

Then the 500-probe memory case: a sequence of 500 probes of 512x512 (five distinct probe
pictures named in turn: each line is decoded on its own, so memory is that of 500 pictures)
lights a small render (64x64, -ab 1 -aa 0 -ad 64); its peak resident memory must stay under
2 GiB (issue 15 item 4; pyrad.probes.sequence keeps such a stack in half floats).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import timing                      # noqa: E402  (benchmarks/timing.py)

SCRIPT = REPO / "scenes" / "probeseq" / "make_dataset.py"
MEMORY_LIMIT_MIB = 2048.0


def load_dataset_module():
    spec = importlib.util.spec_from_file_location("probeseq_make_dataset", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


md = load_dataset_module()


def pyrad_env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO),
                                                        os.environ.get("PYTHONPATH", "")]))


def rpict_words(settings) -> list[str]:
    """The dataset's render options as rpict words (make_dataset.Settings.render_options)."""
    import pyrad.api
    return pyrad.api.option_words(settings.render_options) + ["-vf", str(md.HERE / "camera.vp")]


def timed(command: list[str], output: Path, cwd: Path, env) -> dict:
    seconds, peak, _ = timing.timed_render(command, output, cwd, env)
    return {"seconds": seconds, "peak": peak, "picture": output}


def pyrad_render(work: Path, name: str, scene_files: list[Path], words: list[str]) -> dict:
    octree = md.oconv(scene_files, work / f"{name}.oct")
    return timed([sys.executable, "-m", "pyrad", "rpict", *words, octree.name],
                 work / f"{name}.hdr", work, pyrad_env())


def radiance_render(oracle: timing.Oracle, work: Path, name: str,
                    scene_files: list[Path],
                    words: list[str]) -> dict:
    octree = oracle.oconv(scene_files, work / f"radiance_{name}.oct")
    return timed([str(oracle.bindir / "rpict"), *words, octree.name],
                 work / f"radiance_{name}.hdr", work, oracle.env())


def light_file(work: Path, variant, probes: int) -> Path:
    light = work / f"{variant.name}_light.rad"
    light.write_text(variant.scene_text(work, probes))
    return light


def error_of(picture: Path, reference, mask) -> float:
    from pyrad.image import read_picture
    rgb, header = read_picture(picture)
    return md.object_rms(reference, md.reduce(rgb, header), mask)


BENCH_VARIANTS = [md.Variant("straight_single", "straight", "single"),
                  md.Variant("straight_nearest", "straight", "nearest"),
                  md.Variant("straight_projection", "straight", "projection"),
                  md.Variant("straight_mksource", "straight", "mksource"),
                  md.Variant("mirror_projection", "mirror", "projection"),
                  md.Variant("mirror_reprojection", "mirror", "reprojection")]
LADDER_AD = (64, 16)        # projection and the mksource scene again at these -ad (-as
                            # half): equal settings, and so about equal time, with and without
                            # the sun pulled out (mksource's ambient rays see only the
                            # residual, smooth without the sun)


def precompute_diffuse(sequence: Path) -> float:
    """`pyrad probeseq precompute` of a sequence (NAME.diffuse.npz beside it, what
    --diffuse-preview reads), as a user would run it once before the renders: its seconds."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pyrad", "probeseq", "precompute", str(sequence)],
                   check=True, env=pyrad_env(), capture_output=True)
    return time.perf_counter() - started


def sh_preview(work: Path, scene: list[Path], words: list[str]) -> dict:
    """The straight sequence's scene with --diffuse-preview sh (its coefficients made once
    beforehand by pyrad probeseq precompute, as a user would; not in the render's time)."""
    precompute_diffuse(work / "straight.seq")
    return pyrad_render(work, "straight_sh_preview", scene, [*words, "--diffuse-preview", "sh"])


def compare_engines(work: Path, settings, oracle: timing.Oracle,
                    ladder=LADDER_AD) -> list[tuple]:
    """(label, pyrad result, Radiance result or None) for the reference and each variant."""
    from pyrad.image import read_picture
    excluded = work / "excluded.txt"
    excluded.write_text("\n".join(md.EXCLUDED) + "\n")
    words = rpict_words(settings)
    real = [md.HERE / "yard.rad", md.HERE / "objects.rad"]
    rows = [("reference (real yard)",
             pyrad_render(work, "reference", real, [*words, "-aE", excluded.name]),
             radiance_render(oracle, work, "reference", real, [*words, "-aE", excluded.name]))]
    for variant in BENCH_VARIANTS:
        light = light_file(work, variant, settings.probes)
        scene = [light, md.HERE / "objects.rad"]
        mine = pyrad_render(work, variant.name, scene, words)
        theirs = radiance_render(oracle, work, variant.name, scene, words) \
            if variant.method == "single" and variant.path != "mirror" else None
        rows.append((f"{variant.path} {variant.method}", mine, theirs))
        if variant.name == "straight_projection":
            rows.append(("straight SH preview", sh_preview(work, scene, words), None))
        if variant.name not in ("straight_projection", "straight_mksource"):
            continue
        for ad in ladder:
            fewer = rpict_words(dataclasses.replace(settings, divisions=ad))
            rows.append((f"{variant.path} {variant.method} -ad {ad}",
                         pyrad_render(work, f"{variant.name}_ad{ad}", scene, fewer), None))
    reference = md.reduce(*read_picture(rows[0][1]["picture"]))
    mask = md.object_mask(work, settings)
    for _, mine, theirs in rows:
        for result in (mine, theirs):
            if result is not None:
                result["rms"] = error_of(result["picture"], reference, mask)
    return rows


def print_table(rows, settings) -> None:
    print(f"\nobjects lit by probes, {settings.size}x{settings.size}, -ab 1 -aa 0 "
          f"-ad {settings.divisions} -as {settings.divisions // 2}, {settings.probes} probes "
          f"of {settings.probe_size}x{settings.probe_size} a path; RMS relative error over "
          "object pixels against pyrad's reference:")
    print(f"{'render':26s} {'pyrad s':>8s} {'MiB':>6s} {'rms':>7s}   {'Radiance s':>10s} "
          f"{'MiB':>6s} {'rms':>7s} {'ratio':>6s}")
    for label, mine, theirs in rows:
        line = f"{label:26s} {mine['seconds']:8.1f} {mine['peak']:6.0f} {mine['rms']:7.4f}"
        if theirs is not None:
            line += (f"   {theirs['seconds']:10.1f} {theirs['peak']:6.0f} {theirs['rms']:7.4f} "
                     f"{mine['seconds'] / theirs['seconds']:5.2f}x")
        print(line)
    by_label = {label: mine for label, mine, _ in rows}
    best = by_label.get("straight projection")
    for label, mine in by_label.items():
        if best is None or "mksource" not in label:
            continue
        same = by_label.get(label.replace("mksource", "projection"))
        print(f"{label}: error {same['rms'] / mine['rms']:.2f}x lower than projection's at "
              f"the same settings in {mine['seconds'] / same['seconds']:.2f}x its time; "
              f"{best['rms'] / mine['rms']:.2f}x lower than projection's at -ad "
              f"{settings.divisions} in {mine['seconds'] / best['seconds']:.2f}x its time")


# ---------------------------------------------------------------------------------------------
def memory_case(work: Path, count: int = 500, size: int = 512, distinct: int = 5) -> dict:
    """Peak memory of a 64x64 render lit by ``count`` probes of size x size."""
    import pyrad
    from pyrad.image import write_picture
    folder = work / "memory"
    folder.mkdir(parents=True, exist_ok=True)
    md.oconv([md.HERE / "yard.rad"], work / "yard.oct")
    scene = pyrad.load_scene([md.HERE / "yard.rad"])
    positions = np.column_stack([np.linspace(-2, 2, count), np.zeros(count),
                                 np.full(count, md.PATH_HEIGHT)])
    names = []
    for k, position in enumerate(positions[np.linspace(0, count - 1, distinct).astype(int)]):
        names.append(f"memory/probe_{k}.hdr")
        write_picture(work / names[-1], md.angular_probe(scene, position, size))
    pictures = [names[k * distinct // count] for k in range(count)]
    md.write_sequence(work / "memory.seq", positions, pictures,
                      [f"{count} probes of {size}x{size} (memory case)"])
    light = work / "memory_light.rad"
    light.write_text(md.PROBESEQ_LIGHT.format(sequence="memory.seq", cal="angmap.cal",
                                              method=1) + md.ENVIRONMENT)
    settings = dataclasses.replace(md.QUICK, size=64, divisions=64)
    result = pyrad_render(work, "memory", [light, md.HERE / "objects.rad"],
                          rpict_words(settings))
    result["stack_mib"] = count * size * size * 3 * 2 / 2 ** 20
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--ad", type=int, default=256)
    parser.add_argument("--probes", type=int, default=md.FULL.probes)
    parser.add_argument("--probe-size", type=int, default=md.FULL.probe_size)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "out" / "probeseq")
    parser.add_argument("--skip-probes", action="store_true",
                        help="reuse the probes already in --out")
    parser.add_argument("--ladder", default=",".join(map(str, LADDER_AD)),
                        help="projection and the mksource scene again at these -ad "
                        "(comma-separated; '' for none)")
    parser.add_argument("--memory-only", action="store_true")
    parser.add_argument("--skip-memory", action="store_true")
    args = parser.parse_args()
    if shutil.which(timing.TIME) is None:
        sys.exit(f"{timing.TIME} (GNU time) is needed for peak memory")
    work = args.out.resolve()
    work.mkdir(parents=True, exist_ok=True)
    settings = md.Settings(probes=args.probes, probe_size=args.probe_size, size=args.size,
                           divisions=args.ad)
    if not args.memory_only:
        md.oconv([md.HERE / "yard.rad"], work / "yard.oct")
        if not args.skip_probes:
            md.make_probes(work, settings)
        extra = tuple(int(ad) for ad in args.ladder.split(",") if ad.strip())
        print_table(compare_engines(work, settings, timing.Oracle(), extra), settings)
    if args.skip_memory:
        return 0
    memory = memory_case(work)
    verdict = "under" if memory["peak"] < MEMORY_LIMIT_MIB else "OVER"
    print(f"\n500 probes of 512x512 (stack {memory['stack_mib']:.0f} MiB in half floats), "
          f"64x64 render: {memory['seconds']:.1f} s, peak {memory['peak']:.0f} MiB "
          f"({verdict} {MEMORY_LIMIT_MIB:.0f} MiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
