"""Compiled .cal library kernels (noise_jit) against the numpy reference and the C library."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrad.cal import library, noise, noise_numpy


@pytest.fixture
def points():
    rng = np.random.default_rng(11)
    xyz = (rng.random((3, 20000)) - 0.5) * np.array([[10.0], [3000.0], [0.01]])
    # integers (C's truncation differs from floor for negatives), tiny offsets, lattice steps
    xyz[:, :12] = np.array([[0.0, -1.0, 2.0, -3.0005, 1e-9, -1e-9, 0.0005, -0.0005, 7.25,
                             -8.5, 1999.9995, -2000.0]] * 3)
    return xyz


def test_compiled_fnoise3_equals_numpy_reference(points):
    assert points[0].size >= noise.COMPILED_MIN_SIZE
    compiled = noise.fnoise3(*points)
    reference = noise_numpy.fnoise3_numpy(*points)
    assert np.array_equal(compiled, reference)
    assert np.all(np.abs(compiled) < 2.0) and compiled.std() > 0.1


def test_compiled_fnoise3_keeps_shape_and_non_finite_points(points):
    points = points.copy()
    points[0, 5] = np.nan
    points[1, 7] = np.inf
    compiled = noise.fnoise3(*(p.reshape(100, 200) for p in points))
    assert compiled.shape == (100, 200)
    reference = noise_numpy.fnoise3_numpy(*points)
    np.testing.assert_array_equal(compiled.ravel(), reference)


@pytest.mark.parametrize("name", ["erf", "erfc"])
def test_compiled_erf_is_the_c_library(name):
    x = np.concatenate([np.linspace(-7, 7, 9001), [0.0, -0.0, 1e-300, 30.0, -30.0]])
    assert x.size >= noise.COMPILED_MIN_SIZE
    impl = library.BUILTINS[name].impl
    expected = np.array([getattr(math, name)(v) for v in x])
    assert np.array_equal(impl(None, x), expected)
    assert np.array_equal(impl(None, x[:5]), expected[:5])  # small batch: Python path
