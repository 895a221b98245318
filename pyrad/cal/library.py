"""The .cal library functions (calcomp's calfunc.c plus the renderer's additions in func.c and
noise3.c), each a numpy function ``impl(env, *args) -> array``.

Radiance checks every library function's result: a NaN or infinite value (sqrt(-1), log(0),
acos(2), exp(1000), atan2 of ... ) is replaced by 0 with a warning "NAME: domain error" or
"range error". pyrad returns the same 0 (``finite_or_zero``) without a per-ray warning.

When calcomp folds a constant expression at compile time the same error is fatal ("bad
constant expression"); the compiler asks for that by evaluating inside ``strict_errors()``,
which makes these checks raise ConstantError instead of substituting 0.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

import numpy as np

from pyrad.cal import noise
from pyrad.errors import SceneError


class ConstantError(ArithmeticError):
    """A domain or range error while folding a constant expression."""


_strict = False


@contextmanager
def strict_errors():
    global _strict
    previous, _strict = _strict, True
    try:
        yield
    finally:
        _strict = previous


def finite_or_zero(value):
    """Radiance's rule for library results: NaN or infinity becomes 0."""
    finite = np.isfinite(value)
    if finite.all():
        return value
    if _strict:
        raise ConstantError("domain or range error")
    return np.where(finite, value, 0.0)


def divide(a, b):
    """a / b, with calcomp's rule that dividing by zero gives 0 ("Division by zero")."""
    zero = np.equal(b, 0.0)
    if not zero.any():
        return np.divide(a, b)
    if _strict:
        raise ConstantError("division by zero")
    return np.where(zero, 0.0, np.divide(a, np.where(zero, 1.0, b)))


def power(a, b):
    """a ^ b; calcomp gives 0 ("Illegal power") where pow() fails or overflows."""
    return finite_or_zero(np.power(a, b))


@dataclass(frozen=True)
class Builtin:
    name: str
    min_args: int
    max_args: int | None        # None: any number (min, max, select)
    constant: bool              # ':' in calcomp: calls with constant arguments are folded
    impl: Callable


def _unary(function):
    return lambda env, x: finite_or_zero(function(x))


def _rand(env, x):
    """calfunc.c's l_rand: a chaotic map of x to [0, 1)."""
    x = x * (1.0 / (1.0 + x * x) + 2.71828182845904)
    x = x + (0.785398163397447 - np.floor(x))
    x = divide(1e5, x)
    return finite_or_zero(x - np.floor(x))


def _if(env, condition, then_value, else_value):
    return finite_or_zero(np.where(np.greater(condition, 0.0), then_value, else_value))


def select_index(first):
    """select()'s choice from its first argument: C's (int)(a1 + .5); -1 where a1 < -.5."""
    index = np.trunc(np.add(first, 0.5))
    return np.where(np.less(first, -0.5) | ~np.isfinite(index), -1, index)


def _select(env, first, *choices):
    index = select_index(first)
    count = len(choices)
    conditions = [index == 0] + [index == k for k in range(1, count + 1)]
    values = [float(count)] + list(choices)
    if _strict and np.any((index < 0) | (index > count)):
        raise ConstantError("select index out of range")
    return finite_or_zero(np.select(conditions, values, default=0.0))


def _max(env, first, *rest):
    # Radiance compares the last argument first, down to the second, keeping the first on ties.
    best = first
    for value in reversed(rest):
        best = np.where(np.less(best, value), value, best)
    return finite_or_zero(best)


def _min(env, first, *rest):
    best = first
    for value in reversed(rest):
        best = np.where(np.greater(best, value), value, best)
    return finite_or_zero(best)


def _arg(env, n):
    """arg(n): the primitive's n-th real argument (rounded to the nearest integer), arg(0) the
    count. Asking for an argument the primitive lacks is an error, as in Radiance."""
    args = env.real_args()
    index = np.trunc(np.add(n, 0.5)).astype(np.int64)
    if np.ndim(index) == 0:
        k = int(index)
        if k < 1:
            return np.float64(len(args))
        if k > len(args):
            raise SceneError(f"missing real argument {k}", env.source)
        return finite_or_zero(np.asarray(args[k - 1], dtype=np.float64))
    if np.any(index > len(args)):
        raise SceneError(f"missing real argument {int(index.max())}", env.source)
    values = [float(len(args))] + [np.asarray(a, dtype=np.float64) for a in args]
    return finite_or_zero(np.choose(np.clip(index, 0, None), np.broadcast_arrays(*values)))


_math_erf = np.frompyfunc(math.erf, 1, 1)
_math_erfc = np.frompyfunc(math.erfc, 1, 1)


def _c_library(name: str, python_ufunc, x):
    """The C library's erf/erfc of every element: compiled for large batches (noise_jit),
    element by element in Python for small ones (the same libm function either way)."""
    x = np.asarray(x, dtype=np.float64)
    kernels = noise.compiled_kernels(x.size)
    if kernels is None:
        return np.asarray(python_ufunc(x), dtype=np.float64)
    flat = np.ascontiguousarray(x.ravel())
    out = np.empty(flat.size)
    getattr(kernels, name)(flat, out)
    return out.reshape(x.shape)


def _erf(env, x):
    return finite_or_zero(_c_library("erf", _math_erf, x))


def _erfc(env, x):
    return finite_or_zero(_c_library("erfc", _math_erfc, x))


def _noise(function):
    return lambda env, x, y, z: finite_or_zero(function(x, y, z))


def _noise_partial(axis):
    return lambda env, x, y, z: finite_or_zero(noise.noise3_partial(axis, x, y, z))


def _builtins():
    table = [
        Builtin("if", 3, 3, True, _if),
        Builtin("select", 2, None, True, _select),
        Builtin("min", 1, None, True, _min),
        Builtin("max", 1, None, True, _max),
        Builtin("rand", 1, 1, True, _rand),
        Builtin("arg", 1, 1, False, _arg),
        Builtin("atan2", 2, 2, True, lambda env, y, x: finite_or_zero(np.arctan2(y, x))),
        Builtin("erf", 1, 1, True, _erf),
        Builtin("erfc", 1, 1, True, _erfc),
        Builtin("noise3", 3, 3, True, _noise(noise.noise3)),
        Builtin("noise3x", 3, 3, True, _noise_partial(0)),
        Builtin("noise3y", 3, 3, True, _noise_partial(1)),
        Builtin("noise3z", 3, 3, True, _noise_partial(2)),
        Builtin("fnoise3", 3, 3, True, _noise(noise.fnoise3)),
    ]
    for name, function in [("sqrt", np.sqrt), ("sin", np.sin), ("cos", np.cos),
                           ("tan", np.tan), ("asin", np.arcsin), ("acos", np.arccos),
                           ("atan", np.arctan), ("exp", np.exp), ("log", np.log),
                           ("log10", np.log10), ("floor", np.floor), ("ceil", np.ceil)]:
        table.append(Builtin(name, 1, 1, True, _unary(function)))
    return {b.name: b for b in table}


BUILTINS: dict[str, Builtin] = _builtins()
