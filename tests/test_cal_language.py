"""The .cal language: syntax, calcomp's semantics, errors with file:line, the public API, and
angmap.cal against its formula."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrad.cal import CalContext, RayEnv
from pyrad.errors import SceneError


def ctx_with(text: str, rayinit: bool = True) -> CalContext:
    ctx = CalContext(rayinit=rayinit)
    ctx.load_text(text, filename="t.cal")
    return ctx


@pytest.mark.parametrize("text, expected", [
    ("a = -2^2;", 4.0),                 # calexpr.c: unary minus applies to the primary
    ("a = 2^3^2;", 512.0),              # ^ is right associative
    ("a = 2^-1;", 0.5),
    ("a = 10 - 4 - 3;", 3.0),           # + - left associative
    ("a = 12 / 3 / 2;", 2.0),
    ("a = 1 + 2 * 3 ^ 2;", 19.0),
    ("a = +3;", 3.0),
    ("a = 1. + .5 + 1e1 + 2.5E-1;", 11.75),
    ("a = b.c`x * 2; b.c`x = 4;", 8.0),  # names with dots and context marks
    ("a { outer { nested } still comment } = 7;", 7.0),
    ("a = 1;;; b = 2", 1.0),            # empty statements, last ';' optional
    ("a : 3; a = 5;", 5.0),             # later definition wins
    ("a = x/y; x = 1; y = 0;", 0.0),   # division by zero gives 0
    ("a = sqrt(m) + log(z) + acos(2*p) + exp(1000*p); m = -1; z = 0; p = 1;", 0.0),  # domain
    ("a = m^(1/3) + z^(0-1); m = -8; z = 0;", 0.0),             # illegal power gives 0
    ("a = select(0, 4, 5, 6) + select(2, 4, 5, 6);", 8.0),
    ("a = if(0, 1, 2) + if(1e-9, 10, 20);", 12.0),             # cond > 0 is true
    ("a = max(1, 7, 3) - min(4, 2, 9);", 5.0),
    ("a = x * 0; x = 1e308 * 10;", 0.0),                        # e*0 folds to 0 (calexpr.c)
])
def test_values(text, expected):
    assert float(ctx_with(text).value("a")) == pytest.approx(expected, abs=1e-12)


def test_rayinit_constants_and_helpers():
    ctx = CalContext()
    assert float(ctx.value("PI")) == math.pi
    assert float(ctx.value("DEGREE")) == math.pi / 180
    assert ctx.call("abs", [-3.0]) == 3.0
    assert ctx.call("hermite", [1, 2, 0, 0, 0.5]) == 1.5
    assert ctx.call("bezier", [0, 1, 1, 0, 0.5]) == pytest.approx(0.75)
    assert ctx.call("linterp", [0.25, 4, 8]) == 5.0
    assert ctx.call("mod", [7, 3]) == 1.0 and ctx.call("frac", [-0.25]) == 0.75
    assert ctx.call("and", [1, -1]) == -1 and ctx.call("or", [-1, 2]) == 2
    np.testing.assert_allclose(ctx.call("nrand", [np.arange(2000.0)]).std(), 1.0, atol=0.1)


def test_functions_as_arguments():
    ctx = ctx_with("g(h, x) = h(x) * 2; k = g(sin, 0.5); d = dot(D, N); "
                   "c = cross(3, D, N); twice(f, x) = g(f, x);")
    assert float(ctx.value("k")) == pytest.approx(2 * math.sin(0.5))
    env = {"Dx": 1, "Dy": 2, "Dz": 3, "Nx": np.array([0.0, 1.0]), "Ny": 1, "Nz": 0}
    np.testing.assert_allclose(ctx.value("d", env), [2.0, 3.0])
    np.testing.assert_allclose(ctx.value("c", env), [1.0, -1.0])


def test_recursion_stops_per_element():
    ctx = ctx_with("fact(n) = if(n - 1.5, n * fact(n - 1), 1);")
    np.testing.assert_array_equal(ctx.call("fact", [np.array([1.0, 3, 5, 10])]),
                                  [1, 6, 120, 3628800])
    deep = ctx_with("f(n) = if(n, f(n + 1), 0);")  # never ends: a clean error, not a crash
    with pytest.raises(SceneError, match="recursion"):
        deep.call("f", [1.0])


def test_arguments_and_args_env():
    ctx = CalContext()
    env = RayEnv({"Dx": np.zeros(3)}, args=(2.0, 5.0, np.array([1.0, 2.0, 3.0])))
    np.testing.assert_array_equal(ctx.value("AC", env), [3, 3, 3])
    np.testing.assert_array_equal(ctx.value("A3", env), [1, 2, 3])
    assert float(ctx.value("A2", {"args": (2.0, 5.0)})) == 5.0
    with pytest.raises(SceneError, match="missing real argument 4"):
        ctx.value("A4", {"args": (1, 2, 3)})


def test_channels_are_ray_variables():
    ctx = ctx_with("a = $1 + $10 * $27;")
    assert float(ctx.value("a", {"Dx": 1, "T": 2, "Lv": 3})) == 7.0


def test_broadcast_shapes_and_dtype():
    ctx = ctx_with("a = Dx + Dy;")
    out = ctx.value("a", {"Dx": np.ones((2, 1)), "Dy": np.arange(3)})
    assert out.shape == (2, 3) and out.dtype == np.float64
    out = ctx.call("sq", [np.arange(4).reshape(2, 2)])
    np.testing.assert_array_equal(out, [[0, 1], [4, 9]])
    assert ctx_with("b = 3;").value("b").shape == ()


def test_defines_and_compile_reuse():
    ctx = ctx_with("u = Dx * 2;")
    assert ctx.defines("u") and ctx.defines("sin") and ctx.defines("turbulence")
    assert not ctx.defines("nonesuch")
    f = ctx.compile("u")
    np.testing.assert_array_equal(f({"Dx": np.array([1.0, 2.0])}), [2, 4])
    np.testing.assert_array_equal(f({"Dx": 5.0}), 10)


# -- errors ------------------------------------------------------------------------------------


def _error(text, name="a", call=False):
    ctx = CalContext()
    with pytest.raises(SceneError) as info:
        ctx.load_text(text, filename="bad.cal")
        if call:
            ctx.call(name, [1.0])
        else:
            ctx.value(name)
    return info.value


def test_unknown_variable_names_file_and_line():
    err = _error("b = 1;\n\na = b + nosuch * 2;\n")
    assert (err.file, err.line) == ("bad.cal", 3) and "undefined variable nosuch" in str(err)
    assert str(err).startswith("bad.cal:3:")


def test_unknown_function_found_at_compile_not_per_ray():
    ctx = CalContext()
    ctx.load_text("a = if(Dx, 1, frob(Dx));\n", filename="bad.cal")
    with pytest.raises(SceneError, match=r"bad.cal:1: undefined function frob"):
        ctx.compile("a")          # no ray evaluated yet


def test_syntax_errors():
    err = _error("a = 1;\nb = (2 + ;\n")
    assert (err.file, err.line) == ("bad.cal", 2) and "expected" in str(err)
    err = _error("a = 1 b = 2;")
    assert err.line == 1 and "';'" in str(err)
    err = _error("a = - -2;")
    assert err.line == 1


def test_unterminated_comment():
    err = _error("a = 1;\n{ open { nested }\n b = 2;\n")
    assert (err.file, err.line) == ("bad.cal", 2) and "'}'" in str(err)


def test_constant_expression_errors_like_calcomp():
    assert "divide by zero constant" in str(_error("a = Dx / 0;"))
    assert "bad constant expression" in str(_error("a = sqrt(-1 - 1) * Dx;"))
    assert "constant expression" in str(_error("c : Dx * 2; a = c + 1;"))


def test_wrong_use_of_names():
    assert "too few arguments" in str(_error("f(x, y) = x + y; a = f(1);"))
    assert "used as a variable" in str(_error("f(x) = x; a = f + 1;"))
    assert "cannot find function file" in str(pytest.raises(
        SceneError, CalContext().load_file, "no_such_file.cal").value)


# -- angmap.cal ----------------------------------------------------------------------------------


def _angmap_formula(dx, dy, dz):
    d = np.hypot(dx, dy)
    r = np.where(d > 0, 0.159154943 * np.arccos(dz) / np.where(d > 0, d, 1), 0)
    return 0.5 + dx * r, 0.5 + dy * r


def test_angmap_known_directions_and_formula():
    ctx = CalContext()
    ctx.load_file("angmap.cal")
    dirs = np.array([[0, 0, -1], [0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0.6, 0, -0.8]])
    env = {"Dx": dirs[:, 0], "Dy": dirs[:, 1], "Dz": dirs[:, 2]}
    u, v = ctx.value("u", env), ctx.value("v", env)
    # +z (backward) maps to the centre; sideways directions to radius 1/4; -z forward to 1/2
    np.testing.assert_allclose(u[:5], [0.5, 0.5, 0.75, 0.5, 0.25], atol=1e-8)
    np.testing.assert_allclose(v[:5], [0.5, 0.5, 0.5, 0.75, 0.5], atol=1e-8)
    eu, ev = _angmap_formula(*dirs.T)
    np.testing.assert_allclose(u, eu, rtol=1e-15)
    np.testing.assert_allclose(v, ev, rtol=1e-15)


def test_angmap_million_directions():
    ctx = CalContext()
    ctx.load_file("angmap.cal")
    rng = np.random.default_rng(3)
    d = rng.normal(size=(3, 1_000_000))
    d /= np.linalg.norm(d, axis=0)
    env = {"Dx": d[0], "Dy": d[1], "Dz": d[2]}
    fu, fv = ctx.compile("u"), ctx.compile("v")
    u, v = fu(env), fv(env)
    eu, ev = _angmap_formula(*d)
    np.testing.assert_allclose(u, eu, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, ev, rtol=0, atol=1e-15)
