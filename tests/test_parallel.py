"""rpict's worker processes (pyrad.render.parallel): the picture never depends on how many
processes render it, failures in a worker reach the user as one message, nothing hangs.

Workers are forked only by a process that has not built an Embree scene yet, so every render
with workers here runs in a fresh interpreter (a subprocess)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, strategies as st

from conftest import SCENES, run_pyrad
from pyrad.image import read_picture
from pyrad.render import chunks
from pyrad.render.chunks import CHUNK_PIXELS, chunk_bounds
from pyrad.render.parallel import deferred, farm as pixel_farm
from pyrad.render.parallel.farm import MIN_PARALLEL_PIXELS

SIZE = ["-x", "240", "-y", "240"]      # 240x160 with the 60x40 tutorial view: above the
                                       # pixel count from which workers are used


@given(st.integers(0, 10 * CHUNK_PIXELS))
def test_chunks_cover_a_request_once_each_no_bigger_than_a_chunk(n):
    bounds = chunk_bounds(n)
    assert bounds[0] == 0 and bounds[-1] == n
    sizes = np.diff(bounds)
    assert (sizes >= 0).all() and (sizes <= CHUNK_PIXELS).all()
    if n >= 2 * chunks.MIN_CHUNK_PIXELS:
        assert len(sizes) >= 2          # a request worth sharing is shared


def test_worker_count_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv("PYRAD_PROCESSES", "3")
    assert pixel_farm.worker_count() == 3
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv("PYRAD_PROCESSES", bad)
        with pytest.raises(Exception, match="PYRAD_PROCESSES"):
            pixel_farm.worker_count()


def test_a_shared_ambient_cache_keeps_the_picture_in_one_process():
    from pyrad.render.params import RenderParams
    params = RenderParams.for_rpict()
    params.ambient_bounces, params.ambient_accuracy = 1, 0.1
    assert deferred.shares_ambient_cache(params)
    params.ambient_accuracy = 0.0
    assert not deferred.shares_ambient_cache(params)


def test_only_hemispheres_at_the_last_bounce_leave_the_cache_alone():
    from pyrad.render.ambient.new_records import hemispheres_leave_cache_alone
    from pyrad.render.params import RenderParams
    params = RenderParams.for_rpict()
    params.ambient_bounces, params.ambient_accuracy = 1, 0.1
    assert hemispheres_leave_cache_alone(params)
    params.ambient_value_weight = 8          # -aw: the default value reads the cache
    assert not hemispheres_leave_cache_alone(params)
    params.ambient_value_weight = 0
    params.ambient_bounces = 2               # level-1 samples make records themselves
    assert not hemispheres_leave_cache_alone(params)


# A fresh interpreter that records whether workers were started, then runs pyrad rpict.
RUN_COUNTING_WORKERS = textwrap.dedent("""
    import sys
    from pyrad.render.parallel import farm as pixel_farm
    started = pixel_farm.ProcessFarm.__init__
    def counting(self, make, workers):
        sys.stderr.write(f"workers: {workers}\\n")
        started(self, make, workers)
    pixel_farm.ProcessFarm.__init__ = counting
    submit = pixel_farm.ProcessFarm.submit_tasks
    def telling(self, kind, tasks):
        sys.stderr.write(f"tasks: {kind}\\n")
        return submit(self, kind, tasks)
    pixel_farm.ProcessFarm.submit_tasks = telling
    from pyrad.cli import main
    sys.exit(main(sys.argv[1:]))
""")


def rpict_in_fresh_process(args, output, processes: int, cwd):
    env = dict(os.environ, PYRAD_PROCESSES=str(processes))
    with open(output, "wb") as out:
        done = subprocess.run([sys.executable, "-c", RUN_COUNTING_WORKERS, "rpict", *args],
                              stdout=out, stderr=subprocess.PIPE, env=env, cwd=cwd,
                              timeout=300)
    return done.returncode, done.stderr.decode()


@pytest.fixture(scope="module")
def tutorial_octree(tmp_path_factory):
    path = tmp_path_factory.mktemp("farm") / "scene.poct"
    path.write_bytes(run_pyrad("oconv", "scene.rad", cwd=SCENES, check=True).stdout)
    return path


@pytest.mark.parametrize("options", [
    ["-ps", "1"],
    ["-ps", "4", "-pt", "0.05"],
    ["-ps", "1", "-ab", "1", "-aa", "0", "-ad", "16", "-as", "0"],
    # a cache: it stays in one process; the records' hemispheres go to the workers, and the
    # pixels, whose ambient light the cache's process adds (pyrad.render.parallel.deferred)
    ["-ps", "2", "-ab", "1", "-aa", "0.15", "-ad", "32", "-as", "8", "-ar", "16"],
])
def test_same_seed_same_picture_whatever_the_number_of_processes(tutorial_octree, tmp_path,
                                                                  options):
    pictures, distances = [], []
    for processes in (1, 2, 3):
        zfile = tmp_path / f"z{processes}"
        args = ["-vf", "camera.vp", *SIZE, "-u-", *options, "-z", str(zfile),
                str(tutorial_octree)]
        status, err = rpict_in_fresh_process(args, tmp_path / f"p{processes}.hdr", processes,
                                             SCENES)
        assert status == 0, err
        assert ("workers:" in err) == (processes > 1), err
        if processes > 1:
            cached = "-aa" in options and options[options.index("-aa") + 1] != "0"
            assert ("tasks: hemispheres" in err) == cached, err
            assert "tasks: pixels" in err, err     # with a cache: their ambient light deferred
        pictures.append(read_picture(tmp_path / f"p{processes}.hdr")[0])
        distances.append(zfile.read_bytes())
    assert pictures[0].shape[0] * pictures[0].shape[1] >= MIN_PARALLEL_PIXELS
    assert pictures[0].max() > 0
    for picture, zbytes in zip(pictures[1:], distances[1:]):
        np.testing.assert_array_equal(picture, pictures[0])
        assert zbytes == distances[0]


@pytest.mark.parametrize("options", [[], ["-ab", "1", "-aa", "0.2", "-ad", "16", "-as", "0"]])
def test_progress_reports_count_the_workers_rays(tutorial_octree, tmp_path, options):
    args = ["-vf", "camera.vp", *SIZE, "-ps", "1", "-t", "1000", *options,
            str(tutorial_octree)]
    counts = []
    for processes in (1, 2):
        status, err = rpict_in_fresh_process(args, tmp_path / "p.hdr", processes, SCENES)
        assert status == 0, err
        last = [line for line in err.splitlines() if "100.00%" in line][-1]
        counts.append(int(last.split("rpict: ")[1].split()[0]))
    assert counts[0] == counts[1] > 240 * 160


WORKER_FAILS = textwrap.dedent("""
    import sys
    from pyrad.errors import PyradError
    from pyrad.render.parallel import farm as pixel_farm
    import numpy as np
    def broken_scene():
        raise PyradError("scene.cal, line 3: made-up failure")
    class Dying:
        def run(self, kind, index, args):
            import os
            os._exit(9)
    dies = Dying
    farm = pixel_farm.ProcessFarm({make}, 2)
    try:
        farm(np.arange(5000), np.zeros(5000, int))
    except PyradError as exc:
        print("error:", exc)
    finally:
        farm.close()
""")


@pytest.mark.parametrize("make, message", [
    ("broken_scene", "error: scene.cal, line 3: made-up failure"),
    ("dies", "error: a pyrad worker process died"),
])
def test_a_failing_worker_is_one_clear_error(make, message):
    done = subprocess.run([sys.executable, "-c", WORKER_FAILS.format(make=make)],
                          capture_output=True, text=True, timeout=60)
    assert message in done.stdout, done.stdout + done.stderr
    assert "Traceback" not in done.stdout
