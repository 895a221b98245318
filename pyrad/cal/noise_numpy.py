"""Radiance's fractal noise fnoise3 (src/rt/noise3.c) in numpy, a subdivision level at a time.

noise.fnoise3 uses it for batches too small to be worth numba's import and for non-finite
points; it is also the reference noise_jit.fnoise3 is tested against (tests/test_cal_kernels.py:
identical values).
"""

from __future__ import annotations

import numpy as np

EPSILON = 0.0005   # noise3.c: the finest lattice step, 1/2000 (noise.EPSILON)


def _frand(seed):
    """Radiance's integer hash to [-1, 1): arithmetic on C longs (64-bit, wrapping)."""
    s = (seed << 13) ^ seed
    mixed = (s * (s * s * 15731 + 789221) + 1376312589) & 0x7FFFFFFF
    return 1.0 - mixed / 1073741824.0


def _frand3(vx, vy, vz):
    return _frand(17 * vx + 23 * vy + 29 * vz)


def fnoise3_numpy(x, y, z):
    """Fractal noise by cube subdivision, every element following its own branch; each level
    is done for all elements at once (the reference of noise_jit.fnoise3)."""
    coords = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    shape = coords[0].shape
    coords = [c.ravel() for c in coords]
    n = coords[0].size
    step = int(1.0 / EPSILON)
    with np.errstate(invalid="ignore", over="ignore"):
        target = [np.trunc(step * c).astype(np.int64) for c in coords]
        begin = [(step * np.floor(c)).astype(np.int64) for c in coords]
    rows = np.arange(n)
    corner_values = np.empty((n, 8))
    for j in range(8):
        v = [begin[i] + (step if j & (1 << i) else 0) for i in range(3)]
        corner_values[:, j] = _frand3(*v)
    while True:
        mean = corner_values[:, 0].copy()
        for j in range(1, 8):            # C's order of additions, for identical rounding
            mean += corner_values[:, j]
        mean *= 0.125
        step >>= 1
        if step == 0:
            return mean.reshape(shape)
        centre = [b + step for b in begin]
        branch = np.zeros(n, dtype=np.int64)
        for i in range(3):
            branch |= np.where(target[i] > centre[i], 1 << i, 0)
        scale = step * EPSILON
        # Radiance updates the corner table in place, but every value it reads in one level is
        # one that level has not yet overwritten, so reading a copy gives the same numbers.
        new_values = corner_values.copy()
        new_values[rows, ~branch & 7] = mean + scale * _frand3(*centre)
        # faces: the centre of each face of the sub-cube shared with the big cube
        for i in range(3):
            v = list(centre)
            v[i] = np.where(branch & (1 << i), centre[i] + step, centre[i] - step)
            face_sum = np.zeros(n)
            for j in range(8):
                include = (~(j ^ branch)) & (1 << i)
                face_sum += np.where(include != 0, corner_values[:, j], 0.0)
            new_values[rows, ~(branch ^ (1 << i)) & 7] = 0.25 * face_sum + scale * _frand3(*v)
        # edges: midpoints of the cube edges that touch the sub-cube
        for i in range(3):
            j1, j2 = (i + 1) % 3, (i + 2) % 3
            v = list(centre)
            v[j1] = np.where(branch & (1 << j1), centre[j1] + step, centre[j1] - step)
            v[j2] = np.where(branch & (1 << j2), centre[j2] + step, centre[j2] - step)
            edge = (corner_values[rows, branch & ~(1 << i)] +
                    corner_values[rows, branch | (1 << i)])
            new_values[rows, branch ^ (1 << i)] = 0.5 * edge + scale * _frand3(*v)
        corner_values = new_values
        for i in range(3):
            begin[i] = begin[i] + np.where(branch & (1 << i), step, 0)
