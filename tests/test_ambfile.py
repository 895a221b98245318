"""Ambient files (-af): Radiance 6's format both ways (lookamb as the oracle), reuse by a
second render, two processes sharing a file, refusal of a foreign file, damaged tails."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from conftest import run_pyrad
from picture_compare import compare_pictures, radiance_oconv, radiance_rpict
from pyrad.errors import PyradError
from pyrad.render.ambient.ambfile import (RECORD_SIZE, AmbientFile, decode_dirs,
                                          decode_records, encode_dirs, encode_records,
                                          get_floats, parse_header, put_floats,
                                          scene_fingerprint)
from pyrad.render.ambient.records import AmbientRecords
from pyrad.render.params import RenderParams
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

SCENE = """
void light solar 0 0 3 2e5 2e5 2e5
solar source sun 0 0 4 0.4 0.5 0.77 0.5
void glow skyglow 0 0 4 0.6 0.7 0.9 0
skyglow source sky 0 0 4 0 0 1 180
void plastic ground 0 0 5 .4 .4 .4 0 0
void plastic red 0 0 5 .6 .25 .2 0 0
ground polygon floor 0 0 12 -6 -6 0 6 -6 0 6 6 0 -6 6 0
red polygon wall 0 0 12 -2 1 0 2 1 0 2 1 2 -2 1 2
red sphere ball 0 0 4 0.5 -1 0.6 0.6
"""
VIEW = ["-vp", "0", "-7", "3", "-vd", "0", "1", "-0.35", "-vh", "40", "-vv", "40",
        "-ps", "1", "-pj", "0", "-ab", "1"]
MAGIC_BYTES = (561).to_bytes(2, "big")


def random_records(n: int, seed: int = 3) -> AmbientRecords:
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    u = np.cross(normal, rng.normal(size=(n, 3)))
    u /= np.linalg.norm(u, axis=1)[:, None]
    radius = np.sort(rng.uniform(0.01, 3.0, (n, 2)), axis=1)
    return AmbientRecords(position=rng.uniform(-100, 100, (n, 3)), normal=normal, udir=u,
                          level=rng.integers(0, 4, n), weight=rng.uniform(0.01, 1.0, n),
                          radius=radius, gpos=rng.normal(0, 2, (n, 2)),
                          gdir=rng.normal(0, 2, (n, 2)),
                          corral=rng.integers(0, 2**32, n, dtype=np.uint64),
                          value=rng.lognormal(-2, 2, (n, 3)))


def scene_of(text: str = SCENE):
    return compile_scene(read_scene_text(text, "t.rad"))


def params(**kw) -> RenderParams:
    p = RenderParams.for_rpict()
    p.ambient_bounces = 1
    for name, value in kw.items():
        setattr(p, name, value)
    return p


def record_count(path: Path) -> int:
    data = path.read_bytes()
    header = parse_header(data, str(path))
    assert (len(data) - header.size) % RECORD_SIZE == 0, "file not whole records"
    return (len(data) - header.size) // RECORD_SIZE


def lookamb_rows(radiance, path: Path) -> np.ndarray:
    out = radiance.run("lookamb", "-h", "-d", path).stdout.decode()
    return np.array([[float(w) for w in line.split()] for line in out.splitlines()])


def as_lookamb_columns(r: AmbientRecords) -> np.ndarray:
    return np.column_stack([r.position, r.normal, r.udir, r.level, r.weight, r.radius,
                            r.value, r.gpos, r.gdir, r.corral])


# ----- the codecs -------------------------------------------------------------------------------

def test_round_trip_within_the_formats_precision():
    rec = random_records(500)
    data = encode_records(rec)
    assert len(data) == 500 * RECORD_SIZE
    back, good = decode_records(data)
    assert good == 500
    assert np.array_equal(back.level, rec.level) and np.array_equal(back.corral, rec.corral)
    for name in ("position", "weight", "radius", "gpos", "gdir"):      # float32 + putflt
        a, b = getattr(rec, name), getattr(back, name)
        assert np.allclose(b, a, rtol=1.2e-7, atol=0), name
    for name in ("normal", "udir"):                                     # encodedir's grid
        cos = np.einsum("ij,ij->i", getattr(rec, name), getattr(back, name))
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.0058
    peak = rec.value.max(axis=1, keepdims=True)                         # RGBE mantissas
    assert np.all(np.abs(back.value - rec.value) <= peak / 128)
    assert encode_records(back) == data                                  # decoding is exact


def test_putflt_special_cases():
    values = np.array([0.0, 1.0, -1.0, 0.5, 3e38, 1e-300, -2.5e-7, 1e200])
    back = get_floats(put_floats(values))
    assert back[0] == 0.0 and back[5] == 0.0                     # underflow is zero
    assert np.allclose(back[[1, 2, 3, 6]], values[[1, 2, 3, 6]], rtol=1e-9)
    assert np.allclose(back[[4, 7]], 2.0**127, rtol=1e-9)          # 2^127 and up saturate
    assert encode_dirs(np.zeros((1, 3)))[0] == 0
    assert np.allclose(decode_dirs(encode_dirs(np.eye(3))), np.eye(3), atol=1e-4)


@pytest.mark.oracle
def test_lookamb_writes_the_same_bytes_and_reads_pyrads_file(radiance, tmp_path):
    """Radiance's lookamb -r turns lookamb -d text into binary records: pyrad's encoder must
    give the very same bytes; and lookamb must read pyrad's file back to the same values."""
    rec = random_records(300, seed=11)
    lines = []
    for row in as_lookamb_columns(rec):
        w = [f"{x:.6f}" for x in row[:9]] + [str(int(row[9])), f"{row[10]:.6f}",
                                             f"{row[11]:.6f}", f"{row[12]:.6f}"]
        w += [f"{x:e}" for x in row[13:16]] + [f"{x:.6f}" for x in row[16:20]]
        lines.append("\t".join(w + [str(int(row[20]))]))
    text = "\n".join(lines) + "\n"
    binary = radiance.run("lookamb", "-r", "-h", "-d", input=text.encode()).stdout
    header = parse_header(binary, "lookamb output")
    theirs = binary[header.size:]
    # the same text values, as lookamb read them (floats, normals normalized)
    table = np.array([[float(x) for x in line.split()] for line in lines])
    mine = AmbientRecords(position=table[:, 0:3],
                          normal=table[:, 3:6] / np.linalg.norm(table[:, 3:6], axis=1)[:, None],
                          udir=table[:, 6:9] / np.linalg.norm(table[:, 6:9], axis=1)[:, None],
                          level=table[:, 9], weight=table[:, 10], radius=table[:, 11:13],
                          value=table[:, 13:16], gpos=table[:, 16:18], gdir=table[:, 18:20],
                          corral=table[:, 20])
    assert encode_records(mine) == theirs

    path = tmp_path / "pyrad.amb"
    with AmbientFile.open(str(path), scene_of(), params()) as af:
        af.save(rec)
    rows = lookamb_rows(radiance, path)
    back, _ = decode_records(path.read_bytes()[parse_header(path.read_bytes(), "x").size:])
    assert rows.shape == (300, 21)
    assert np.allclose(rows, as_lookamb_columns(back), rtol=1e-5, atol=1.5e-6)
    info = radiance.run("lookamb", path).stdout.decode()
    assert "PYRAD_SCENE= sha256:" in info and "-ab 1 -aa 0.2" in info


@pytest.mark.oracle
def test_pyrad_reads_and_extends_a_file_radiance_rpict_wrote(radiance, tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    octree = radiance_oconv(radiance, tmp_path, "s.rad")
    radiance_rpict(radiance, octree, VIEW + ["-x", "24", "-y", "24", "-af", "r.amb"],
                   tmp_path / "r.hdr")
    path = tmp_path / "r.amb"
    rows = lookamb_rows(radiance, path)
    af = AmbientFile.open(str(path), scene_of(), params())
    loaded = af.take_loaded()
    af.close()
    assert len(loaded) == len(rows) > 20
    assert np.allclose(as_lookamb_columns(loaded), rows, rtol=1e-5, atol=1.5e-6)
    # pyrad rpict appends to it (warning: no scene fingerprint) and Radiance still reads it
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    result = run_pyrad("rpict", *VIEW, "-x", "32", "-y", "32", "-af", "r.amb", "p.oct",
                       cwd=tmp_path, check=True)
    assert b"no pyrad scene fingerprint" in result.stderr
    assert len(lookamb_rows(radiance, path)) == record_count(path) > len(rows)


# ----- reuse by a second render -----------------------------------------------------------------

@pytest.mark.oracle
def test_second_render_reuses_the_records(radiance, tmp_path):
    """A larger second render computes at most 10% new records, and is no farther from a
    converged Radiance picture (-aa 0 -ad 1024) than the first render."""
    (tmp_path / "s.rad").write_text(SCENE)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    octree = radiance_oconv(radiance, tmp_path, "s.rad")
    errors, counts = [], []
    for size in ("96", "128"):
        out = tmp_path / f"p{size}.hdr"
        out.write_bytes(run_pyrad("rpict", *VIEW, "-x", size, "-y", size, "-af", "s.amb",
                                  "p.oct", cwd=tmp_path, check=True).stdout)
        counts.append(record_count(tmp_path / "s.amb"))
        ref = radiance_rpict(radiance, octree, VIEW + ["-x", size, "-y", size, "-aa", "0",
                                                       "-ad", "1024", "-as", "0"],
                             tmp_path / f"r{size}.hdr")
        errors.append(compare_pictures(radiance, ref, out, work_dir=tmp_path))
    first, total = counts
    assert first > 100
    assert total - first <= 0.1 * first, counts
    # 5% allowance: the two pictures differ in resolution, so in edge pixels
    assert errors[1].rms <= errors[0].rms * 1.05 and errors[1].rms < 0.03, errors


# ----- sharing -----------------------------------------------------------------------------------

def test_two_handles_see_each_others_records(tmp_path):
    path = str(tmp_path / "shared.amb")
    scene, p = scene_of(), params()
    a = AmbientFile.open(path, scene, p)
    b = AmbientFile.open(path, scene, p)
    r1, r2 = random_records(40, seed=1), random_records(25, seed=2)
    assert len(a.save(r1)) == 0
    got = b.save(r2)                                   # b first takes in a's records
    assert len(got) == 40 and np.allclose(got.position, r1.position, rtol=1.2e-7)
    assert len(a.sync()) == 25 and len(b.sync()) == 0
    a.close(), b.close()
    assert record_count(Path(path)) == 65


CONCURRENT = textwrap.dedent("""
    import json, sys
    import numpy as np
    from pyrad.scene.compile import compile_scene
    from pyrad.scene.reader import read_scene_text
    from pyrad.render.integrator import RenderContext
    from pyrad.render.params import RenderParams
    from pyrad.render.rays import RayBatch
    from pyrad.render.ambient.ambfile import open_for_render
    text, path, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
    p = RenderParams.for_rpict()
    p.ambient_bounces, p.ambient_file, p.seed = 1, path, seed
    ctx = RenderContext(compile_scene(read_scene_text(text, "t.rad")), p)
    af = open_for_render(ctx, "test")
    rng = np.random.default_rng(seed)
    for _ in range(6):
        origin = np.column_stack([rng.uniform(-5, 5, 300), rng.uniform(-5, -2, 300),
                                  np.full(300, 2.0)])
        direction = np.tile([0.0, 0.3, -1.0], (300, 1)) / np.sqrt(1.09)
        assert np.isfinite(ctx.trace(RayBatch.primary(origin, direction))).all()
    print(json.dumps({"written": af.records_written, "read": af.records_read}))
""")


def test_two_processes_share_one_file(tmp_path):
    path = tmp_path / "shared.amb"
    procs = [subprocess.Popen([sys.executable, "-c", CONCURRENT, SCENE, str(path), str(seed)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for seed in (1, 2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for (out, err), p in zip(outs, procs):
        assert p.returncode == 0, err.decode()
        assert b"corrupted" not in err
    stats = [json.loads(out) for out, _ in outs]
    assert all(s["written"] > 0 for s in stats)
    # whichever ran second took in (at start-up or at a sync) records the other made
    assert sum(s["read"] for s in stats) > 0
    assert record_count(path) == sum(s["written"] for s in stats)
    data = path.read_bytes()
    records, good = decode_records(data[parse_header(data, str(path)).size:])
    assert good == record_count(path)


# ----- refusal ------------------------------------------------------------------------------------

def test_refuses_other_options_and_other_scene(tmp_path, capsys):
    path = str(tmp_path / "a.amb")
    scene = scene_of()
    AmbientFile.open(path, scene, params()).close()
    with pytest.raises(PyradError, match=r'"[^"]*a\.amb" was made with other ambient options: '
                                         r'-ab 1 in the file, 2 now'):
        AmbientFile.open(path, scene, params(ambient_bounces=2))
    with pytest.raises(PyradError, match=r"-aa 0.2 in the file, 0.1 now; "
                                         r"-ad 512 in the file, 256 now"):
        AmbientFile.open(path, scene, params(ambient_accuracy=0.1, ambient_divisions=256))
    with pytest.raises(PyradError, match=r"-ae/-ai"):
        AmbientFile.open(path, scene, params(ambient_include=False, ambient_list=["red"]))
    with AmbientFile.open(path, scene, params(direct_relays=3, max_depth=4)):
        pass                                        # settings outside the ambient ones warn
    assert "-dr 1 in the file, 3 now; -lr 7 in the file, 4 now" in capsys.readouterr().err
    other = scene_of(SCENE.replace("0.5 -1 0.6 0.6", "0.5 -1 0.6 0.7"))
    assert scene_fingerprint(other) != scene_fingerprint(scene)
    assert scene_fingerprint(scene_of()) == scene_fingerprint(scene)
    with pytest.raises(PyradError, match=r'a\.amb" was made for another scene'):
        AmbientFile.open(path, other, params())
    bad = tmp_path / "bad.amb"
    bad.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + MAGIC_BYTES)
    with pytest.raises(PyradError, match=r'bad\.amb": format "32-bit_rle_rgbe"'):
        AmbientFile.open(str(bad), scene, params())
    bad.write_bytes(b"\x00\x01garbage")
    with pytest.raises(PyradError, match="not a Radiance ambient file"):
        AmbientFile.open(str(bad), scene, params())


def test_rpict_refuses_a_foreign_file_before_rendering(tmp_path):
    (tmp_path / "s.rad").write_text(SCENE)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    AmbientFile.open(str(tmp_path / "a.amb"), scene_of(), params(ambient_bounces=2)).close()
    before = (tmp_path / "a.amb").read_bytes()
    result = run_pyrad("rpict", *VIEW, "-x", "8", "-y", "8", "-af", "a.amb", "-o", "out.hdr",
                       "p.oct", cwd=tmp_path)
    assert result.returncode == 1
    assert b'error: ambient file "a.amb" was made with other ambient options: -ab 2 in the ' \
           b'file, 1 now' in result.stderr
    assert b"Traceback" not in result.stderr
    assert not (tmp_path / "out.hdr").exists()
    assert (tmp_path / "a.amb").read_bytes() == before


# ----- damage ------------------------------------------------------------------------------------

def test_truncated_and_corrupted_tails_are_cut_with_a_warning(tmp_path, capsys):
    path = tmp_path / "t.amb"
    scene, p = scene_of(), params()
    rec = random_records(30)
    with AmbientFile.open(str(path), scene, p) as af:
        af.save(rec)
    full = path.read_bytes()
    path.write_bytes(full[:-20])                       # a writer killed mid-record
    with AmbientFile.open(str(path), scene, p) as af:
        loaded = af.take_loaded()
        assert len(loaded) == 29
        assert np.allclose(loaded.position, rec.position[:29], rtol=1.2e-7)
        af.save(random_records(5, seed=9))             # appends after the good part
    err = capsys.readouterr().err
    assert 't.amb" corrupted near character' in err and "partial" in err
    assert record_count(path) == 34
    # a record that fails Radiance's checks (weight 0) ends the readable part
    data = bytearray(path.read_bytes())
    start = len(data) - 3 * RECORD_SIZE
    data[start + 1:start + 6] = bytes(5)
    path.write_bytes(bytes(data))
    with AmbientFile.open(str(path), scene, p) as af:
        assert len(af.take_loaded()) == 31
    assert "ignoring its last 201 bytes (3 values)" in capsys.readouterr().err
    assert record_count(path) == 31


def test_zero_accuracy_opens_no_file(tmp_path, capsys):
    from pyrad.render.ambient.ambfile import open_for_render

    class Ctx:
        params = params(ambient_accuracy=0.0, ambient_file=str(tmp_path / "z.amb"))
        scene = scene_of()
    assert open_for_render(Ctx()) is None
    assert "zero ambient accuracy" in capsys.readouterr().err
    assert not (tmp_path / "z.amb").exists()
