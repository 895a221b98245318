"""Property test: random expression trees, printed as .cal text and compiled by pyrad, agree
with a plain scalar evaluation of the same tree (Python's math module) under calcomp's rules:
x/0 = 0, failed pow or library results (NaN, infinity, math domain errors) = 0, if() true when
> 0, select() by C's (int)(a+.5), and calexpr.c's compile-time folding of constants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pyrad.cal import CalContext
from pyrad.errors import SceneError

PARAMS = ("x", "y", "z")
UNARY = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan,
         "asin": math.asin, "acos": math.acos, "atan": math.atan, "exp": math.exp,
         "log": math.log, "log10": math.log10,
         # C's floor and ceil keep a zero's sign (ceil(-0.5) is -0.0, and atan2(0, -0.0) is
         # pi); Python's return an int, which has none
         "floor": lambda v: math.copysign(math.floor(v), v),
         "ceil": lambda v: math.copysign(math.ceil(v), v)}


class ConstantFailure(Exception):
    pass


# Trees are tuples: ("num", v) ("var", name) ("neg", a) ("bin", op, a, b) ("call", f, args)

numbers = st.one_of(st.sampled_from([0.0, 1.0, 2.0, 0.5, -1.0, 3.0]),
                    st.floats(-20, 20, allow_nan=False).map(lambda v: round(v, 3)))
leaves = st.one_of(numbers.map(lambda v: ("num", v)),
                   st.sampled_from(PARAMS).map(lambda n: ("var", n)))


def _extend(children):
    return st.one_of(
        children.map(lambda a: ("neg", a)),
        st.tuples(st.sampled_from("+-*/^"), children, children).map(lambda t: ("bin", *t)),
        st.tuples(st.sampled_from(sorted(UNARY)), children).map(
            lambda t: ("call", t[0], (t[1],))),
        st.tuples(children, children).map(lambda t: ("call", "atan2", t)),
        st.tuples(children, children, children).map(lambda t: ("call", "if", t)),
        st.lists(children, min_size=2, max_size=4).map(lambda a: ("call", "select", tuple(a))),
        st.lists(children, min_size=1, max_size=3).map(lambda a: ("call", "max", tuple(a))),
        st.lists(children, min_size=1, max_size=3).map(lambda a: ("call", "min", tuple(a))),
    )


trees = st.recursive(leaves, _extend, max_leaves=12)


def to_text(tree) -> str:
    kind = tree[0]
    if kind == "num":
        return repr(tree[1]) if tree[1] >= 0 else f"({tree[1]!r})"
    if kind == "var":
        return tree[1]
    if kind == "neg":
        return f"-({to_text(tree[1])})"
    if kind == "bin":
        return f"({to_text(tree[2])} {tree[1]} {to_text(tree[3])})"
    return f"{tree[1]}({', '.join(to_text(a) for a in tree[2])})"


# -- the scalar reference -------------------------------------------------------------------------


def _checked(compute):
    try:
        value = compute()
    except (ValueError, OverflowError, ZeroDivisionError):
        return math.nan
    return value


def _fix(value):
    return value if math.isfinite(value) else 0.0


def _select(values):
    first = values[0]
    if first < -0.5:
        return 0.0
    try:
        n = int(first + 0.5)
    except (ValueError, OverflowError):
        return 0.0
    if n >= len(values):
        return 0.0
    return float(len(values) - 1) if n == 0 else values[n]


def _min_max(values, better):
    best = values[0]
    for v in reversed(values[1:]):
        if better(v, best):
            best = v
    return best


def _library(name, values):
    if name in UNARY:
        return _checked(lambda: float(UNARY[name](values[0])))
    if name == "atan2":
        return _checked(lambda: math.atan2(values[0], values[1]))
    if name == "if":
        return values[1] if values[0] > 0 else values[2]
    if name == "select":
        return _select(values)
    if name == "max":
        return _min_max(values, lambda v, b: b < v)
    return _min_max(values, lambda v, b: b > v)


def _raw_binary(op, a, b):
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return math.nan if b == 0 else a / b     # nan marks the error for the caller
    return _checked(lambda: math.pow(a, b))


def fold(tree):
    """calexpr.c's compile-time simplifications; ConstantFailure where calcomp stops."""
    kind = tree[0]
    if kind in ("num", "var"):
        return tree
    if kind == "neg":
        a = fold(tree[1])
        if a[0] == "num":
            return ("num", -a[1])
        if a[0] == "neg":
            return a[1]
        return ("neg", a)
    if kind == "bin":
        op, a, b = tree[1], fold(tree[2]), fold(tree[3])
        if a[0] == "num" and b[0] == "num":
            value = _raw_binary(op, a[1], b[1])
            if op in "/^" and not math.isfinite(value):
                raise ConstantFailure
            return ("num", value)
        if op == "/" and b[0] == "num":
            if b[1] == 0:
                raise ConstantFailure
            return ("bin", "*", a, ("num", 1.0 / b[1]))
        if op == "*" and b == ("num", 0.0):
            return b
        if op in "*/" and a[0] == "num" and a[1] == 0:
            return a
        if op == "^":
            if a[0] == "num" and a[1] == 0:
                return a
            if (b[0] == "num" and b[1] == 0) or (a[0] == "num" and a[1] == 1):
                return ("num", 1.0)
            if b[0] == "num" and b[1] == 1:
                return a
        return ("bin", op, a, b)
    args = tuple(fold(a) for a in tree[2])
    if all(a[0] == "num" for a in args):
        value = _library(tree[1], [a[1] for a in args])
        if not math.isfinite(value) or (tree[1] == "select" and _select_failed(args)):
            raise ConstantFailure
        return ("num", value)
    return ("call", tree[1], args)


def _select_failed(args):
    first = args[0][1]
    return first < -0.5 or int(first + 0.5) >= len(args)


def evaluate(tree, env):
    kind = tree[0]
    if kind == "num":
        return tree[1]
    if kind == "var":
        return env[tree[1]]
    if kind == "neg":
        return -evaluate(tree[1], env)
    if kind == "bin":
        a, b = evaluate(tree[2], env), evaluate(tree[3], env)
        if tree[1] == "/":
            return 0.0 if b == 0 else a / b
        if tree[1] == "^":
            return _fix(_checked(lambda: math.pow(a, b)))
        return _raw_binary(tree[1], a, b)
    return _fix(_library(tree[1], [evaluate(a, env) for a in tree[2]]))


def _close(got, want):
    if math.isnan(want) or math.isnan(got):
        return math.isnan(want) and math.isnan(got)
    if math.isinf(want) or math.isinf(got):
        return got == want
    return math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9)


inputs = st.lists(st.tuples(*[st.floats(-4, 4, allow_nan=False)] * 3), min_size=1, max_size=6)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=trees, points=inputs)
@example(tree=("call", "atan2", (("num", 0.0), ("call", "ceil", (("neg", ("num", 0.0)),)))),
         points=[(0.0, 0.0, 0.0)])              # ceil(-0) is -0, and atan2(0, -0) is pi
def test_compiled_equals_scalar_reference(tree, points):
    text = f"f(x, y, z) = {to_text(tree)};"
    ctx = CalContext(rayinit=False)
    ctx.load_text(text, filename="<random>")
    try:
        folded = fold(tree)
    except ConstantFailure:
        with pytest.raises(SceneError, match="constant"):
            ctx.compile_function("f")
        return
    columns = [np.array([p[i] for p in points]) for i in range(3)]
    got = ctx.call("f", columns)
    for k, point in enumerate(points):
        want = evaluate(folded, dict(zip(PARAMS, point)))
        assert _close(float(got[k]), want), (text, point, float(got[k]), want)
