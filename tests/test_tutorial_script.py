"""scenes/tutorial.sh through the opt-in shims, and the shims themselves."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from tests.conftest import SCENES, run_pyrad
from tests.first_run_helpers import AMBIENT_REASON, ambient_available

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


def _run_script(tmp_path, script_text: str, radiance):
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
    run = tmp_path / "run"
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


@pytest.mark.slow
@pytest.mark.oracle
@pytest.mark.xfail(not ambient_available(), reason=AMBIENT_REASON, strict=True)
def test_tutorial_script_as_written(tmp_path, radiance):
    _run_script(tmp_path, (SCENES / "tutorial.sh").read_text(), radiance)


@pytest.mark.slow
@pytest.mark.oracle
@pytest.mark.skipif(ambient_available(), reason="-ab works: the script runs as written")
def test_tutorial_script_with_ab0(tmp_path, radiance):
    text = (SCENES / "tutorial.sh").read_text()
    assert text.count("-ab 1") == 2
    _run_script(tmp_path, text.replace("-ab 1", "-ab 0"), radiance)
