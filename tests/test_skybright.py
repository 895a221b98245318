"""pyrad's cal/skybright.cal: the CIE sky distributions gensky's skyfunc refers to.

Truth is Radiance: rcalc evaluating Radiance's own skybright.cal at the same directions with the
same seven (or three) arguments. pyrad's file is checked twice: run by Radiance's rcalc (so the
text itself is right, whatever evaluates it) and run by pyrad's .cal compiler. pyrad's compiler
also has to run Radiance's skybright.cal, so a scene can use either file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import CAL

PYRAD_SKYBRIGHT = CAL / "skybright.cal"

# Argument sets as Radiance's gensky writes them (type, zenith, ground, F2, sun direction):
# gensky 11 15 14:21EST +s -g .25 -t 3.5 -a 40.7128 -o 74.006; -ang 35 15 +s; -ang 89 45 +s;
# -ang -5 20 +s; 3 21 +10.5 -i -y 2020; -ang 11 -70 +i; -ang 30 20 -c; -ang 40 10 -u.
SKIES = {
    "clear low sun": (1, 7.114, 12.12, 0.3314, -0.608527, -0.719941, 0.333736),
    "clear high sun": (1, 7.257, 16.81, 0.4437, -0.212012, -0.791240, 0.573576),
    "clear at 87": (1, 148.6, 37.99, 2.714, -0.037007, -0.037007, 0.998630),
    "clear sun set": (1, 1.199, 0.5044, 0.2692, -0.340719, -0.936117, -0.087156),
    "intermediate": (4, 21.03, 7.574, 0.9718, 0.382660, -0.557617, 0.736637),
    "intermediate low": (4, 6.028, 1.690, 1.266, 0.922428, -0.335736, 0.190809),
    "overcast": (2, 21.79, 3.389),
    "uniform": (3, 27.84, 5.567),
}


def directions() -> np.ndarray:
    """Random directions over the sphere plus the ones where the formulas change."""
    rng = np.random.default_rng(7)
    v = rng.normal(size=(400, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    special = [
        (0, 0, 1), (0, 0, -1), (1, 0, 0), (0, -1, 0),            # zenith, nadir, horizon
        (math.sqrt(1 - .01 ** 2), 0, .01),                          # gradation switch
        (math.sqrt(1 - .0101 ** 2), 0, .0101), (math.sqrt(1 - .0099 ** 2), 0, .0099),
        (0, math.sqrt(1 - .05 ** 2), -.05), (0, math.sqrt(1 - .3 ** 2), .3),
    ]
    # Towards and away from each sun (the indicatrix peak; acos of a rounded 1).
    for args in SKIES.values():
        if len(args) == 7:
            s = np.array(args[4:7]) / np.linalg.norm(args[4:7])
            special += [tuple(s), tuple(-s)]
    return np.vstack([v, np.array(special, dtype=float)])


DIRS = directions()


def _dir_input() -> bytes:
    return "".join(f"{x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in DIRS.tolist()).encode()


def rcalc_radiance_skybright(radiance, args) -> np.ndarray:
    """Radiance's rcalc on Radiance's skybright.cal (A1.. are rayinit.cal's arg(1)..)."""
    defs = "".join(f"A{k}={float(v)!r};" for k, v in enumerate(args, start=1))
    out = radiance.run("rcalc", "-f", radiance.libdir / "rayinit.cal",
                       "-f", radiance.libdir / "skybright.cal",
                       "-e", "Dx=$1;Dy=$2;Dz=$3;" + defs, "-e", "$1=skybr",
                       input=_dir_input()).stdout
    return np.array(out.split(), dtype=float)


def rcalc_pyrad_skybright(radiance, args) -> np.ndarray:
    """Radiance's rcalc on pyrad's skybright.cal, with arg(n) supplied by a select()."""
    defs = "".join(f"ARG{k}={float(v)!r};" for k, v in enumerate(args, start=1))
    arg = "arg(n)=select(n," + ",".join(f"ARG{k}" for k in range(1, len(args) + 1)) + ");"
    out = radiance.run("rcalc", "-f", PYRAD_SKYBRIGHT,
                       "-e", "Dx=$1;Dy=$2;Dz=$3;" + defs + arg, "-e", "$1=skybr",
                       input=_dir_input()).stdout
    return np.array(out.split(), dtype=float)


def pyrad_eval(path, args, rayinit: bool = True) -> np.ndarray:
    cal = pytest.importorskip("pyrad.cal")
    context_class = getattr(cal, "CalContext", None)
    if context_class is None:  # pyrad.cal's __init__ may not export it yet
        context_class = getattr(pytest.importorskip("pyrad.cal.context"), "CalContext", None)
    if context_class is None:
        pytest.skip("pyrad.cal.CalContext not written yet")
    ctx = context_class(rayinit=rayinit)
    ctx.load_file(str(path))
    value = ctx.value("skybr", {"Dx": DIRS[:, 0], "Dy": DIRS[:, 1], "Dz": DIRS[:, 2],
                                "args": tuple(float(a) for a in args)})
    return np.broadcast_to(np.asarray(value, dtype=float), DIRS[:, 0].shape)


def assert_close(ours, truth, rel=2e-7):
    # rcalc prints 9 significant digits.
    assert ours.shape == truth.shape
    bad = np.abs(ours - truth) > rel * np.abs(truth) + 1e-12
    assert not bad.any(), (f"{bad.sum()} directions differ, e.g. {DIRS[bad][:3]}: "
                           f"{ours[bad][:3]} vs {truth[bad][:3]}")


@pytest.mark.oracle
@pytest.mark.parametrize("sky", SKIES)
def test_pyrad_file_under_rcalc_matches_radiance_file(radiance, sky):
    args = SKIES[sky]
    assert_close(rcalc_pyrad_skybright(radiance, args), rcalc_radiance_skybright(radiance, args))


@pytest.mark.oracle
@pytest.mark.parametrize("sky", SKIES)
def test_pyrad_compiler_on_pyrad_file_matches_radiance(radiance, sky):
    args = SKIES[sky]
    # pyrad's file needs nothing from rayinit.cal, so it is checked on its own here ...
    assert_close(pyrad_eval(PYRAD_SKYBRIGHT, args, rayinit=False),
                 rcalc_radiance_skybright(radiance, args), rel=1e-6)


@pytest.mark.oracle
@pytest.mark.parametrize("sky", ["clear low sun", "overcast"])
def test_pyrad_compiler_on_pyrad_file_after_rayinit(radiance, sky):
    # ... and as a renderer loads it, after rayinit.cal.
    args = SKIES[sky]
    assert_close(pyrad_eval(PYRAD_SKYBRIGHT, args), rcalc_radiance_skybright(radiance, args),
                 rel=1e-6)


# Radiance's file reads A5..A7 inside select() branches an overcast or uniform sky (three
# arguments) never takes; calcomp evaluates only the chosen branch, and so must pyrad.
_RADIANCE_FILE_SKIES = list(SKIES)


@pytest.mark.oracle
@pytest.mark.parametrize("sky", _RADIANCE_FILE_SKIES)
def test_pyrad_compiler_on_radiance_file_matches_radiance(radiance, sky):
    args = SKIES[sky]
    assert_close(pyrad_eval(radiance.libdir / "skybright.cal", args),
                 rcalc_radiance_skybright(radiance, args), rel=1e-6)


# ---- documented values at known directions (analytic; evaluated by rcalc and by pyrad) ------

def _blend(sky_value, ground, dz):
    w = (dz + 1.01) ** 20
    return (w * sky_value + ground) / (w + 1)


@pytest.fixture(params=["rcalc", "pyrad"])
def evaluate(request):
    """skybr of pyrad's file at DIRS, by Radiance's rcalc or by pyrad's compiler."""
    if request.param == "rcalc":
        radiance = request.getfixturevalue("radiance")
        return lambda args: rcalc_pyrad_skybright(radiance, args)
    return lambda args: pyrad_eval(PYRAD_SKYBRIGHT, args, rayinit=False)


def _at(direction) -> int:
    return int(np.argmin(np.linalg.norm(DIRS - np.array(direction, dtype=float), axis=1)))


def test_zenith_is_the_zenith_brightness(evaluate):
    """Each distribution is normalised to its zenith value A2 (clear: F2 carries 0.274 for
    1 - exp(-0.32) = 0.27385, so the zenith is A2 to 0.06%)."""
    zenith = _at((0, 0, 1))
    for name in ("clear low sun", "clear high sun", "clear at 87", "overcast", "uniform"):
        args = SKIES[name]
        assert evaluate(args)[zenith] == pytest.approx(args[1], rel=1e-3), name


def test_nadir_is_the_ground_brightness(evaluate):
    nadir = _at((0, 0, -1))
    for args in SKIES.values():
        assert evaluate(args)[nadir] == pytest.approx(args[2], rel=1e-12)


def test_overcast_is_moon_spencer(evaluate):
    """CIE overcast: L = Lz (1 + 2 sin(altitude)) / 3 above the horizon, blended below."""
    type_, zenith, ground = SKIES["overcast"]
    dz = DIRS[:, 2]
    expected = _blend(zenith * (1 + 2 * dz) / 3, ground, dz)
    np.testing.assert_allclose(evaluate(SKIES["overcast"]), expected, rtol=2e-7)


def test_uniform_is_constant_above(evaluate):
    args = SKIES["uniform"]
    dz = DIRS[:, 2]
    np.testing.assert_allclose(evaluate(args), _blend(args[1], args[2], dz), rtol=2e-7)


def test_clear_sky_follows_cie_formula(evaluate):
    """CIE clear sky: Lz f(gamma) phi(z) / F2 with f the indicatrix and phi the gradation."""
    args = SKIES["clear high sun"]
    sun = np.array(args[4:7])
    cos_g = np.clip(DIRS @ sun, -1, 1)
    gamma = np.arccos(cos_g)
    dz = DIRS[:, 2]
    with np.errstate(divide="ignore", over="ignore"):
        phi = np.where(dz > .01, 1 - np.exp(-.32 / np.where(dz > .01, dz, 1)), 1.0)
    f = .91 + 10 * np.exp(-3 * gamma) + .45 * cos_g ** 2
    expected = _blend(args[1] * f * phi / args[3], args[2], dz)
    np.testing.assert_allclose(evaluate(args), expected, rtol=2e-7)
    # and the sky is brightest towards the sun
    above = dz > 0.05
    values = evaluate(args)
    assert np.argmax(np.where(above, values, -1)) == _at(tuple(sun / np.linalg.norm(sun)))
