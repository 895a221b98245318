"""Transform words against analytic matrices and Radiance's xform on single points."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyrad.errors import UsageError
from pyrad.generators.transform import parse_transform, parse_transform_prefix


def test_translate_rotate_order_left_to_right():
    t = parse_transform(["-t", "1", "0", "0", "-rz", "90"])
    # translate first, then rotate about z: (0,0,0) -> (1,0,0) -> (0,1,0)
    assert np.allclose(t.apply_points([[0, 0, 0]]), [[0, 1, 0]])


def test_scale_and_mirror_sign():
    t = parse_transform(["-s", "2", "-mx"])
    assert t.scale == -2.0 and t.mirrored and t.size == 2.0
    assert np.allclose(t.apply_points([[1, 1, 1]]), [[-2, 2, 2]])


def test_iterate_repeats_previous_segment():
    t = parse_transform(["-i", "3", "-rx", "30"])
    assert np.allclose(t.apply_vectors([[0, 1, 0]]), [[0, 0, 1]])
    t = parse_transform(["-t", "1", "0", "0", "-i", "4", "-t", "0", "1", "0"])
    # -i closes the first segment (once) and repeats the following one 4 times
    assert np.allclose(t.apply_points([[0, 0, 0]]), [[1, 4, 0]])


def test_prefix_stops_at_non_transform_word():
    t, used = parse_transform_prefix(["-ry", "90", "-n", "x", "file.rad"])
    assert used == 2
    with pytest.raises(UsageError, match="-n"):
        parse_transform(["-ry", "90", "-n", "x"])


def test_scale_zero_is_not_a_transform():
    with pytest.raises(UsageError):
        parse_transform(["-s", "0"])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.sampled_from(["rx", "ry", "rz", "s", "t", "m"]), min_size=1, max_size=5),
       st.floats(-180, 180), st.floats(0.2, 3))
def test_inverse_undoes(ops, angle, factor):
    words = []
    for op in ops:
        if op == "t":
            words += ["-t", str(factor), str(-angle / 90), "0.5"]
        elif op == "s":
            words += ["-s", str(factor)]
        elif op == "m":
            words += ["-my"]
        else:
            words += [f"-{op}", str(angle)]
    t = parse_transform(words)
    p = np.array([[0.3, -1.2, 2.5]])
    assert np.allclose(t.inverse().apply_points(t.apply_points(p)), p)
    assert math.isclose(abs(np.linalg.det(t.matrix[:3, :3])) ** (1 / 3), t.size)


@pytest.mark.oracle
def test_matches_radiance_xform(radiance):
    words = ["-rx", "33", "-t", "1", "2", "3", "-s", "1.7", "-ry", "-12", "-mz", "-rz", "71",
             "-i", "3", "-t", "0.1", "0", "0"]
    out = radiance.run("xform", *words, input=b"v sphere s 0 0 4 0.3 -0.7 1.9 1\n").stdout
    reals = [float(w) for w in out.decode().split()[-4:]]
    t = parse_transform(words)
    assert np.allclose(t.apply_points([[0.3, -0.7, 1.9]])[0], reals[:3], rtol=1e-10)
    assert math.isclose(t.size, reals[3], rel_tol=1e-10)
