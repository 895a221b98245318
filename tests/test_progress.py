"""Progress while a picture is made (pyrad.render.progress): rpict's -t reports in Radiance's
format at least every -t seconds, told from inside a band's long phases (not only when
scanlines are finished), the terminal bar with rate and time left, the API's progress=
callback; and the picture is the same with reports or without.

Time is a fake clock that moves only when it is read (progress.CLOCK), so the counts and
gaps asserted here do not depend on how loaded the machine is."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import pyrad
from conftest import SCENES
from pyrad.render import progress

# Radiance's report (src/rt/rpict.c report()), after pyrad's "pyrad rpict: "
REPORT = re.compile(r"^pyrad (rpict|render): (\d+) rays, (\d+\.\d\d)% after \d+\.\d{3}u "
                    r"\d+\.\d{3}s \d+\.\d{3}r hours on \S+ \(PID \d+\)$")
STEP = 0.25            # fake seconds that pass at each reading of the clock


class FakeClock:
    def __init__(self, step: float = STEP):
        self.now, self.step = 1000.0, step

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def test_a_meter_calls_back_every_interval_of_its_clock():
    clock = FakeClock(1.0)
    calls = []
    meter = progress.Meter(5, lambda: calls.append(clock.now), clock)
    for _ in range(23):
        meter.tick()
    assert len(calls) == 4
    assert np.allclose(np.diff(calls), 5.0)
    assert 0 <= meter.timeout() <= 5


def test_inner_phases_count_at_their_weight():
    meter = progress.Meter(1, lambda: None, FakeClock())
    with meter.phase(10) as picture:
        picture.done = 4                          # 4 of 10 scanlines
        with meter.phase(100, weight=2) as band:  # the next 2 scanlines
            band.done = 50
            assert meter.fraction() == pytest.approx(0.5)
            with meter.phase(4) as rest:          # no weight: the rest of the band
                rest.done = 2
                assert meter.fraction() == pytest.approx((4 + 2 * 0.75) / 10)
        assert meter.fraction() == pytest.approx(0.4)  # the band left: its share is undone
    assert meter.stack == []


def test_the_bar_tells_share_rays_rate_and_time_left():
    text = progress.bar_text("rpict", 0.25, 3_000_000, 20.0)
    assert text.startswith("rpict  25.0% [")
    assert "3.0M rays" in text and "150.0k/s" in text
    assert text.endswith("0:20<1:00")
    assert progress.bar_text("rpict", 0.0, 0, 0.0).endswith("0:00<?")


SCENE = ["scene.rad"]
VIEW = "-vf camera.vp"
# one band (64x40 < 65536 pixels), -ab 1 with a cache: long phases inside it
OPTIONS = dict(x=64, y=64, ab=1, aa=0.2, ad=32, as_=0, ar=16)


@pytest.fixture(scope="module")
def scene():
    cwd = os.getcwd()
    os.chdir(SCENES)
    try:
        yield pyrad.load_scene(SCENE)
    finally:
        os.chdir(cwd)


def test_the_callback_is_told_from_inside_a_band_and_the_picture_is_the_same(
        scene, monkeypatch):
    monkeypatch.chdir(SCENES)
    quiet = pyrad.render(scene, VIEW, **OPTIONS)
    monkeypatch.setattr(progress, "CLOCK", FakeClock(0.02))
    reports = []
    told = pyrad.render(scene, VIEW, t=1, progress=reports.append, **OPTIONS)
    np.testing.assert_array_equal(told.rgb, quiet.rgb)
    inside = [r for r in reports if r.rows_done == 0]
    assert len(inside) >= 3, reports                # before any scanline was finished
    fractions = [r.fraction for r in reports]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert len({round(f, 4) for f in fractions if 0 < f < 1}) >= 3   # it moves on inside
    gaps = np.diff([r.elapsed for r in reports[:-1]])
    assert gaps.min() >= 1 - 1e-9 and gaps.max() <= 1.2, gaps       # -t 1 within 20%
    rows = told.rgb.shape[0]
    assert reports[-1].rays > rows * 64 and reports[-1].rows == rows


def test_render_t_writes_radiance_reports_to_stderr(scene, monkeypatch, capsys):
    monkeypatch.chdir(SCENES)
    monkeypatch.setattr(progress, "CLOCK", FakeClock())
    pyrad.render(scene, VIEW, t=3, **OPTIONS)
    lines = capsys.readouterr().err.splitlines()
    reports = [REPORT.match(line) for line in lines if "rays, " in line]
    assert len(reports) >= 4 and all(reports), lines
    assert reports[0].group(3) == "0.00" and reports[-1].group(3) == "100.00"


def test_a_callback_that_raises_stops_the_render(scene, monkeypatch):
    monkeypatch.chdir(SCENES)
    monkeypatch.setattr(progress, "CLOCK", FakeClock())

    def stop(report):
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        pyrad.render(scene, VIEW, progress=stop, **OPTIONS)


# rpict in a fresh interpreter with the fake clock in its main process
RPICT_FAKE_CLOCK = textwrap.dedent("""
    import sys
    from pyrad.render import progress
    class FakeClock:
        now = 1000.0
        def __call__(self):
            self.now += %r
            return self.now
    progress.CLOCK = FakeClock()
    from pyrad.cli import main
    sys.exit(main(sys.argv[1:]))
""" % STEP)


def test_rpict_t_reports_on_time_from_inside_one_band(tmp_path):
    env = dict(os.environ, PYRAD_PROCESSES="1")
    args = ["rpict", "-vf", "camera.vp", "-x", "64", "-y", "64", "-ab", "1", "-aa", "0.2",
            "-ad", "32", "-as", "0", "-ar", "16", "-t", "2", "-o", str(tmp_path / "p.hdr")]
    oct_path = tmp_path / "scene.oct"
    with open(oct_path, "wb") as out:
        subprocess.run([sys.executable, "-m", "pyrad", "oconv", "scene.rad"], cwd=SCENES,
                       stdout=out, check=True, env=env)
    done = subprocess.run([sys.executable, "-c", RPICT_FAKE_CLOCK, *args, str(oct_path)],
                          cwd=SCENES, capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "rays, " in line]
    matches = [REPORT.match(line) for line in lines]
    assert all(matches), lines
    percents = [float(m.group(3)) for m in matches]
    assert percents[0] == 0.0 and percents[-1] == 100.0
    assert percents == sorted(percents)
    assert len([p for p in percents if 0 < p < 100]) >= 3, lines   # the picture is one band
