"""Radiance's noise functions (src/rt/noise3.c), vectorized.

noise3(x,y,z) is Ken Perlin's "improved noise" (SIGGRAPH 2002): a fade curve 6t^5-15t^4+10t^3
blends pseudo-random gradients at the 8 corners of the unit lattice cube, the gradients picked by
hashing the lattice coordinates through Perlin's published permutation of 0..255.
noise3x/y/z are Radiance's one-sided finite differences (f(x) - f(x - 0.0005)) / 0.0005.
fnoise3 is Radiance's fractal noise: midpoint subdivision of a cube from a lattice of spacing
2000 (1/0.0005) down to 1, each new point the mean of its neighbours plus a hashed offset
scaled by the subdivision size.
"""

from __future__ import annotations

import numpy as np

from pyrad.cal.noise_numpy import fnoise3_numpy

EPSILON = 0.0005

# Perlin's reference permutation (the published table of the improved-noise paper).
_PERMUTATION = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30,
    69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94,
    252, 219, 203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171,
    168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60,
    211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1,
    216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86,
    164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118,
    126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170,
    213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39,
    253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97, 228, 251, 34,
    242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107, 49,
    192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254,
    138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
], dtype=np.int64)
assert len(_PERMUTATION) == 256


def _perm(i):
    return _PERMUTATION[i & 0xFF]


def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _gradient_tables():
    """Perlin's 12 edge directions, tabulated by the low 4 hash bits: for hash h the gradient
    term is u +- v with u = x (h < 8) or y, v = y (h < 4), x (h = 12, 14) or z, and the signs
    from bits 0 and 1. As coefficient tables the term is gx[h]*x + gy[h]*y + gz[h]*z."""
    gx, gy, gz = np.zeros(16), np.zeros(16), np.zeros(16)
    for h in range(16):
        u_sign = -1.0 if h & 1 else 1.0
        v_sign = -1.0 if h & 2 else 1.0
        (gx if h < 8 else gy)[h] += u_sign
        if h < 4:
            gy[h] += v_sign
        elif h in (12, 14):
            gx[h] += v_sign
        else:
            gz[h] += v_sign
    return gx, gy, gz


_GX, _GY, _GZ = _gradient_tables()


def _gradient(hash_value, x, y, z):
    """Dot product of (x,y,z) with one of 12 edge directions chosen by the low 4 hash bits."""
    h = hash_value & 15
    return _GX[h] * x + _GY[h] * y + _GZ[h] * z


def _lattice_cell(x):
    """Integer cell as C's (int)x - (x<0) computes it (a negative integer x goes one cell down,
    unlike floor), and the fractional position in it."""
    cell = np.trunc(x).astype(np.int64) - (x < 0)
    return cell, x - cell


def perlin_noise(x, y, z):
    x, y, z = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    with np.errstate(invalid="ignore", over="ignore"):
        X, x = _lattice_cell(x)
        Y, y = _lattice_cell(y)
        Z, z = _lattice_cell(z)
    X, Y, Z = X & 0xFF, Y & 0xFF, Z & 0xFF
    u, v, w = _fade(x), _fade(y), _fade(z)
    a = _perm(X) + Y
    aa = _perm(a) + Z
    ab = _perm(a + 1) + Z
    b = _perm(X + 1) + Y
    ba = _perm(b) + Z
    bb = _perm(b + 1) + Z

    def lerp(t, lo, hi):
        return lo + t * (hi - lo)

    near = lerp(v, lerp(u, _gradient(_perm(aa), x, y, z), _gradient(_perm(ba), x - 1, y, z)),
                lerp(u, _gradient(_perm(ab), x, y - 1, z),
                     _gradient(_perm(bb), x - 1, y - 1, z)))
    far = lerp(v, lerp(u, _gradient(_perm(aa + 1), x, y, z - 1),
                       _gradient(_perm(ba + 1), x - 1, y, z - 1)),
               lerp(u, _gradient(_perm(ab + 1), x, y - 1, z - 1),
                    _gradient(_perm(bb + 1), x - 1, y - 1, z - 1)))
    return lerp(w, near, far)


def noise3(x, y, z):
    return perlin_noise(x, y, z)


def noise3_partial(axis: int, x, y, z):
    """Radiance's backward difference of noise3 along one axis."""
    shifted = [np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64),
               np.asarray(z, dtype=np.float64)]
    shifted[axis] = shifted[axis] - EPSILON
    return (perlin_noise(x, y, z) - perlin_noise(*shifted)) / EPSILON


COMPILED_MIN_SIZE = 4096  # batches at least this large use noise_jit's kernel


def compiled_kernels(size: int):
    """noise_jit (importing numba) when a batch of ``size`` is worth compiling, else None."""
    if size < COMPILED_MIN_SIZE:
        return None
    from pyrad.cal import noise_jit

    return noise_jit


def fnoise3(x, y, z):
    """Fractal noise by cube subdivision: compiled for large batches, else in numpy
    (noise_numpy.py, numba's import would cost more than the batch).

    Both give identical values; non-finite coordinates always take the numpy path.
    """
    coords = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    kernels = compiled_kernels(coords[0].size)
    if kernels is None:
        return fnoise3_numpy(*coords)
    shape = coords[0].shape
    flat = [np.ascontiguousarray(c.ravel()) for c in coords]
    finite = np.isfinite(flat[0]) & np.isfinite(flat[1]) & np.isfinite(flat[2])
    out = np.empty(finite.size)
    if finite.all():
        kernels.fnoise3(flat[0], flat[1], flat[2], out)
    else:
        good = np.flatnonzero(finite)
        part = np.empty(good.size)
        kernels.fnoise3(flat[0][good], flat[1][good], flat[2][good], part)
        out[good] = part
        bad = np.flatnonzero(~finite)
        out[bad] = fnoise3_numpy(flat[0][bad], flat[1][bad], flat[2][bad])
    return out.reshape(shape)
