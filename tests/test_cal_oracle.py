"""pyrad's .cal compiler against Radiance itself: rcalc for the calcomp language and library,
rtrace (a source whose brightness is a .cal pattern) for the renderer-only functions noise3,
noise3x/y/z, fnoise3 and for angmap.cal evaluated on real ray directions."""

from __future__ import annotations

import numpy as np
import pytest

from pyrad.cal import CalContext

pytestmark = pytest.mark.oracle

RNG = np.random.default_rng(20240611)
POINTS = np.concatenate([RNG.uniform(-3, 3, size=(40, 3)),
                         np.array([[0, 0, 0], [1, -1, 2], [-1, -2, -3], [0.5, 0.25, 1e-3],
                                   [2.5, 0, -0.5]])])

# Expressions of x, y, z kept inside the library's domains (pyradiance's Radiance build does not
# apply calcomp's NaN -> 0 rule, so domain errors are checked separately, analytically).
EXPRESSIONS = [
    "x + y*z - x/3",
    "x^2 + 2^y - (z*z)^0.5",
    "-x^2",                              # unary minus binds tighter than ^: (-x)^2
    "2^-y",
    "abs1(y)^2^0.5",                     # right associative
    "x/y/z - x/(y*z)",
    "sin(x)*cos(y) + tan(z/4)",
    "asin(x/4) + acos(y/4) + atan(z)",
    "atan2(y, x) + atan2(-z, y)",
    "floor(x*2) + ceil(y*3)",
    "exp(x) + log(y*y + 1) + log10(z*z + 2)",
    "sqrt(x*x + y*y)",
    "if(x, y, z)",
    "if(x - y, if(z, 1, 2), 3)",
    "select(floor(abs1(x)) , 10, 20, 30) + select(0, 1, 2, 3, 4)",
    "max(x, y, z) - min(x, y, z, 0.5)",
    "max(x) + min(y)",
    "rand(x) + rand(y*1000)",
    "1e-3*x + .5 + 2. + 1.5E+1",
]

# select() index needs |x| < 3; rcalc has no abs, so define it in both
PRELUDE = "abs1(v) = if(v, v, -v);"


def _rcalc(radiance, definition_text: str, points: np.ndarray) -> np.ndarray:
    text = "".join("%.17g %.17g %.17g\n" % tuple(p) for p in points).encode()
    result = radiance.run("rcalc", "-od", "-e", definition_text, "-e",
                          "$1=f($1,$2,$3)", input=text)
    return np.frombuffer(result.stdout, dtype=np.float64)


@pytest.mark.parametrize("expression", EXPRESSIONS)
def test_expression_matches_rcalc(radiance, expression):
    definition = f"{PRELUDE} f(x,y,z) = {expression};"
    expected = _rcalc(radiance, definition, POINTS)
    ctx = CalContext(rayinit=False)
    ctx.load_text(definition, filename="<test>")
    got = ctx.call("f", [POINTS[:, 0], POINTS[:, 1], POINTS[:, 2]])
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13)


def test_rcalc_division_by_zero_is_zero(radiance):
    points = np.array([[1.0, 0.0, 2.0], [3.0, 0.0, -1.0], [2.0, 4.0, 1.0]])
    definition = "f(x,y,z) = x/y + z;"
    expected = _rcalc(radiance, definition, points)
    ctx = CalContext(rayinit=False)
    ctx.load_text(definition)
    np.testing.assert_allclose(ctx.call("f", list(points.T)), expected, rtol=1e-14)
    np.testing.assert_array_equal(expected, [2.0, -1.0, 1.5])


def test_select_out_of_range_is_zero_like_rcalc(radiance):
    points = np.array([[3.6, 0, 0], [-1.0, 0, 0], [2.4, 0, 0], [-0.4, 0, 0]])
    definition = "f(x,y,z) = select(x, 5, 6, 7);"
    expected = _rcalc(radiance, definition, points)
    ctx = CalContext(rayinit=False)
    ctx.load_text(definition)
    np.testing.assert_array_equal(ctx.call("f", list(points.T)), expected)


def _rtrace_pattern(radiance, tmp_path, cal_text: str, directions: np.ndarray) -> np.ndarray:
    """Radiance's value of the .cal variable ``val`` for rays in ``directions``: a distant
    source with a brightfunc pattern of value val, seen directly (radiance = val)."""
    (tmp_path / "f.cal").write_text(cal_text)
    (tmp_path / "s.rad").write_text("void brightfunc pat 2 val f.cal 0 0\n"
                                    "pat glow g 0 0 4 1 1 1 0\n"
                                    "g source sky 0 0 4 0 0 1 360\n")
    octree = radiance.run("oconv", "s.rad", cwd=tmp_path).stdout
    (tmp_path / "s.oct").write_bytes(octree)
    rays = "".join("0 0 0 %.17g %.17g %.17g\n" % tuple(d) for d in directions).encode()
    result = radiance.run("rtrace", "-h", "-w", "-ov", "-fad", "s.oct", input=rays,
                          cwd=tmp_path)
    return np.frombuffer(result.stdout, dtype=np.float64).reshape(-1, 3)[:, 0]


def _unit_directions(count: int) -> np.ndarray:
    d = RNG.normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


# Radiance carries colours in single precision: compare to ~1e-6 of the value scale.
@pytest.mark.parametrize("function", ["noise3", "noise3x", "noise3y", "noise3z", "fnoise3"])
def test_noise_matches_rtrace(radiance, tmp_path, function):
    directions = _unit_directions(200)
    cal = f"val = {function}(Dx*7.3 + 1.1, Dy*5.1 - 0.3, Dz*3.7 + 2);\n"
    expected = _rtrace_pattern(radiance, tmp_path, cal, directions)
    ctx = CalContext()
    ctx.load_text(cal, filename="f.cal")
    got = ctx.value("val", {"Dx": directions[:, 0], "Dy": directions[:, 1],
                            "Dz": directions[:, 2]})
    scale = max(1.0, np.abs(expected).max())
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-6 * scale)
    assert np.ptp(expected) > 0.1      # the test sees real variation, not a constant


def test_turbulence_and_rayinit_matches_rtrace(radiance, tmp_path):
    directions = _unit_directions(100)
    cal = ("val = turbulence(Dx*9, Dy*9, Dz*9, 0.05) + hermite(1, 2, 0.5, -0.5, Dx*Dx) "
           "+ bound(-0.2, Dy, 0.2) + sgn(Dz) + frac(Dx*10) + mod(Dy*7, 0.3) + tri(Dz*5, 1);\n")
    expected = _rtrace_pattern(radiance, tmp_path, cal, directions)
    ctx = CalContext()
    ctx.load_text(cal, filename="f.cal")
    got = ctx.value("val", {"Dx": directions[:, 0], "Dy": directions[:, 1],
                            "Dz": directions[:, 2]})
    np.testing.assert_allclose(got, expected, rtol=2e-6, atol=2e-6)


def test_angmap_matches_rtrace(radiance, tmp_path):
    directions = np.concatenate([_unit_directions(100),
                                 [[0, 0, -1], [1, 0, 0], [0, 1, 0], [0.6, -0.8, 0]]])
    angmap = (pytest.importorskip("pathlib").Path(__file__).parent.parent / "cal" /
              "angmap.cal").read_text()
    for name in ("u", "v"):
        expected = _rtrace_pattern(radiance, tmp_path, angmap + f"\nval = {name};\n",
                                   directions)
        ctx = CalContext()
        ctx.load_file("angmap.cal")
        got = ctx.value(name, {"Dx": directions[:, 0], "Dy": directions[:, 1],
                               "Dz": directions[:, 2]})
        np.testing.assert_allclose(got, expected, rtol=0, atol=2e-7)
