"""pyrad rtrace against Radiance's rtrace: geometry outputs, values, formats, header, picture
output, -I irradiance, flush records, streaming and bad input.

Each scene is compiled twice, by pyrad oconv for pyrad and by Radiance's oconv for Radiance,
and both programs trace the same input bytes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import run_pyrad

FHUGE = 1e10

GEOMETRY_SCENE = """\
void plastic grey 0 0 5 .5 .5 .5 0 0
void glow warm 0 0 4 1 .6 .3 0
void light sunlight 0 0 3 100 100 100
void brightfunc dim 2 dimf . 0 0
dim plastic dimmed 0 0 5 .3 .3 .3 0 0
void alias other grey
grey sphere s1 0 0 4 0 0 0 1
warm sphere s2 0 0 4 -1.2 -1.1 0.6 0.45
grey bubble b1 0 0 4 3 0 0 0.8
dimmed cone c1 0 0 8 -3 0 -1 -3 0 1 1 0.3
grey cup cu1 0 0 8 0 3 -1 0 3 1 0.2 0.9
warm cylinder cy1 0 0 7 3 3 -1 3.5 3 1 0.5
other tube t1 0 0 7 -3 3 -1 -3 3.2 1 0.6
grey ring r1 0 0 8 0 -3 0 0 0.3 1 0.3 1
dim ring r2 0 0 8 3 -3 0 1 1 1 0 0.8
grey polygon floor 0 0 12 -6 -6 -2  6 -6 -2  6 6 -2  -6 6 -2
void polygon ghost 0 0 12 -6 6 -2  -6 6 3  6 6 3  6 6 -2
dimmed polygon tri 0 0 9 1 -1 2.5  2 -1 2.5  1.5 0 3.5
sunlight source sun 0 0 4 0.3 0.2 1 10
"""

LIGHT_SCENE = """\
void glow warm 0 0 4 1 .6 .3 0
void glow hot 0 0 4 5 4 3 0
void light lamp 0 0 3 20 10 5
void light sunlight 0 0 3 100 90 80
warm sphere s1 0 0 4 0 0 0 1
hot cylinder c1 0 0 7 3 -1 -1 3 1 1 0.5
lamp polygon p1 0 0 12 -3 -3 -2  3 -3 -2  3 3 -2  -3 3 -2
void polygon ghost 0 0 12 -3 3 -2  -3 3 2  3 3 2  3 3 -2
hot ring r1 0 0 8 -3 0 0 1 0 0 0 0.7
sunlight source sun 0 0 4 0 0 1 8
"""


def compile_both(radiance, tmp_path, text, name="scene"):
    rad = tmp_path / f"{name}.rad"
    rad.write_text(text)
    theirs = tmp_path / f"{name}.oct"
    ours = tmp_path / f"{name}.pyoct"
    theirs.write_bytes(radiance.run("oconv", rad.name, cwd=tmp_path).stdout)
    run_pyrad("oconv", rad.name, cwd=tmp_path, check=True)  # compiles cleanly
    ours.write_bytes(run_pyrad("oconv", rad.name, cwd=tmp_path, check=True).stdout)
    return theirs, ours


def both(radiance, tmp_path, scenes, args, rays: bytes):
    theirs, ours = scenes
    r = radiance.run("rtrace", *args, theirs, input=rays, cwd=tmp_path).stdout
    p = run_pyrad("rtrace", *args, ours, input=rays, cwd=tmp_path, check=True).stdout
    return r, p


def random_rays(n, seed, flush_every=0):
    rng = np.random.default_rng(seed)
    start = rng.normal(size=(n, 3))
    start = 12 * start / np.linalg.norm(start, axis=1)[:, None]
    start[: n // 3] = rng.uniform(-4, 4, (n // 3, 3))
    aim = rng.uniform(-5, 5, (n, 3))
    dirs = (aim - start) * rng.uniform(0.2, 3, (n, 1))      # not unit: rtrace normalizes
    k = min(40, n // 4)
    dirs[n - k:] = [0.3, 0.2, 1] + rng.normal(0, 0.01, (k, 3))     # some toward the sun
    rays = np.hstack([start, dirs])
    if flush_every:
        rays[flush_every::flush_every, 3:] = 0.0             # flush requests
    return rays


def ascii_rays(rays) -> bytes:
    return "".join(" ".join(repr(float(x)) for x in row) + "\n" for row in rays).encode()


def parse_records(text: bytes):
    return [line.rstrip("\t").split("\t") for line in text.decode().splitlines()]


def compare_records(theirs, ours, rtol=2e-6, atol=2e-6):
    """Records agree word by word: names exactly, numbers to the printed precision.
    Returns the indices of the records that differ (grazing rays)."""
    assert len(theirs) == len(ours)
    bad = []
    for i, (a, b) in enumerate(zip(theirs, ours)):
        if len(a) != len(b):
            bad.append(i)
            continue
        for x, y in zip(a, b):
            if x == y:
                continue
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                bad.append(i)
                break
            if abs(fx - fy) > atol + rtol * abs(fx):
                bad.append(i)
                break
    return bad


@pytest.mark.oracle
def test_geometry_outputs_match_rtrace(radiance, tmp_path):
    scenes = compile_both(radiance, tmp_path, GEOMETRY_SCENE)
    rays = random_rays(3000, 1, flush_every=97)
    r, p = both(radiance, tmp_path, scenes, ["-h-", "-oodNLpmMsw~"], ascii_rays(rays))
    theirs, ours = parse_records(r), parse_records(p)
    bad = compare_records(theirs, ours)
    assert len(bad) <= 3, [(theirs[i], ours[i]) for i in bad[:3]]
    names = {rec[13] for rec in theirs}           # every kind of modifier and the misses
    assert {"grey", "warm", "dim", "dimmed", "other", "void", "sunlight", "*"} <= names
    materials = {rec[14] for rec in theirs}
    assert {"grey", "dimmed", "void", "*"} <= materials and "dim" not in materials
    surfaces = {rec[15] for rec in theirs}
    assert {"s1", "b1", "c1", "cu1", "cy1", "t1", "r1", "r2", "floor", "ghost", "tri",
            "sun"} <= surfaces
    flushes = [theirs[i] for i in range(97, 3000, 97)]
    assert all(rec[13] == "*" and float(rec[9]) == FHUGE for rec in flushes)


@pytest.mark.oracle
def test_values_and_lengths_on_light_scene_match_rtrace(radiance, tmp_path):
    """Glow and light surfaces seen directly, through a void polygon, and a distant source:
    deterministic values; effective length and perturbed normal with them."""
    scenes = compile_both(radiance, tmp_path, LIGHT_SCENE)
    rays = random_rays(1500, 2, flush_every=101)
    args = ["-h-", "-ab", "0", "-ovVlLnNmwW"]
    theirs, ours = (parse_records(x) for x in both(radiance, tmp_path, scenes, args,
                                                     ascii_rays(rays)))
    bad = compare_records(theirs, ours)
    assert len(bad) <= 2, [(theirs[i], ours[i]) for i in bad[:3]]
    values = np.array([[float(x) for x in rec[:3]] for rec in theirs])
    assert len({tuple(v) for v in values}) == 5      # every emitter was seen, and misses
    # -i leaves light sources alone and passes through the void polygon
    theirs_i, ours_i = both(radiance, tmp_path, scenes, ["-h-", "-i", "-ov"], ascii_rays(rays))
    assert not compare_records(parse_records(theirs_i), parse_records(ours_i))


@pytest.mark.oracle
def test_limit_distance_matches_rtrace(radiance, tmp_path):
    """-ld: the direction's length limits the ray; clipped rays print the limit point."""
    scenes = compile_both(radiance, tmp_path, LIGHT_SCENE)
    rays = random_rays(600, 3)
    rays = rays[np.abs(rays[:, :3]).max(axis=1) < 5]          # start near the emitters
    theirs, ours = (parse_records(x) for x in both(radiance, tmp_path, scenes,
                                                     ["-h-", "-ld", "-oLpNml"],
                                                     ascii_rays(rays)))
    assert not compare_records(theirs, ours)
    assert sum(rec[7] == "*" for rec in theirs) > 20           # some were clipped


@pytest.mark.oracle
def test_limited_ray_value_misses_distant_source(radiance, tmp_path):
    scenes = compile_both(radiance, tmp_path, LIGHT_SCENE)
    theirs, ours = both(radiance, tmp_path, scenes, ["-h-", "-ld", "-ov"],
                        b"0 0 5 0 0 2\n")
    assert theirs == ours


@pytest.mark.oracle
def test_binary_formats_round_trip(radiance, tmp_path):
    """-fd and -ff input, -fa -ff -fd -fc output. Bytes are equal for origins, glow values
    and RGBE colours; directions to an ulp (Radiance's build fuses the multiply-adds of
    normalize(), which numpy cannot reproduce bit for bit)."""
    scenes = compile_both(radiance, tmp_path, LIGHT_SCENE)
    rays = random_rays(800, 4, flush_every=50)
    inputs = {"d": rays.astype("=f8").tobytes(), "f": rays.astype("=f4").tobytes()}
    for fmt, data in inputs.items():
        r, p = both(radiance, tmp_path, scenes, ["-h-", f"-f{fmt}a", "-oodv"], data)
        assert not compare_records(parse_records(r), parse_records(p))
        for out, dtype, ulp in (("d", np.float64, 4e-16), ("f", np.float32, 1.2e-7)):
            r, p = both(radiance, tmp_path, scenes, ["-h-", f"-f{fmt}{out}", "-oov"], data)
            assert r == p, (fmt, out)
            r, p = both(radiance, tmp_path, scenes, ["-h-", f"-f{fmt}{out}", "-od"], data)
            a, b = (np.frombuffer(x, dtype).reshape(-1, 3) for x in (r, p))
            assert a.shape == (len(rays), 3) and np.allclose(a, b, rtol=ulp, atol=ulp)
        r, p = both(radiance, tmp_path, scenes, ["-h-", f"-f{fmt}c", "-ov"], data)
        assert r == p and len(r) == 4 * len(rays)
    # names stay text inside binary records
    r, p = both(radiance, tmp_path, scenes, ["-h-", "-fdd", "-oLms"], inputs["d"])
    theirs, ours = _binary_named_records(r), _binary_named_records(p)
    assert len(theirs) == len(ours) == len(rays)
    assert [t[1:] for t in theirs] == [o[1:] for o in ours]
    assert np.allclose([t[0] for t in theirs], [o[0] for o in ours], rtol=1e-9)


def _binary_named_records(data: bytes):
    """(L, modifier, surface) from -fdd -oLms records: a double, then two tab-ended names."""
    records, pos = [], 0
    while pos < len(data):
        value = np.frombuffer(data[pos:pos + 8], np.float64)[0]
        first = data.index(b"\t", pos + 8)
        second = data.index(b"\t", first + 1)
        records.append((value, data[pos + 8:first], data[first + 1:second]))
        pos = second + 1
    return records


@pytest.mark.oracle
def test_header_text_matches_rtrace(radiance, tmp_path):
    scenes = compile_both(radiance, tmp_path, LIGHT_SCENE)
    rays = ascii_rays(random_rays(5, 5))
    for args in (["-ov"], ["-fad", "-oodLm"], ["-fac", "-ov"], ["-faf", "-oo"]):
        r, p = both(radiance, tmp_path, scenes, args, rays)
        head_r, _, body_r = r.partition(b"\n\n")
        head_p, _, body_p = p.partition(b"\n\n")
        keep = lambda head: [ln for ln in head.decode().splitlines()
                             if not ln.startswith(("CAPDATE=", "GMT=", "SOFTWARE="))]
        assert keep(head_r) == keep(head_p), args
        assert any(ln.startswith("SOFTWARE= pyrad") for ln in head_p.decode().splitlines())
    r, p = both(radiance, tmp_path, scenes, ["-h-", "-ov"], rays)
    assert not p.startswith(b"#?") and len(p.splitlines()) == 5


@pytest.mark.oracle
def test_picture_output_with_x_y(radiance, tmp_path):
    """-x -y write a resolution line (with -ffc a picture); -y stops after x*y records."""
    from pyrad import read_picture
    scenes = compile_both(radiance, tmp_path, LIGHT_SCENE)
    x, y = 12, 8
    u, v = np.meshgrid((np.arange(x) + 0.5) / x * 6 - 3, 3 - (np.arange(y) + 0.5) / y * 6)
    rays = np.column_stack([u.ravel(), v.ravel(), np.full(x * y, 6.0),
                            np.zeros(x * y), np.zeros(x * y), -np.ones(x * y)])
    extra = np.vstack([rays, rays[:7]])                           # beyond x*y: not traced
    r, p = both(radiance, tmp_path, scenes, ["-ffc", "-x", x, "-y", y, "-ov"],
                extra.astype("=f4").tobytes())
    assert r.split(b"\n\n", 1)[1] == p.split(b"\n\n", 1)[1]       # resolution line + pixels
    picture = tmp_path / "p.hdr"
    picture.write_bytes(p)
    rgb, _ = read_picture(picture)
    assert rgb.shape == (y, x, 3) and rgb.max() > 0
    r, p = both(radiance, tmp_path, scenes, ["-h-", "-x", x, "-y", 2, "-ov"], ascii_rays(rays))
    assert r == p and p.startswith(b"-Y        2 +X       12\n")
    assert len(p.splitlines()) == 1 + 2 * x
    short = run_pyrad("rtrace", "-h-", "-x", x, "-y", y, "-ov", scenes[1],
                      input=ascii_rays(rays[:5]), cwd=tmp_path)
    assert short.returncode == 0 and b"unexpected EOF" in short.stderr


SUN_ONLY = """\
void light sunlight 0 0 3 1000 800 600
sunlight source sun 0 0 4 0.2 -0.3 1 0.5
void glow black 0 0 4 0 0 0 0
black sphere blocker 0 0 4 2 -3 10 1.5
"""


@pytest.mark.oracle
def test_immediate_irradiance_matches_rtrace(radiance, tmp_path):
    """-I under a distant source: points on a plane with tilted normals, some shadowed."""
    scenes = compile_both(radiance, tmp_path, SUN_ONLY)
    rng = np.random.default_rng(6)
    n = 400
    points = np.column_stack([rng.uniform(-2, 4, (n, 2)), np.zeros(n)])
    normals = np.column_stack([rng.uniform(-0.8, 0.8, (n, 2)), np.ones(n)])
    normals[::10] *= -1                                              # facing away
    rays = np.hstack([points, normals])
    args = ["-h-", "-I", "-ab", "0", "-dj", "0", "-ds", "0", "-ovodpLN"]
    theirs, ours = (parse_records(x) for x in both(radiance, tmp_path, scenes, args,
                                                     ascii_rays(rays)))
    assert not compare_records(theirs, ours, rtol=1e-5)
    value = np.array([[float(x) for x in rec[:3]] for rec in theirs])
    assert (value[::10] == 0).all() and (value > 0).any(axis=1).sum() > n / 2
    sun = np.array([0.2, -0.3, 1]) / np.linalg.norm([0.2, -0.3, 1])
    unit = normals / np.linalg.norm(normals, axis=1)[:, None]
    omega = 2 * np.pi * (1 - np.cos(np.radians(0.25)))
    lit = value[:, 0] > 0
    expected = 1000 * omega * (unit @ sun)
    assert np.allclose(value[lit, 0], expected[lit], rtol=1e-5)   # analytic, too


def test_bad_input_is_one_clear_error(tmp_path):
    scene = tmp_path / "s.rad"
    scene.write_text(LIGHT_SCENE)
    octree = tmp_path / "s.oct"
    octree.write_bytes(run_pyrad("oconv", scene, check=True).stdout)
    cases = [   # (options, input, message, what the rays before the bad one produced)
        (["-h-"], b"0 0 5 0 0 -1\n0 0 5 0 0\n", b"input ends inside ray 2", 1),
        (["-h-"], b"0 0 5 0 0 -1\n0 0 x 0 0 -1\n", b"ray 2: 'x' is not a number", 1),
        (["-h-"], b"0 0 5 0 0 nan\n", b"ray 1: 'nan' is not a number", 0),
        (["-h-", "-fdd"], np.zeros(9).tobytes(), b"input ends inside ray 2", 24),
    ]
    for args, data, message, produced in cases:
        result = run_pyrad("rtrace", *args, octree, input=data)
        assert result.returncode == 1, result.stderr
        assert message in result.stderr and b"Traceback" not in result.stderr, result.stderr
        size = len(result.stdout) if "-fdd" in args else len(result.stdout.splitlines())
        assert size == produced, result.stdout
    usage = [(["-oq"], b"unrecognized output option 'q'"), (["-ovt"], b"'t'"),
             (["-or"], b"'r'"), (["-o"], b"empty output"), (["-fx"], b"bad format"),
             (["-fac", "-ovL"], b"only with -ov"), (["-I", "-oN"], b"require some value"),
             (["-n", "0"], b"number of processes"), (["-te", "m"], b"-te"),
             (["-pXYZ"], b"-pXYZ: only RGB")]
    for args, message in usage:
        result = run_pyrad("rtrace", *args, octree, input=b"")
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
    assert b"missing octree" in run_pyrad("rtrace", "-ov", input=b"").stderr


def test_error_file_and_defaults(tmp_path):
    scene = tmp_path / "s.rad"
    scene.write_text(LIGHT_SCENE)
    octree = tmp_path / "s.oct"
    octree.write_bytes(run_pyrad("oconv", scene, check=True).stdout)
    errors = tmp_path / "errors.txt"
    result = run_pyrad("rtrace", "-e", errors, "-h-", octree, input=b"1 2 x 4 5 6\n")
    assert result.returncode == 1 and result.stderr == b""
    logged = errors.read_text()
    assert logged.startswith("**************\n*** PID") and "'x' is not a number" in logged
    options = tmp_path / "opts"
    options.write_text("-ab 2 -ld+ -x 7\n")
    text = run_pyrad("rtrace", f"@{options}", "-defaults", check=True).stdout.decode()
    assert "-ab 2 " in text and "-ld+" in text and "-x 7 " in text and "-dt 0.030000" in text


@pytest.mark.oracle
def test_defaults_match_rtrace_render_defaults(radiance):
    theirs = radiance.run("rtrace", "-defaults").stdout.decode().splitlines()
    ours = run_pyrad("rtrace", "-defaults", check=True).stdout.decode().splitlines()
    shared = [ln for ln in ours if ln.split()[0] in
              {"-dt", "-dc", "-dj", "-ds", "-dr", "-dp", "-ss", "-st", "-ab", "-aa", "-ar",
               "-ad", "-as", "-lr", "-lw", "-u+", "-i-", "-bv+", "-ld-", "-h+", "-faa"}]
    assert len(shared) == 21 and all(ln in theirs for ln in shared), shared


def test_interactive_answers_each_flush_without_waiting(tmp_path):
    """A program that writes a ray and a flush request gets the answer before writing more."""
    scene = tmp_path / "s.rad"
    scene.write_text(LIGHT_SCENE)
    octree = tmp_path / "s.oct"
    octree.write_bytes(run_pyrad("oconv", scene, check=True).stdout)
    proc = subprocess.Popen([sys.executable, "-m", "pyrad", "rtrace", "-h-", "-x", "1", "-ov",
                             str(octree)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        answers = []
        for x in (0, 2):
            proc.stdin.write(f"{x} {x} 5 0 0 -1\n0 0 0 0 0 0\n".encode())
            proc.stdin.flush()
            answers.append(proc.stdout.readline())
            answers.append(proc.stdout.readline())
        proc.stdin.close()
        assert proc.wait(timeout=60) == 0
    finally:
        proc.kill()
    assert answers[0].split() == [b"1.000000e+00", b"6.000000e-01", b"3.000000e-01"]
    assert answers[1].split() == [b"0.000000e+00"] * 3                # the bogus record
    assert answers[2].split() == [b"2.000000e+01", b"1.000000e+01", b"5.000000e+00"]


def test_large_input_streams_in_batches(tmp_path, monkeypatch):
    """In process: many batches, each traced and written before the next is read."""
    import io
    import os
    from pyrad.commands import rtrace
    from pyrad.scene.compile import compile_scene
    from pyrad.scene.reader import read_scene_text
    monkeypatch.setattr(rtrace, "READ_TARGET", 48 * 1000)
    scene = compile_scene(read_scene_text(LIGHT_SCENE, "light.rad"))
    opts = rtrace.parse_options(["-h-", "-fdd", "-ovL", "light.oct"])
    ctx = rtrace.make_context(opts, scene)
    rays = random_rays(20000, 8).astype("=f8")
    path = tmp_path / "rays.bin"
    path.write_bytes(rays.tobytes())
    writes = []

    class Sink(io.BytesIO):
        def write(self, data):
            writes.append(len(data))
            return super().write(data)

    sink = Sink()
    with open(path, "rb") as source:
        rtrace.run(ctx, opts, source, sink)
    assert len(writes) >= 20 and max(writes) <= 1000 * 32
    result = np.frombuffer(sink.getvalue(), np.float64).reshape(-1, 4)
    assert len(result) == 20000 and np.isfinite(result).all()
    del os


PLASTIC_SCENE = """\
void plastic pl 0 0 5 .5 .4 .3 0 0
pl sphere ps 0 0 4 0 0 0 1
pl polygon floor 0 0 12 -5 -5 -3  5 -5 -3  5 5 -3  -5 5 -3
void light sunlight 0 0 3 10 10 10
sunlight source sun 0 0 4 0.3 0.2 1 5
"""


@pytest.mark.oracle
def test_plastic_back_side_normal_and_irradiance_hack(radiance, tmp_path):
    """-on shows plastic's flip for back-side hits (-oN does not); -i sees white Lambertian."""
    scenes = compile_both(radiance, tmp_path, PLASTIC_SCENE)
    rays = random_rays(300, 9)
    rays[:60, :3] = np.random.default_rng(1).uniform(-0.5, 0.5, (60, 3))   # inside the ball
    data = ascii_rays(rays)
    results = {}
    for args in (["-h-", "-ab", "0", "-onNlv"], ["-h-", "-ab", "0", "-i", "-ovn"]):
        theirs, ours = (parse_records(x) for x in both(radiance, tmp_path, scenes, args, data))
        assert len(compare_records(theirs, ours, rtol=1e-5)) <= 1, args
        results[args[-1]] = np.array([[float(x) for x in rec] for rec in theirs])
    inside = results["-onNlv"][:60]
    assert np.allclose(inside[:, :3], -inside[:, 3:6])        # n flipped, N not
    assert (results["-ovn"][:, :3] > 0).any()                  # -i lit something
