"""Worker processes where fork() is not safe: a process that holds threads (a Jupyter kernel)
or has built an Embree scene (its second render) starts them afresh (forkserver), and the
picture is the one a single process renders.

The script runs as a file in a fresh interpreter, its renders at the top level with no
``if __name__ == "__main__":`` guard, as a user's script would be: a worker started afresh
must not run the parent's main script again."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from conftest import SCENES

SCRIPT = textwrap.dedent("""
    import os, threading
    import numpy as np
    import pyrad
    from pyrad.render.parallel import farm

    hold = threading.Event()
    threading.Thread(target=hold.wait, daemon=True).start()    # a kernel's threads
    assert threading.active_count() > 1
    scene = pyrad.load_scene("scene.rad")
    options = dict(x=200, y=200, ps=1, ab=1, aa=0.15, ad=16, as_=0, ar=16)
    pictures = []
    for processes in ("2", "2", "1"):
        os.environ["PYRAD_PROCESSES"] = processes
        farm.last_farm.clear()
        rgb, header = pyrad.render(scene, "-vf camera.vp", **options)
        used = farm.last_farm
        print("render", processes, used.get("method"), used.get("workers"),
              used["farm"].tasks_done if used else 0, flush=True)
        pictures.append(rgb)
    print("same", all(np.array_equal(pictures[-1], p) for p in pictures[:-1]))
    hold.set()
""")


def test_renders_in_a_process_with_threads_use_fresh_workers(tmp_path):
    script = tmp_path / "notebook_like.py"
    script.write_text(SCRIPT)
    env = dict(os.environ)
    env.pop("PYRAD_PROCESSES", None)
    done = subprocess.run([sys.executable, str(script)], cwd=SCENES, capture_output=True,
                          text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = [line.split() for line in done.stdout.splitlines()]
    renders = [words for words in lines if words[0] == "render"]
    assert len(renders) == 3, done.stdout + done.stderr
    for words in renders[:2]:             # threads running; the second after Embree too
        assert words[2:4] == ["forkserver", "2"], done.stdout
        assert int(words[4]) > 0, done.stdout          # the workers answered tasks
    assert renders[2][2:] == ["None", "None", "0"], done.stdout     # one process
    assert ["same", "True"] in lines, done.stdout
    assert done.stdout.count("render") == 3          # the script ran once, not per worker


def test_a_scene_that_cannot_be_handed_over_renders_in_one_process_with_a_warning(
        monkeypatch, capsys):
    from pyrad.render.params import RenderParams
    from pyrad.render.parallel import farm
    monkeypatch.setattr(farm, "fork_is_safe", lambda: False)
    monkeypatch.setenv("PYRAD_PROCESSES", "2")
    params = RenderParams.for_rpict()
    unpicklable = lambda: None                                # noqa: E731 (a lambda on purpose)
    assert farm.start_farm(unpicklable, params, 10 ** 7, fresh_start=unpicklable) is None
    assert "rendering in one process" in capsys.readouterr().err
    # below four times the fork threshold a fresh start does not pay: no workers, no word
    small = farm.FRESH_START_FACTOR * farm.MIN_PARALLEL_PIXELS - 1
    assert farm.start_farm(unpicklable, params, small, fresh_start=unpicklable) is None
    assert capsys.readouterr().err == ""
