"""Compiled (numba) kernels of the .cal library's slowest functions: fnoise3, erf, erfc.

fnoise3 subdivides a cube eleven times for every point, each point on its own branch; numpy
does it a level at a time over all points (noise_numpy.py, the reference these kernels are
tested against) but spends its time gathering and scattering corner tables. The kernel follows one
point through all levels with the same arithmetic in the same order, so the values are
identical. erf/erfc are the C library's, as in Radiance, evaluated per element without Python.

Imported only when one of these functions is first evaluated on a large batch (numba's import
takes about half a second); ``cache=True`` keeps the compiled code between runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EPSILON = 0.0005


@njit(cache=True, nogil=True)
def _frand3(vx, vy, vz):  # pragma: no cover - compiled
    seed = 17 * vx + 23 * vy + 29 * vz
    s = (seed << 13) ^ seed
    mixed = (s * (s * s * 15731 + 789221) + 1376312589) & 0x7FFFFFFF
    return 1.0 - mixed / 1073741824.0


@njit(cache=True, nogil=True)
def fnoise3(x, y, z, out):  # pragma: no cover - compiled
    """noise.fnoise3 for finite 1-D float64 x, y, z into ``out``."""
    corner = np.empty(8)
    fresh = np.empty(8)
    begin = np.empty(3, dtype=np.int64)
    target = np.empty(3, dtype=np.int64)
    centre = np.empty(3, dtype=np.int64)
    v = np.empty(3, dtype=np.int64)
    for n in range(x.shape[0]):
        step = np.int64(1.0 / EPSILON)
        coords = (x[n], y[n], z[n])
        for i in range(3):
            target[i] = np.int64(step * coords[i])  # C's truncation
            begin[i] = np.int64(step * math.floor(coords[i]))
        for j in range(8):
            corner[j] = _frand3(begin[0] + (step if j & 1 else 0),
                                begin[1] + (step if j & 2 else 0),
                                begin[2] + (step if j & 4 else 0))
        while True:
            mean = corner[0]
            for j in range(1, 8):
                mean += corner[j]
            mean *= 0.125
            step >>= 1
            if step == 0:
                out[n] = mean
                break
            branch = 0
            for i in range(3):
                centre[i] = begin[i] + step
                if target[i] > centre[i]:
                    branch |= 1 << i
            scale = step * EPSILON
            for j in range(8):
                fresh[j] = corner[j]
            fresh[~branch & 7] = mean + scale * _frand3(centre[0], centre[1], centre[2])
            # faces of the sub-cube shared with the big cube
            for i in range(3):
                for k in range(3):
                    v[k] = centre[k]
                v[i] = centre[i] + step if branch & (1 << i) else centre[i] - step
                face_sum = 0.0
                for j in range(8):
                    if (~(j ^ branch)) & (1 << i):
                        face_sum += corner[j]
                fresh[~(branch ^ (1 << i)) & 7] = 0.25 * face_sum + scale * _frand3(v[0], v[1],
                                                                                     v[2])
            # midpoints of the cube edges touching the sub-cube
            for i in range(3):
                j1, j2 = (i + 1) % 3, (i + 2) % 3
                for k in range(3):
                    v[k] = centre[k]
                v[j1] = centre[j1] + step if branch & (1 << j1) else centre[j1] - step
                v[j2] = centre[j2] + step if branch & (1 << j2) else centre[j2] - step
                edge = corner[branch & ~(1 << i)] + corner[branch | (1 << i)]
                fresh[branch ^ (1 << i)] = 0.5 * edge + scale * _frand3(v[0], v[1], v[2])
            for j in range(8):
                corner[j] = fresh[j]
            for i in range(3):
                if branch & (1 << i):
                    begin[i] += step


@njit(cache=True, nogil=True)
def erf(x, out):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        out[i] = math.erf(x[i])


@njit(cache=True, nogil=True)
def erfc(x, out):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        out[i] = math.erfc(x[i])
