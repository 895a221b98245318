"""probeseq and its sequence files (pyrad.patterns.probeseq, pyrad.probes): the probes each
method picks, against hand-computed path points; a sequence of one probe repeated is exactly
colorpict; every mistake in a sequence file is one error naming the file and line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pyrad.errors import SceneError
from pyrad.image import read_picture, write_picture
from pyrad.probes.path import ProbePath, reprojection_shift
from pyrad.probes.sequence import read_sequence
from pyrad.render.integrator import RenderContext
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

ENVIRONMENT = """
void {kind} env
7 red green blue {picture} angmap.cal u v
0
{reals}
env glow env_glow 0 0 4 1 1 1 0
env_glow source sky 0 0 4 0 1 0 360
"""


def constant_probe(path, colour, size=8):
    write_picture(path, np.broadcast_to(np.asarray(colour, np.float32), (size, size, 3)))


def smooth_probe(path, seed, size=32):
    rng = np.random.default_rng(seed)
    low = rng.random((4, 4, 3)).astype(np.float32) + 0.2
    write_picture(path, np.kron(low, np.ones((size // 4, size // 4, 1), np.float32)))


def write_sequence(directory, lines, name="path.seq"):
    (directory / name).write_text("\n".join(lines) + "\n")
    return directory / name


def environment_values(directory, kind, picture, reals, origin, direction):
    text = ENVIRONMENT.format(kind=kind, picture=picture, reals=reals)
    scene = compile_scene(read_scene_text(text, str(directory / "env.rad")))
    ctx = RenderContext(scene, RenderParams.for_rtrace())
    direction = np.array(direction, np.float64)
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    return ctx.trace(RayBatch.primary(np.asarray(origin, np.float64), direction),
                     slots=len(origin))


A, B = (1.0, 0.5, 0.25), (0.25, 0.5, 1.0)


@pytest.fixture
def two_probes(tmp_path, monkeypatch):
    """Probe A at x = 0, probe B at x = 10."""
    monkeypatch.chdir(tmp_path)
    constant_probe(tmp_path / "a.hdr", A)
    constant_probe(tmp_path / "b.hdr", B)
    write_sequence(tmp_path, ["# two probes", "0 0 0 a.hdr", "10 0 0 b.hdr"])
    return tmp_path


@pytest.mark.parametrize("method, origin, direction, weight_of_b", [
    (0, (2, 0, 0), (0, 1, 0), 0.2),          # nearest: the path point at x = 2
    (0, (2, 5, 0), (1, -1, 0), 0.2),         # nearest ignores the direction
    (1, (2, 5, 0), (1, -1, 0), 0.7),         # projection: the line crosses the path at x = 7
    (1, (2, 5, 0), (-1, -1, 0), 0.0),        # crossing at x = -3: clamped to probe A
    (0, (14, 3, 0), (0, 0, 1), 1.0),         # beyond the end: probe B
    (1, (2, 3, 1), (1, 0, 0), 0.2),          # parallel to the path: nearest for it
])
def test_each_method_picks_the_path_point(two_probes, method, origin, direction, weight_of_b):
    value = environment_values(two_probes, "probeseq", "path.seq", f"1 {method}", [origin],
                               [direction])[0]
    a, b = (read_picture(two_probes / name)[0][0, 0].astype(np.float64)
            for name in ("a.hdr", "b.hdr"))
    assert value == pytest.approx((1 - weight_of_b) * a + weight_of_b * b, rel=1e-9)


def test_a_repeated_probe_is_exactly_colorpict(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    smooth_probe(tmp_path / "probe.hdr", seed=5)
    write_sequence(tmp_path, ["0 0 0 probe.hdr", "1 0 0 probe.hdr", "1 2 0 probe.hdr"])
    rng = np.random.default_rng(8)
    origin = rng.uniform(-3, 3, (400, 3))
    direction = rng.normal(size=(400, 3))
    expected = environment_values(tmp_path, "colorpict", "probe.hdr", "0", origin, direction)
    for method in (0, 1):
        got = environment_values(tmp_path, "probeseq", "path.seq", f"1 {method}", origin,
                                 direction)
        assert np.array_equal(got, expected)


def test_projection_matches_a_brute_force_search_on_a_bent_path():
    rng = np.random.default_rng(11)
    vertices = np.cumsum(rng.uniform(0.2, 2.0, (9, 1)) * _unit(rng.normal(size=(9, 3))), axis=0)
    path = ProbePath.through(vertices)
    origin = rng.uniform(-4, 4, (300, 3))
    direction = _unit(rng.normal(size=(300, 3)))
    segment, t = path.projection(origin, direction)
    found = vertices[segment] + t[:, None] * (vertices[segment + 1] - vertices[segment])
    brute = _brute_force_line_distance(vertices, origin, direction)
    assert np.allclose(_line_distance(found, origin, direction), brute, atol=1e-4)
    assert np.all((t >= 0) & (t <= 1))


def test_nearest_matches_a_brute_force_search_with_uneven_spacing():
    vertices = np.array([[0, 0, 0], [0.1, 0, 0], [3, 0, 0], [3, 4, 0], [3.2, 4, 1]], float)
    path = ProbePath.through(vertices)
    points = np.random.default_rng(2).uniform(-2, 6, (500, 3))
    segment, t = path.nearest(points)
    found = vertices[segment] + t[:, None] * (vertices[segment + 1] - vertices[segment])
    samples = _dense(vertices)
    brute = np.min(np.linalg.norm(points[:, None] - samples[None], axis=2), axis=1)
    assert np.allclose(np.linalg.norm(found - points, axis=1), brute, atol=1e-3)


def test_rays_parallel_to_the_path_through_a_vertex_and_a_zero_length_segment():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0]], float)   # a repeat
    path = ProbePath.through(vertices)
    along = np.array([[1.0, 0, 0]] * 3)
    segment, t = path.projection(np.array([[0.5, 1, 0], [-1, 0, 0], [1, 0, 5]]), along)
    assert np.all(np.isfinite(t))
    point = vertices[segment] + t[:, None] * (vertices[segment + 1] - vertices[segment])
    assert point[0] == pytest.approx([0.5, 0, 0])       # parallel: nearest to the origin
    assert point[1] == pytest.approx([0, 0, 0])         # on the path's own line
    through_vertex = path.projection(np.array([[1.0, 3, 0]]), np.array([[0, -1.0, 0]]))
    seg, tv = through_vertex
    assert (vertices[seg] + tv[:, None] * (vertices[seg + 1] - vertices[seg]))[0] == \
        pytest.approx([1, 0, 0])


def test_weights_sum_to_one_and_clamp_at_the_ends():
    path = ProbePath.through(np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0]], float))
    segment, t = path.nearest(np.array([[-5.0, 0, 0], [9, 9, 0], [0.5, 0.2, 0]]))
    first, second, weight = path.weights(segment, t)
    assert np.all(second == first + 1) and np.all((weight >= 0) & (weight <= 1))
    assert (segment[0], t[0]) == (0, 0.0) and (segment[1], t[1]) == (1, 1.0)
    assert t[2] == pytest.approx(0.5)


def test_reprojection_shift_follows_the_mirror_sphere():
    camera = np.array([0, 0, 1.0])
    directions = np.array([[0, 0, 1.0], [1, 0, 0], [0, 0, -1.0]])
    shift = reprojection_shift(directions, 0.1, camera)
    assert shift[0] == pytest.approx([0, 0, 0.05])                    # paraxial focus R/2
    assert shift[1] == pytest.approx([0, 0, 0.1 / (2 * math.cos(math.pi / 4))])
    assert np.all(np.isfinite(shift)) and shift[2, 2] == pytest.approx(1.0)   # capped


@pytest.mark.parametrize("lines, line, message", [
    (["0 0 0 a.hdr"], None, "at least 2 probes"),
    (["0 0 0 a.hdr", "1 0 0 missing.hdr"], 2, "cannot find probe picture"),
    (["0 0 0 a.hdr", "1 0 0 small.hdr"], 2, "same size"),
    (["0 0 0 a.hdr", "nan 0 0 a.hdr"], 2, "finite"),
    (["0 0 0 a.hdr", "0 0 0 a.hdr"], 2, "same position"),
    (["0 0 0 a.hdr", "1 0 a.hdr"], 2, "expected"),
    (["radius -1", "0 0 0 a.hdr", "1 0 0 a.hdr"], 1, "positive"),
    (["camera 0 0", "0 0 0 a.hdr", "1 0 0 a.hdr"], 1, "takes 3 numbers"),
])
def test_bad_sequence_files_name_the_file_and_line(tmp_path, monkeypatch, lines, line, message):
    monkeypatch.chdir(tmp_path)
    constant_probe(tmp_path / "a.hdr", (1, 1, 1))
    constant_probe(tmp_path / "small.hdr", (1, 1, 1), size=4)
    sequence = write_sequence(tmp_path, lines)
    with pytest.raises(SceneError) as info:
        environment_values(tmp_path, "probeseq", "path.seq", "1 0", [[0, 0, 0]], [[0, 1, 0]])
    assert message in str(info.value)
    assert Path(info.value.file).resolve() == sequence.resolve() and info.value.line == line


@pytest.mark.parametrize("reals, message", [("1 3", "method must be one of"),
                                            ("1 2", "needs the capture's 'radius'")])
def test_bad_probeseq_arguments_name_the_primitive(two_probes, reals, message):
    with pytest.raises(SceneError) as info:
        environment_values(two_probes, "probeseq", "path.seq", reals, [[0, 0, 0]], [[0, 1, 0]])
    assert message in str(info.value) and info.value.line == 2


def test_a_sequence_file_reads_keywords_and_relative_pictures(tmp_path):
    (tmp_path / "probes").mkdir()
    sequence = write_sequence(tmp_path / "probes", ["radius 0.05  # the ball", "camera 0 0 2",
                                                    "0 0 0 a.hdr", "1 0 0 'b c.hdr'"])
    read = read_sequence(sequence)
    assert read.radius == 0.05 and read.camera == pytest.approx([0, 0, 1])
    assert read.pictures[1] == tmp_path / "probes" / "b c.hdr" and read.lines == [3, 4]


def _unit(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _dense(vertices, per_segment=2000):
    t = np.linspace(0, 1, per_segment)[:, None]
    return np.concatenate([a + t * (b - a) for a, b in zip(vertices[:-1], vertices[1:])])


def _line_distance(points, origin, direction):
    offset = points - origin
    return np.linalg.norm(offset - np.sum(offset * direction, axis=1)[:, None] * direction,
                          axis=1)


def _brute_force_line_distance(vertices, origin, direction):
    samples = _dense(vertices)
    best = np.full(len(origin), np.inf)
    for chunk in np.array_split(samples, 20):
        offset = chunk[None] - origin[:, None]
        along = np.sum(offset * direction[:, None], axis=2)
        distance = np.linalg.norm(offset - along[..., None] * direction[:, None], axis=2)
        best = np.minimum(best, distance.min(axis=1))
    return best
