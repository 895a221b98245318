"""pyrad rpict against Radiance's rpict, a sequential transcription of its pixel sampling,
analytic distances, recovery and option errors."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyrad.cli import run_command
from pyrad.image import read_picture
from pyrad.render.picture_sampler import PixelTracer, render_rows, sample_steps
from pyrad.scene.compile import compile_scene
from pyrad.scene.compiled import save
from pyrad.scene.reader import read_scene_text

from conftest import run_pyrad

# Values that do not depend on sampling: glows seen directly, a glow on a 360-degree source.
GLOW_SCENE = """
void glow red 0 0 4 1 0.2 0.1 0
red sphere ball 0 0 4 0 5 0 1
void glow green 0 0 4 0.1 0.9 0.2 0
green polygon floor 0 0 12  -4 -4 -1.5  4 -4 -1.5  4 8 -1.5  -4 8 -1.5
void glow white 0 0 4 0.6 0.6 0.6 0
white cylinder post 0 0 7  -2 3 -1.5  -2 3 1.5  0.4
white ring disc 0 0 8  2.5 4 0.5  -1 0 0  0.2 0.7
void glow blue 0 0 4 0.1 0.3 0.8 0
blue source sky 0 0 4 0 0 1 360
"""

# A smooth picture: a glow whose colour varies slowly with direction.
SMOOTH_SCENE = """
void colorfunc smooth 4 .6+.3*Dx .5+.4*Dz .4+.2*Dx*Dz . 0 0
smooth glow shade 0 0 4 1 1 1 0
shade source everything 0 0 4 0 1 0 360
"""

VIEWS = {
    "v": "-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 70 -vv 55",
    "l": "-vtl -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 5 -vv 4",
    "h": "-vth -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 180 -vv 180",
    "a": "-vta -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 360 -vv 360",
    "c": "-vtc -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 360 -vv 100",
    "s": "-vts -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 220 -vv 160",
}


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """Each test scene as pyrad's compiled scene and its .rad text."""
    base = tmp_path_factory.mktemp("rpict_scenes")
    made = {}
    for name, text in (("glow", GLOW_SCENE), ("smooth", SMOOTH_SCENE)):
        rad = base / f"{name}.rad"
        rad.write_text(text)
        oct_path = base / f"{name}.poct"
        save(compile_scene(read_scene_text(text, str(rad))), oct_path)
        made[name] = (oct_path, rad)
    return made


def radiance_octree(radiance, rad: Path) -> Path:
    octree = rad.with_suffix(".oct")
    if not octree.exists():
        octree.write_bytes(radiance.run("oconv", rad.name, cwd=rad.parent).stdout)
    return octree


def pyrad_rpict(*args, output: Path) -> tuple[np.ndarray, object]:
    words = [str(a) for a in args]
    status = run_command("rpict", [*words[:-1], "-o", str(output), words[-1]])
    assert status == 0
    return read_picture(output)


def radiance_rpict(radiance, tmp_path: Path, *args) -> tuple[np.ndarray, object]:
    out = tmp_path / "radiance.hdr"
    octree = Path(args[-1])
    out.write_bytes(radiance.run("rpict", *args[:-1], octree.name, cwd=octree.parent).stdout)
    return read_picture(out)


def differing_fraction(a: np.ndarray, b: np.ndarray, rel: float = 0.01) -> float:
    """Fraction of pixels where some channel differs by more than RGBE precision allows."""
    tolerance = rel * np.maximum(np.abs(a), np.abs(b)) + 1e-6
    return float((np.abs(a - b) > tolerance).any(axis=2).mean())


# ---------------------------------------------------------------------------------------------
# agreement with Radiance's rpict
@pytest.mark.oracle
@pytest.mark.parametrize("vtype", list(VIEWS))
def test_each_view_type_matches_radiance(radiance, scenes, tmp_path, vtype):
    poct, rad = scenes["glow"]
    view = VIEWS[vtype].split()
    common = [*view, "-x", "72", "-y", "64", "-pj", "0", "-ps", "1"]
    expected, eh = radiance_rpict(radiance, tmp_path, *common, radiance_octree(radiance, rad))
    got, gh = pyrad_rpict(*common, poct, output=tmp_path / "pyrad.hdr")
    assert got.shape == expected.shape
    assert gh.view == eh.view
    assert differing_fraction(got, expected) <= 0.01     # only where an object edge is
    assert expected.max() > 0.5                          # the scene is really seen


@pytest.mark.oracle
@pytest.mark.parametrize("ps", [2, 4, 7, 16])
def test_adaptive_sampling_matches_radiance(radiance, scenes, tmp_path, ps):
    """Without jitter Radiance's subdivision is deterministic: the same decisions, same picture."""
    poct, rad = scenes["glow"]
    common = [*VIEWS["v"].split(), "-x", "150", "-y", "120", "-pj", "0", "-ps", str(ps),
              "-pt", "0.05"]
    expected, _ = radiance_rpict(radiance, tmp_path, *common, radiance_octree(radiance, rad))
    got, _ = pyrad_rpict(*common, poct, output=tmp_path / "pyrad.hdr")
    assert got.shape == expected.shape
    assert differing_fraction(got, expected) <= 0.002


@pytest.mark.oracle
@pytest.mark.parametrize("size, view", [
    (("-x", "800", "-y", "800"), "-vh 60 -vv 40"),
    (("-x", "300", "-y", "100"), "-vh 60 -vv 40"),
    (("-x", "90", "-y", "90", "-pa", "0"), "-vh 60 -vv 40"),
    (("-x", "90", "-y", "90", "-pa", "2"), "-vh 60 -vv 40"),
    (("-x", "90", "-y", "90", "-pa", "0.5"), "-vtl -vh 3 -vv 3"),
])
def test_picture_size_and_header_match_radiance(radiance, scenes, tmp_path, size, view):
    poct, rad = scenes["smooth"]
    common = [*size, *view.split(), "-vd", "0", "1", "0", "-vu", "0", "0", "1", "-ps", "16",
              "-pj", "0"]
    expected, eh = radiance_rpict(radiance, tmp_path, *common, radiance_octree(radiance, rad))
    got, gh = pyrad_rpict(*common, poct, output=tmp_path / "pyrad.hdr")
    assert got.shape == expected.shape
    assert gh.view == eh.view
    assert [ln for ln in gh.lines if ln.startswith("PIXASPECT=")] == \
        [ln for ln in eh.lines if ln.startswith("PIXASPECT=")]
    assert any(ln.startswith(f"rpict {' '.join(common)} -o ") for ln in gh.lines)
    assert not any(ln.startswith("EXPOSURE") for ln in gh.lines)
    assert any(ln.startswith("SOFTWARE=") for ln in gh.lines)


def test_800_by_800_with_a_60_by_40_view_is_800_by_504(scenes, tmp_path):
    poct, _ = scenes["smooth"]
    got, _ = pyrad_rpict("-x", "800", "-y", "800", "-vh", "60", "-vv", "40", "-ps", "16",
                         poct, output=tmp_path / "p.hdr")
    assert got.shape == (504, 800, 3)
    # Radiance's normaspect: y = x * tan(20)/tan(30) + .5
    assert int(800 * math.tan(math.radians(20)) / math.tan(math.radians(30)) + 0.5) == 504


@pytest.mark.oracle
def test_defaults_list_radiance_options(radiance):
    expected = radiance.run("rpict", "-defaults").stdout.decode().splitlines()
    result = run_pyrad("rpict", "-defaults", check=True)
    got = result.stdout.decode().splitlines()
    assert [ln.split("#")[0].split()[0] for ln in got] == \
        [ln.split("#")[0].split()[0] for ln in expected]
    assert [ln.split("#")[0].strip() for ln in got] == [ln.split("#")[0].strip() for ln in expected]


# ---------------------------------------------------------------------------------------------
# adaptive sampling: invariants and a sequential transcription of Radiance's render()
def test_adaptive_agrees_with_every_pixel_within_threshold(scenes, tmp_path):
    poct, _ = scenes["smooth"]
    common = ["-vta", "-vh", "300", "-vv", "300", "-vd", "0", "1", "0", "-x", "120", "-y", "120",
              "-pj", "0"]
    full, _ = pyrad_rpict(*common, "-ps", "1", poct, output=tmp_path / "full.hdr")
    adaptive, _ = pyrad_rpict(*common, "-ps", "4", "-pt", "0.05", poct,
                              output=tmp_path / "adaptive.hdr")
    seen = full.max(axis=2) > 0
    rel = np.abs(adaptive - full) / np.maximum(full, 1e-3)
    assert seen.mean() > 0.5
    assert rel[seen].max() <= 0.05 + 0.01            # pt, plus RGBE rounding


def bigdiff(c1, c2, md):
    return any(c1[i] - c2[i] > md * c2[i] or c2[i] - c1[i] > md * c1[i] for i in range(3))


class SequentialRpict:
    """Radiance's render(), fillscanline(), fillscanbar() and fillsample(), line by line."""

    def __init__(self, truth: np.ndarray, ps: int, pt: float):
        self.truth = truth                # (vres, hres, 3), row 0 = y 0 (bottom)
        self.vres, self.hres = truth.shape[:2]
        self.ps, self.pt = ps, pt
        self.traced = set()
        self.nc = 0

    def pixvalue(self, x, y):
        self.traced.add((x, y))
        return [float(v) for v in self.truth[y, x]]

    def fillsample(self, line, off, x, y, xlen, ylen, b):
        length = xlen if xlen > 0 else ylen
        if length <= 1:
            return 0
        half = length >> 1
        if b > 0 or bigdiff(line[off], line[off + length], self.pt):
            line[off + half] = self.pixvalue(x + (xlen >> 1), y + (ylen >> 1))
            ncut = 1
        else:
            ratio = half / length
            line[off + half] = [line[off + length][i] * ratio + line[off][i] * (1.0 - ratio)
                                for i in range(3)]
            ncut = 0
        ncut += self.fillsample(line, off, x, y, xlen >> 1, ylen >> 1, int((b - 1) / 2))
        ncut += self.fillsample(line, off + half, x + (xlen >> 1), y + (ylen >> 1),
                                xlen - (xlen >> 1), ylen - (ylen >> 1), int(b / 2))
        return ncut

    def fillscanline(self, line, sd, y, xstep):
        self.nc += 1
        bl = b = xstep
        line[0] = self.pixvalue(0, y)
        i = xstep if self.nc & 1 else xstep // 2
        k = 0
        while i < self.hres - 1 + xstep:
            if i >= self.hres:
                xstep += self.hres - 1 - i
                i = self.hres - 1
            line[i] = self.pixvalue(i, y)
            if sd is not None:
                b = max(sd[k], sd[k + 1])
            if i <= xstep:
                b = self.fillsample(line, 0, 0, y, i, 0, int(b / 2))
            else:
                b = self.fillsample(line, i - xstep, i - xstep, y, xstep, 0, int(b / 2))
            if sd is not None:
                sd[k] = bl if self.nc & 1 else b
                k += 1
            bl = b
            i += xstep
        if sd is not None and self.nc & 1:
            sd[k] = bl

    def fillscanbar(self, bar, y, ysize):
        b = ysize
        for i in range(self.hres):
            vline = [None] * (ysize + 1)
            vline[0], vline[ysize] = bar[0][i], bar[ysize][i]
            b = self.fillsample(vline, 0, i, y, 0, ysize, int(b / 2))
            for j in range(1, ysize):
                bar[j][i] = vline[j]

    def render(self) -> np.ndarray:
        hstep, ystep = sample_steps(self.ps)
        sd = [hstep] * (self.hres // hstep + 2) + [0, 0] if hstep > 2 else None
        bar = [[None] * self.hres for _ in range(self.ps + 1)]
        out = {}
        ypos = self.vres - 1
        self.fillscanline(bar[0], sd, ypos, hstep)
        ypos -= ystep
        while ypos > -ystep:
            if ypos < 0:
                ystep += ypos
                ypos = 0
            bar[ystep], bar[0] = bar[0], bar[ystep]
            self.fillscanline(bar[0], sd, ypos, hstep)
            self.fillscanbar(bar, ypos, ystep)
            for i in range(ystep, 0, -1):
                out[ypos + i] = [list(p) for p in bar[i]]
            ypos -= ystep
        out[0] = [list(p) for p in bar[0]]
        return np.array([out[y] for y in range(self.vres - 1, -1, -1)])   # top row first


def random_picture(seed: int, hres: int, vres: int) -> np.ndarray:
    """Rectangles of random colours over a gentle gradient: edges and smooth parts."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:vres, 0:hres]
    picture = np.stack([0.5 + 0.3 * x / max(hres, 1), 0.4 + 0.2 * y / max(vres, 1),
                        np.full(x.shape, 0.3)], axis=-1)
    for _ in range(rng.integers(0, 6)):
        x0, x1 = sorted(rng.integers(0, hres + 1, 2))
        y0, y1 = sorted(rng.integers(0, vres + 1, 2))
        picture[y0:y1, x0:x1] = rng.uniform(0.05, 2.0, 3)
    return picture


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), hres=st.integers(1, 70), vres=st.integers(1, 50),
       ps=st.integers(2, 16), pt=st.sampled_from([0.02, 0.05, 0.3]))
def test_adaptive_sampler_makes_radiances_decisions(seed, hres, vres, ps, pt):
    truth = random_picture(seed, hres, vres)
    reference = SequentialRpict(truth, ps, pt)
    expected = reference.render()
    traced = set()

    def sample(x, y):
        traced.update(zip(x.tolist(), y.tolist()))
        return truth[y, x], np.zeros(len(x))

    blocks = list(render_rows(sample, hres, vres, ps, pt))
    got = np.concatenate([b.rgb for b in blocks])
    assert [b.rows_done for b in blocks][-1] == vres
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    assert traced == reference.traced


def test_bands_do_not_change_the_picture(monkeypatch):
    truth = random_picture(7, 64, 90)

    def sample(x, y):
        return truth[y, x], np.zeros(len(x))

    whole = np.concatenate([b.rgb for b in render_rows(sample, 64, 90, 4, 0.05)])
    import pyrad.render.picture_sampler as sampler
    monkeypatch.setattr(sampler, "BAND_PIXELS", 64 * 7)
    banded = list(render_rows(sample, 64, 90, 4, 0.05))
    assert len(banded) > 5
    np.testing.assert_array_equal(np.concatenate([b.rgb for b in banded]), whole)


# ---------------------------------------------------------------------------------------------
# distances, non-finite values
def test_distance_file_holds_first_hit_distances(scenes, tmp_path):
    poct, _ = scenes["glow"]
    zfile = tmp_path / "p.z"
    picture, _ = pyrad_rpict("-vtv", "-vp", "0", "0", "0", "-vd", "0", "1", "0", "-vh", "20",
                             "-vv", "20", "-x", "41", "-y", "41", "-pj", "0", "-ps", "1",
                             "-z", zfile, poct, output=tmp_path / "p.hdr")
    z = np.fromfile(zfile, dtype=np.float32).reshape(41, 41)
    assert z[20, 20] == pytest.approx(4.0, rel=1e-5)     # the near side of the ball, 5 - 1
    # the pixel centre one row up: direction (0, 1, tan) -> exact ray/sphere distance
    t = math.tan(math.radians(10)) * (1.0 / 41) * 2 / 1  # image-plane offset of one pixel
    d = np.array([0.0, 1.0, t]) / math.sqrt(1 + t * t)
    b = d @ np.array([0, 5, 0])
    assert z[19, 20] == pytest.approx(b - math.sqrt(b * b - 24), rel=1e-5)
    assert picture.shape == (41, 41, 3)


class _FakeContext:
    def __init__(self, values):
        self.values = values

    def trace(self, batch, slots=None):
        return self.values[:len(batch)]


def test_non_finite_values_are_clamped_and_reported_once():
    from pyrad.render.view import View
    values = np.array([[np.nan, 1, 1], [np.inf, 0, 0], [1, 2, 3]])
    messages = []
    tracer = PixelTracer(_FakeContext(values), View().prepared(), 3, 1, 0.0,
                         warn=messages.append)
    rgb, _ = tracer(np.arange(3), np.zeros(3, int))
    rgb2, _ = tracer(np.arange(3), np.zeros(3, int))
    assert np.isfinite(rgb).all() and np.isfinite(rgb2).all()
    assert rgb[2].tolist() == [1, 2, 3] and rgb[0, 0] == 0
    assert len(messages) == 1 and "not finite" in messages[0]


# ---------------------------------------------------------------------------------------------
# recovery
def _truncate(source: Path, target: Path, fraction: float) -> None:
    data = source.read_bytes()
    target.write_bytes(data[:int(len(data) * fraction)])


@pytest.mark.parametrize("ps", ["1", "4"])
def test_recovering_a_truncated_picture_gives_the_uninterrupted_one(scenes, tmp_path, ps):
    poct, _ = scenes["glow"]
    args = [*VIEWS["v"].split(), "-x", "80", "-y", "60", "-pj", "0", "-ps", ps]
    full, _ = pyrad_rpict(*args, poct, output=tmp_path / "full.hdr")
    partial = tmp_path / "partial.hdr"
    _truncate(tmp_path / "full.hdr", partial, 0.55)
    assert run_command("rpict", [*args, "-ro", str(partial), str(poct)]) == 0
    recovered, header = read_picture(partial)
    np.testing.assert_array_equal(recovered, full)
    assert not list(tmp_path.glob("rf*"))                # the renamed copy is gone


def test_recover_into_another_file_takes_the_old_view_and_removes_it(scenes, tmp_path):
    poct, _ = scenes["glow"]
    args = [*VIEWS["a"].split(), "-x", "50", "-y", "50", "-pj", "0", "-ps", "1"]
    full, full_header = pyrad_rpict(*args, poct, output=tmp_path / "full.hdr")
    partial = tmp_path / "partial.hdr"
    _truncate(tmp_path / "full.hdr", partial, 0.3)
    # a different view and size on the command line: the recover file's own win
    status = run_command("rpict", ["-vtv", "-x", "20", "-y", "20", "-pj", "0", "-ps", "1",
                                   "-r", str(partial), "-o", str(tmp_path / "out.hdr"),
                                   str(poct)])
    assert status == 0
    recovered, header = read_picture(tmp_path / "out.hdr")
    np.testing.assert_array_equal(recovered, full)
    assert header.view == full_header.view
    assert not partial.exists()


def test_interrupted_render_keeps_complete_scanlines_for_recovery(scenes, tmp_path):
    poct, _ = scenes["glow"]
    out = tmp_path / "killed.hdr"
    args = [*VIEWS["v"].split(), "-x", "1000", "-y", "1000", "-pj", "0", "-ps", "1"]
    process = subprocess.Popen([sys.executable, "-m", "pyrad", "rpict", *args, "-o", str(out),
                                str(poct)], stderr=subprocess.PIPE)
    # wait for the header and some scanlines to reach the picture, then stop it
    import time
    deadline = time.time() + 60
    while time.time() < deadline and process.poll() is None:
        if out.exists() and out.stat().st_size > 2000:
            break
        time.sleep(0.02)
    process.terminate()
    _, err = process.communicate(timeout=60)
    if process.returncode == 0:
        pytest.skip("the render finished before it could be interrupted")
    assert b"recover with -ro" in err
    assert out.exists() and not list(tmp_path.glob("*.part"))
    assert run_command("rpict", [*args, "-ro", str(out), str(poct)]) == 0
    full, _ = pyrad_rpict(*args, poct, output=tmp_path / "full.hdr")
    np.testing.assert_array_equal(read_picture(out)[0], full)


# ---------------------------------------------------------------------------------------------
# options, messages, errors
@pytest.mark.parametrize("args, message", [
    (["-pm", "0.5"], "-pm 0.5"),
    (["-pd", "0.1"], "-pd 0.1"),
    (["-S", "1"], "-S"),
    (["-P", "pfile"], "-P"),
    (["-PP", "pfile"], "-PP"),
    (["-pXYZ"], "-pXYZ"),
    (["-me", "0.1", "0.1", "0.1"], "-me"),
    (["-x", "big"], "-x"),
    (["-ps"], "-ps"),
    (["-vtq"], "-vtq"),
    (["-qq"], "-qq"),
])
def test_bad_or_unsupported_options_are_named(scenes, args, message, capsys):
    poct, _ = scenes["glow"]
    status = run_command("rpict", [*args, str(poct)])
    err = capsys.readouterr().err
    assert status != 0
    assert message in err and "Traceback" not in err


def test_output_file_is_never_overwritten(scenes, tmp_path, capsys):
    poct, _ = scenes["glow"]
    out = tmp_path / "exists.hdr"
    out.write_bytes(b"precious")
    assert run_command("rpict", ["-x", "8", "-y", "8", "-o", str(out), str(poct)]) == 1
    assert out.read_bytes() == b"precious"
    assert "exists" in capsys.readouterr().err


def test_radiance_octree_and_extra_words_are_refused(tmp_path, capsys):
    fake = tmp_path / "scene.oct"
    fake.write_bytes(b"#?RADIANCE\noconv x.rad\nFORMAT=Radiance_octree\n\n\x00\x00")
    assert run_command("rpict", ["-x", "8", "-y", "8", str(fake)]) == 1
    assert "Radiance octree" in capsys.readouterr().err
    assert run_command("rpict", [str(fake), str(fake)]) == 2
    assert not list(tmp_path.glob("*.part"))


def test_option_files_warnings_error_file_and_reports(scenes, tmp_path):
    poct, _ = scenes["glow"]
    options = tmp_path / "opts"
    options.write_text("-vta -vh 360 -vv 360 -x 30 -y 30\n-ps 1 -pj 0\n")
    errfile = tmp_path / "errors.log"
    status = run_command("rpict", [f"@{options}", "-ps", "40", "-t", "1", "-e", str(errfile),
                                   "-o", str(tmp_path / "p.hdr"), str(poct)])
    assert status == 0
    log = errfile.read_text()
    assert "*** PID" in log
    assert "pixel sampling reduced from 40 to 16" in log
    assert "rays, 100.00% after" in log
    picture, header = read_picture(tmp_path / "p.hdr")
    assert picture.shape == (30, 30, 3)
    assert "-vta" in header.view
    # -w turns the warning off
    errfile.unlink()
    run_command("rpict", [f"@{options}", "-ps", "40", "-w", "-e", str(errfile),
                          "-o", str(tmp_path / "q.hdr"), str(poct)])
    assert "reduced" not in errfile.read_text()


def test_standard_output_and_scene_from_standard_input(scenes):
    poct, _ = scenes["glow"]
    result = run_pyrad("rpict", *VIEWS["v"].split(), "-x", "16", "-y", "16", "-ps", "1",
                       input=poct.read_bytes(), check=True)
    assert result.stdout.startswith(b"#?RADIANCE")
    # tan(27.5)/tan(35) * 16 + .5 -> 12 scanlines
    assert b"\n\n-Y       12 +X       16\n" in result.stdout


def test_failed_recovery_puts_the_picture_back(scenes, tmp_path, capsys):
    poct, _ = scenes["glow"]
    args = [*VIEWS["v"].split(), "-x", "40", "-y", "30", "-pj", "0", "-ps", "1"]
    pyrad_rpict(*args, poct, output=tmp_path / "full.hdr")
    partial = tmp_path / "partial.hdr"
    data = (tmp_path / "full.hdr").read_bytes()
    broken = data[:len(data) // 2].replace(b"-vh 70", b"-vh 190")   # an impossible view
    partial.write_bytes(broken)
    assert run_command("rpict", [*args, "-ro", str(partial), str(poct)]) == 1
    assert "illegal horizontal view size" in capsys.readouterr().err
    assert partial.read_bytes() == broken
    assert not list(tmp_path.glob("rf*")) and not list(tmp_path.glob("*.part"))
