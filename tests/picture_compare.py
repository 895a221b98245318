"""Picture conformance: Radiance's own comparison measure and helpers that render a scene with
Radiance (the oracle) and with pyrad in a scratch directory.

The measure is the rule Radiance's test suite applies (radcompare -rel 0.007 -rms 0.1 -max 1.5,
src/util/radcompare.c real_check/color_check), after both pictures are reduced by the oracle's
`pfilt -1 -r 1 -x 128 -y 128 -pa 1`, so the reduction is identical for both:

- per pixel two values are compared: the grey value (R+G+B)/3, and the channel that is
  largest in the REFERENCE pixel (ties: green over red, blue only if strictly larger);
- each difference is relative: |a-b| / ((|a|+|b|)/2), the denominator floored at rel_min;
- the maximum over all values must not exceed max_lim, the RMS over all values (two per
  pixel) must not exceed rms_lim.

radcompare stops at the first value over max_lim; the verdict is the same as computing every
value and testing max and RMS, which is what `Comparison` holds (the numbers are the report).
Pixels are decoded by the oracle's pvalue (-df: Radiance's own colr_color) and reduced by the
oracle's pfilt, so the whole measure is Radiance's except the arithmetic, which is the one
`pyrad radcompare` and pyrad.compare_pictures use (pyrad.image.compare): tests and users share
one comparison, itself checked against Radiance's radcompare (tests/test_radcompare.py).
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np

import frozen_references
from conftest import run_pyrad

from pyrad.image import compare as _measure
from pyrad.image.compare import Comparison  # noqa: F401  (the tests' result type)

REL_MIN = _measure.TEST_REL_MIN
RMS_LIMIT = _measure.TEST_RMS_LIMIT
MAX_LIMIT = _measure.TEST_MAX_LIMIT
REDUCE_ARGS = _measure.REDUCE_WORDS


def relative_differences(reference: np.ndarray, test: np.ndarray,
                         rel_min: float = REL_MIN) -> np.ndarray:
    """radcompare's per-value relative differences of two (H, W, 3) pictures, shape (H, W, 2):
    [..., 0] grey value, [..., 1] the reference pixel's largest channel (pyrad radcompare's
    own arithmetic, pyrad.image.compare)."""
    return _measure.relative_differences(reference, test, rel_min)


def compare_arrays(reference: np.ndarray, test: np.ndarray, rel_min: float = REL_MIN) -> Comparison:
    """The measure on two already reduced pictures (pyrad radcompare's)."""
    return _measure.compare_arrays(reference, test, rel_min)


# ---------------------------------------------------------------------------------------------
# reading and reducing pictures with the oracle
def picture_values(radiance, picture: Path) -> np.ndarray:
    """Pixel values of a Radiance picture as Radiance decodes them: (H, W, 3) float32 in
    scanline order (top row first), via `pvalue -h -df` (binary floats, no coordinates)."""
    size = radiance.run("getinfo", "-d", picture).stdout.decode().split(":", 1)[1].split()
    res = dict(zip(size[0::2], size[1::2]))
    height, width = int(res.get("-Y", res.get("+Y"))), int(res.get("+X", res.get("-X")))
    raw = radiance.run("pvalue", "-h", "-H", "-df", picture).stdout
    values = np.frombuffer(raw, dtype=np.float32)
    if values.size != height * width * 3:
        raise AssertionError(f"pvalue gave {values.size} values for a {width}x{height} picture")
    return values.reshape(height, width, 3)


def reduce_picture(radiance, picture: Path, out_dir: Path) -> np.ndarray:
    """The oracle's `pfilt -1 -r 1 -x 128 -y 128 -pa 1` of a picture, decoded."""
    reduced = Path(out_dir) / (Path(picture).stem + ".cmp128.hdr")
    reduced.write_bytes(radiance.run("pfilt", *REDUCE_ARGS, Path(picture).resolve()).stdout)
    return picture_values(radiance, reduced)


def compare_pictures(radiance, reference: Path, test: Path, work_dir: Path | None = None,
                     rel_min: float = REL_MIN) -> Comparison:
    """Radiance's picture comparison of two picture files (reduced to 128x128 first)."""
    work = Path(work_dir) if work_dir is not None else Path(test).parent
    ref = reduce_picture(radiance, reference, work)
    tst = reduce_picture(radiance, test, work)
    return compare_arrays(ref, tst, rel_min)


# ---------------------------------------------------------------------------------------------
# rendering a scene both ways in a scratch directory
def stage_scene(files: list[Path], work_dir: Path) -> Path:
    """Copy scene files (.rad, .cal, .vp, pictures) into the scratch directory."""
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    for f in files:
        shutil.copy(f, work / Path(f).name)
    return work


def radiance_oconv(radiance, work_dir: Path, *rad_files: str, name: str = "radiance.oct") -> Path:
    """Radiance's oconv of scene files in work_dir. Its octree refers back to the scene files
    (rpict reloads them), so it stays in work_dir."""
    octree = Path(work_dir) / name
    octree.write_bytes(radiance.run("oconv", *rad_files, cwd=work_dir).stdout)
    return octree


def radiance_rpict(radiance, octree: Path, args, output: Path) -> Path:
    """Radiance's `rpict ARGS octree` into `output`; a -u+ render is the frozen one for the
    same octree, files, options and output name where one was kept (tests/frozen_references)."""
    output, words = Path(output), [str(a) for a in args]
    def render() -> bytes:
        return radiance.run("rpict", *words, octree.name, cwd=octree.parent).stdout
    if "-u+" in words:
        key = f"{_inputs_digest(octree, words)}|rpict {' '.join(words)}|{output.name}"
        output.write_bytes(frozen_references.seeded_render(key, render))
    else:
        output.write_bytes(render())
    return output


def _inputs_digest(octree: Path, words) -> str:
    """Hash of the octree and of every option word naming a file beside it (a view file)."""
    digest = hashlib.sha256(Path(octree).read_bytes())
    for word in words:
        named = Path(octree).parent / word
        if named.is_file():
            digest.update(word.encode() + b"\0" + named.read_bytes())
    return digest.hexdigest()[:16]


def radiance_pfilt(radiance, picture: Path, args, output: Path) -> Path:
    output = Path(output)
    output.write_bytes(radiance.run("pfilt", *map(str, args), Path(picture).resolve()).stdout)
    return output


def pyrad_checked(*args, cwd: Path) -> bytes:
    """Run `pyrad ARGS` in cwd; fail the test with pyrad's stderr if it fails."""
    result = run_pyrad(*args, cwd=cwd)
    if result.returncode != 0:
        raise AssertionError(f"pyrad {' '.join(map(str, args))} failed ({result.returncode}):\n"
                             f"{result.stderr.decode(errors='replace')}")
    return result.stdout


def pyrad_oconv(work_dir: Path, *rad_files: str, name: str = "pyrad.oct") -> Path:
    octree = Path(work_dir) / name
    octree.write_bytes(pyrad_checked("oconv", *rad_files, cwd=work_dir))
    return octree


def pyrad_rpict(octree: Path, args, output: Path) -> Path:
    output = Path(output)
    output.write_bytes(pyrad_checked("rpict", *map(str, args), octree.name, cwd=octree.parent))
    return output


def pyrad_pfilt(picture: Path, args, output: Path) -> Path:
    output = Path(output)
    output.write_bytes(pyrad_checked("pfilt", *map(str, args), Path(picture).resolve(),
                                     cwd=Path(output).parent))
    return output
