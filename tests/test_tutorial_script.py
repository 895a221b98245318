"""scenes/tutorial.sh through the opt-in shims, and the shims themselves."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from tests.conftest import SCENES, run_pyrad

import ibl_probe as ibl          # tests/ is on sys.path (pytest's rootdir-less conftest import)
import picture_compare as pc

TUTORIAL_LINES = [  # scenes/commands.sh's steps 4-7, which tutorial.sh must run word for word
    "oconv scene.rad > scene.oct",
    "rview -vf camera.vp scene.oct",
    "ximage beach_probe.hdr",
    "rview -ab 1 -ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8 -vf camera.vp scene.oct",
    "rpict -x 800 -y 800 -t 30 -ab 1 -ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8 "
    "-vf camera.vp scene.oct > render.hdr",
    "pfilt -1 -x /3 -y /3 -r 1 render.hdr > filtered.hdr",
]


def test_tutorial_script_has_the_tutorials_lines_word_for_word():
    script = (SCENES / "tutorial.sh").read_text().splitlines()
    commands = (SCENES / "commands.sh").read_text().splitlines()
    for line in TUTORIAL_LINES:
        assert line in commands and line in script, line


def test_shims_run_pyrad_and_never_overwrite_other_files(tmp_path):
    result = run_pyrad("shims", tmp_path / "bin", check=True)
    assert "export PATH=" in result.stdout.decode()
    rpict = tmp_path / "bin" / "rpict"
    assert os.access(rpict, os.X_OK) and not (tmp_path / "bin" / "demo").exists()
    version = subprocess.run([str(rpict), "-version"], capture_output=True, env={})
    assert version.returncode == 0 and version.stdout.startswith(b"pyrad ")
    (tmp_path / "bin" / "oconv").write_text("#!/bin/sh\necho real radiance\n")
    refused = run_pyrad("shims", tmp_path / "bin")
    assert refused.returncode == 1 and b"oconv" in refused.stderr
    assert (tmp_path / "bin" / "oconv").read_text().endswith("echo real radiance\n")
    run_pyrad("shims", "--force", tmp_path / "bin", check=True)
    assert "pyrad shim" in (tmp_path / "bin" / "oconv").read_text()
    assert run_pyrad("shims", "--bogus", tmp_path).returncode == 2


def _run_script(tmp_path, script_text: str, radiance, probe=None):
    """Run the script through pyrad's shims in tmp_path/run and check its pictures; with
    `probe`, that picture is put in the work directory as beach_probe.hdr first (the script
    must then use it, not make its stand-in). Returns the work directory."""
    run = tmp_path / "run"
    if probe is not None:
        run.mkdir()
        shutil.copy(probe, run / "beach_probe.hdr")
    shims = tmp_path / "shims"
    run_pyrad("shims", shims, check=True)
    env = dict(os.environ, PATH=f"{shims}{os.pathsep}{os.environ['PATH']}")
    # the script finds scene.rad etc. beside itself (and angmap.cal in ../cal): run a copy
    # in a copied layout, so the checkout is never written to
    scenes = tmp_path / "scenes"
    shutil.copytree(SCENES, scenes)
    shutil.copytree(SCENES.parent / "cal", tmp_path / "cal")
    copy = scenes / "tutorial.sh"
    copy.write_text(script_text)
    result = subprocess.run(["sh", str(copy), str(tmp_path / "run")], env=env,
                            stdin=subprocess.DEVNULL, capture_output=True, timeout=7200)
    assert result.returncode == 0, result.stderr.decode()[-3000:]
    if probe is not None:
        assert b"stand-in" not in result.stderr
        assert (run / "beach_probe.hdr").read_bytes() == probe.read_bytes()
    sizes = {}
    for name in ("render.hdr", "filtered.hdr", "beach_probe.hdr"):
        info = radiance.run("getinfo", "-d", run / name).stdout.decode()
        match = re.search(r"-Y\s+(\d+)\s+\+X\s+(\d+)", info)
        assert match, (name, info)
        sizes[name] = (int(match.group(1)), int(match.group(2)))
    assert sizes["render.hdr"][1] == 800
    # filtered.hdr is Radiance's pfilt of render.hdr
    expected = radiance.run("pfilt", "-1", "-x", "/3", "-y", "/3", "-r", "1",
                            run / "render.hdr").stdout
    (tmp_path / "expected.hdr").write_bytes(expected)
    from pyrad.image import read_picture
    ours, _ = read_picture(run / "filtered.hdr")
    theirs, _ = read_picture(tmp_path / "expected.hdr")
    assert ours.shape == theirs.shape
    scale = np.maximum(theirs.max(axis=-1, keepdims=True), 1e-6)
    assert np.all(np.abs(ours - theirs) <= 0.02 * scale)
    import imageio.v3 as iio
    for png in ("rview.png", "beach_probe.png"):
        assert iio.imread(run / png).max() > 0
    return run


@pytest.mark.slow
@pytest.mark.oracle
def test_tutorial_script_as_written(tmp_path, radiance):
    """The script as written, through pyrad's shims, lit by Radiance's overcast probe (put in
    its work directory as beach_probe.hdr); then issue "First run"'s measure: pyrad's
    filtered.hdr is no further from a converged Radiance reference of the same scene and view
    than Radiance's own filtered.hdr from the same lines (-ss for -sj, which Radiance lacks;
    -t 30 dropped: progress reports only), RMS after the measure's 128-px reduction (of
    267x168 pictures: 128x80 for all), at most 1.1x. Radiance's error varies with its seed, so it is the mean over RADIANCE_RUNS
    renders: the lines as written (-u-) and one -u+ render. Measured (2-core machine):
    pyrad 0.0414, Radiance 0.0412 and 0.0418, ratio 1.000; the test takes ~7 min (pyrad's
    script ~2 min, Radiance's two renders ~35 s each, the 800-px reference ~3 min)."""
    (tmp_path / "probe").mkdir()
    probe = ibl.make_probe(radiance, tmp_path / "probe")
    run = _run_script(tmp_path, (SCENES / "tutorial.sh").read_text(), radiance, probe=probe)
    theirs_dir = _radiance_from_the_same_lines(radiance, run, tmp_path / "radiance")
    octree = theirs_dir / "scene.oct"
    store = ibl.ReferenceStore(radiance, tmp_path / "references")
    digest = ibl.scene_digest(theirs_dir, ["scene.rad", "beach_probe.hdr", "camera.vp"])
    # the reference has the tutorial render's own geometry (800 px wide, one sample a pixel,
    # pfilt'd /3 to 267x168 like filtered.hdr), so all three reductions end at the same size:
    # ibl.converged_view(128)'s 384x242 reduces to 128x81 but a 267x168 picture to 128x80
    reference = store.filtered(octree, digest,
                               ["-ab", "1", *ibl.CONVERGED_AMBIENT, "-u-", "-vf", "camera.vp",
                                "-x", 800, "-y", 800, "-ps", 1], ibl.CONVERGED_FILTER)
    reduced_reference = _reduced(radiance, reference, tmp_path)
    ours = _reduced(radiance, run / "filtered.hdr", tmp_path)
    theirs = [_reduced(radiance, p, tmp_path) for p in sorted(theirs_dir.glob("filtered*.hdr"))]
    assert len(theirs) == RADIANCE_RUNS
    assert all(t.shape == ours.shape == reduced_reference.shape for t in theirs), \
        (ours.shape, reduced_reference.shape, [t.shape for t in theirs])
    pyrad_error = pc.compare_arrays(reduced_reference, ours)
    radiance_errors = [pc.compare_arrays(reduced_reference, t) for t in theirs]
    radiance_rms = float(np.mean([c.rms for c in radiance_errors]))
    print(f"\ntutorial.sh vs converged Radiance ({ours.shape[1]}x{ours.shape[0]}): pyrad "
          f"{pyrad_error}; Radiance {[str(c) for c in radiance_errors]} (mean RMS "
          f"{radiance_rms:.4f}); ratio {pyrad_error.rms / radiance_rms:.3f} (limit 1.1)")
    assert pyrad_error.rms <= 1.1 * radiance_rms


RADIANCE_RUNS = 2           # Radiance renders from the tutorial's lines (seeds -u-, -u+)


def _radiance_lines() -> tuple[list, list]:
    """The tutorial's rpict and pfilt words for Radiance: -ss for -sj, no -t, no redirection."""
    rpict = TUTORIAL_LINES[4].replace("-sj 1", "-ss 1").replace("-t 30 ", "")
    rpict_words = rpict.split(">")[0].split()[1:-1]          # options, not the octree
    pfilt_words = TUTORIAL_LINES[5].split(">")[0].split()[1:-1]
    assert "-ss" in rpict_words and "-sj" not in rpict_words and "-ab" in rpict_words
    return rpict_words, pfilt_words


def _radiance_from_the_same_lines(radiance, run, work):
    """Radiance's oconv, rpict and pfilt of the script's final scene.rad (the IBL scene with
    the probe) in a copy of its work directory: filtered.hdr (-u-) and filtered_u<i>.hdr."""
    work.mkdir()
    for name in ("scene.rad", "camera.vp", "beach_probe.hdr", "angmap.cal"):
        if (run / name).exists():
            shutil.copy(run / name, work / name)
    (work / "scene.oct").write_bytes(radiance.run("oconv", "scene.rad", cwd=work).stdout)
    rpict_words, pfilt_words = _radiance_lines()
    for i in range(RADIANCE_RUNS):
        suffix = "" if i == 0 else f"_u{i}"
        seed = [] if i == 0 else ["-u+"]
        render = work / f"render{suffix}.hdr"
        render.write_bytes(radiance.run("rpict", *rpict_words, *seed, "scene.oct",
                                        cwd=work).stdout)
        (work / f"filtered{suffix}.hdr").write_bytes(
            radiance.run("pfilt", *pfilt_words, render.name, cwd=work).stdout)
    return work


def _reduced(radiance, picture, work):
    """The measure's 128-px reduction (Radiance's pfilt -pa 1, decoded by pvalue), finite."""
    out = work / "reduced" / picture.parent.name      # the stems repeat across directories
    out.mkdir(parents=True, exist_ok=True)
    values = pc.reduce_picture(radiance, picture, out)
    assert np.all(np.isfinite(values)), picture
    return values
