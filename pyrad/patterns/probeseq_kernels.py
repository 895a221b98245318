"""Compiled (numba) interpolation of pyrad.patterns.probeseq: colorpict's lookup (the same
cell and step arithmetic, picture_kernels) in two probes of a stack, blended linearly.

The stack holds float32 values, or half floats as their uint16 bit patterns (numba has no
float16 arithmetic): ``half_to_float`` decodes one. Imported on first use; compiled on first
call (cached on disk).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import overload

from pyrad.patterns.picture_kernels import cell, step

JIT = dict(cache=True, nogil=True)


@njit(**JIT)
def half_to_float(bits):
    """The value of an IEEE half float given as its 16 bits."""
    sign = -1.0 if bits & 0x8000 else 1.0
    exponent = (bits >> 10) & 0x1F
    mantissa = bits & 0x3FF
    if exponent == 0:
        return sign * mantissa * 2.0 ** -24
    if exponent == 31:
        return sign * np.inf if mantissa == 0 else np.nan
    return sign * (1.0 + mantissa / 1024.0) * 2.0 ** (exponent - 15)


def as_float(value):
    """A stored value as a float: uint16 values are half floats' bits (compiled only)."""
    raise NotImplementedError


@overload(as_float, jit_options=JIT)
def _as_float(value):
    if isinstance(value, types.Integer):
        return lambda value: half_to_float(value)
    return lambda value: float(value)


@njit(**JIT)
def _value(stack, probe, row, column, channel):
    return as_float(stack[probe, row, column, channel])


@njit(**JIT)
def _interpolated(stack, probe, iy, y, ix, x, channel):
    below = step(_value(stack, probe, iy, ix, channel), _value(stack, probe, iy, ix + 1, channel),
                 ix, x)
    above = step(_value(stack, probe, iy + 1, ix, channel),
                 _value(stack, probe, iy + 1, ix + 1, channel), ix, x)
    return step(below, above, iy, y)


@njit(**JIT)
def lookup_pair(stack, height, width, first, second, weight, u, v):
    """(N,3): probe ``first`` blended toward probe ``second`` by ``weight``, each
    interpolated at (u, v) as colorpict interpolates a picture."""
    rows, columns = stack.shape[1], stack.shape[2]
    out = np.empty((u.shape[0], 3))
    for k in range(u.shape[0]):
        iy, y = cell(v[k], height, rows)
        ix, x = cell(u[k], width, columns)
        w = weight[k]
        for c in range(3):
            if w == 0.0:
                out[k, c] = _interpolated(stack, first[k], iy, y, ix, x, c)
            elif w == 1.0:
                out[k, c] = _interpolated(stack, second[k], iy, y, ix, x, c)
            else:       # a + w (b - a): exactly a where both probes agree
                a = _interpolated(stack, first[k], iy, y, ix, x, c)
                out[k, c] = a + w * (_interpolated(stack, second[k], iy, y, ix, x, c) - a)
    return out
