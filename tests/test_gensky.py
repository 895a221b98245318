"""gensky: pyrad's skies against Radiance's gensky, number by number.

Radiance prints reals with few digits (%.2e, %f, comments with %.1f / %.2f). pyrad prints more;
each pyrad number must lie within half a unit of Radiance's last printed digit (plus a hair for
rounding at a boundary), i.e. the value Radiance computed, to every digit it shows.
"""

from __future__ import annotations

import math
import random
import re
import shlex

import pytest

from pyrad.cli import run_command
from pyrad.commands import gensky as gensky_command
from pyrad.generators.gensky import compute_sky, generate, parse_gensky_args
from pyrad.generators import solar
from pyrad.errors import UsageError

from conftest import run_pyrad
from radtext import parse_rad

# ---- comparing outputs ---------------------------------------------------------------------


def printed_half_unit(token: str) -> float:
    """Half a unit in the last digit of a number as printed ('5.095e+06' -> 500)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def real_tokens(text: str) -> list[list[str]]:
    """The real-argument tokens of each primitive, as printed (comments skipped)."""
    words = shlex.split("\n".join(l for l in text.splitlines() if not l.lstrip().startswith("#")))
    out, i = [], 0
    while i < len(words):
        i += 3
        for kind in range(3):
            n = int(words[i])
            if kind == 2:
                out.append(words[i + 1:i + 1 + n])
            i += 1 + n
    return out


def comment_numbers(text: str) -> dict[str, list[str]]:
    """'# Label: n n' comment lines -> {label: [number tokens]}."""
    found = {}
    for line in text.splitlines():
        m = re.match(r"#\s*([A-Za-z ]+):\s*(.*)$", line)
        if m:
            found[m.group(1).strip()] = m.group(2).split()
    return found


def assert_matches_radiance(ours: str, theirs: str) -> None:
    ours_recs, theirs_recs = parse_rad(ours), parse_rad(theirs)
    assert [(r.modifier, r.type, r.name, r.strings) for r in ours_recs] == \
        [(r.modifier, r.type, r.name, r.strings) for r in theirs_recs]
    for rec, expected_tokens in zip(ours_recs, real_tokens(theirs)):
        assert len(rec.reals) == len(expected_tokens), (rec, expected_tokens)
        for value, token in zip(rec.reals, expected_tokens):
            tol = printed_half_unit(token) * 1.001 + 1e-12
            assert abs(value - float(token)) <= tol, \
                f"{rec.type} {rec.name}: {value!r} vs Radiance {token}"
    ours_c, theirs_c = comment_numbers(ours), comment_numbers(theirs)
    assert ours_c.keys() == theirs_c.keys(), (ours_c, theirs_c)
    for label, tokens in theirs_c.items():
        for mine, token in zip(ours_c[label], tokens, strict=True):
            # Both sides are rounded here: allow one unit of the last digit.
            assert abs(float(mine) - float(token)) <= 2 * printed_half_unit(token) * 1.001, \
                f"# {label}: {mine} vs Radiance {token}"


def pyrad_gensky(args: list[str], capsys) -> tuple[str, str]:
    capsys.readouterr()
    assert gensky_command.main(args) == 0
    captured = capsys.readouterr()
    return captured.out, captured.err


def radiance_gensky(radiance, args: list[str]):
    result = radiance.run("gensky", *args)
    return result.stdout.decode(), result.stderr.decode()


BRIEF_CASE = "11 15 14:21EST +s -g .25 -t 3.5 -a 40.7128 -o 74.006"

ANGLE_CASES = [
    "-ang 45 30 +s", "-ang 23 -40 -s", "-ang 30 20 -c", "-ang 50 -60 +i", "-ang 50 -60 -i",
    "-ang 40 10 -u", "-ang 5 170 +s -t 6", "-ang 70 -120 +i -g .4", "-ang 12 90 -c -g 0",
    "-ang 89 45 +s",   # clear sky: sun lowered to 87 degrees, with a warning
    "-ang 88 0 -c",    # overcast: no limit
    "-ang -10 0 +s",   # below the horizon: no sun
    "-ang -10 0 -c", "-ang -2 30 +i", "-ang 0 0 +s",
]

DATE_CASES = [
    "7 4 14:30EDT +s -a 42 -o 89",                 # the man page's example
    "6 21 12 -a 60 -o 0 -m 120",                   # meridian far from longitude: warning
    "12 21 +9.5 -a -33.9 -o -151.2",               # solar time, southern hemisphere
    "3 21 10:30CET -a 48.1 -o -11.6 -y 2021",      # Michalsky's algorithm
    "2 29 16 -y 2024 -a 35 -o 139 -m -135 -i",     # leap day, -m
    "9 1 8 +i -a 51.5 -o 0.1 -m 0",
    "1 10 7:45PST -c -a 34 -o 118",
    "4 1 9:15jst -a 35.7 -o -139.7 -u",            # zone names are case-insensitive
    "8 15 17.25NZST -a -41.3 -o -174.8 +s",
    "6 21 +12 -a 23.44 +s",                        # sun overhead at the tropic: 87 degree limit
    "10 31 23:59 +s",                              # night, Radiance's default site
    "5 5 6:05BST -a 51.5 -o 0.1 -y 1999 -s",
]

OPTION_CASES = [
    "-ang 35 15 +s -b 20", "-ang 35 15 +s -B 100", "-ang 35 15 +s -r 5e6",
    "-ang 35 15 +s -R 600", "-ang 35 15 +s -r 0", "-ang 35 15 -c -B 120",
    "-ang 35 15 +i -R 300 -t 5", "-ang 60 0 +i -b 30", "-ang 20 -70 -i -B 80 -R 400",
    "-ang 30 0 -u -b 15 -g .1", "-ang 30 0 +s +c",  # the last sky type wins
    "3 3 15 +s -B 90 -R 500 -a 45 -o 90 -m 90 -t 4",
    "3 3 15EST -m 120 -a 45 -o 75",                 # zone on the time overrides -m
]


@pytest.mark.oracle
@pytest.mark.parametrize("args", [BRIEF_CASE, *ANGLE_CASES, *DATE_CASES, *OPTION_CASES])
def test_matches_radiance(radiance, capsys, args):
    argv = args.split()
    ours, _ = pyrad_gensky(argv, capsys)
    theirs, _ = radiance_gensky(radiance, argv)
    assert_matches_radiance(ours, theirs)


@pytest.mark.oracle
def test_brief_case_numbers(radiance, capsys):
    """The headline case, with its sun and sky spelled out (values from Radiance 6)."""
    ours, _ = pyrad_gensky(BRIEF_CASE.split(), capsys)
    recs = parse_rad(ours)
    assert [r.type for r in recs] == ["light", "source", "brightfunc"]
    assert recs[0].reals[0] == pytest.approx(5.095e6, rel=1e-3)
    assert recs[2].reals[:4] == pytest.approx([1, 7.114, 12.12, 0.3314], rel=1e-3)
    assert ours.splitlines()[0] == "# gensky " + BRIEF_CASE
    assert "# Solar altitude and azimuth: 19.5 40.2" in ours.splitlines()
    theirs, _ = radiance_gensky(radiance, BRIEF_CASE.split())
    assert_matches_radiance(ours, theirs)


@pytest.mark.oracle
def test_random_dates_and_sites(radiance, capsys):
    """Seeded random dates, times, sites, sky types and options."""
    rng = random.Random(20240611)
    zones = ["", "EST", "PST", "CET", "GMT", "JST", "IST", "NZDT", "MDT"]
    skies = ["+s", "-s", "+i", "-i", "-c", "-u"]
    for _ in range(40):
        time = f"{rng.randint(0, 23)}:{rng.randint(0, 59):02d}"
        if rng.random() < 0.2:
            time = "+" + time
        elif rng.random() < 0.5:
            time += rng.choice(zones)
        args = [str(rng.randint(1, 12)), str(rng.randint(1, 28)), time, rng.choice(skies),
                "-a", f"{rng.uniform(-70, 70):.3f}", "-o", f"{rng.uniform(-180, 180):.3f}",
                "-m", str(rng.choice([-135, -15, 0, 75, 120])),
                "-t", f"{rng.uniform(1.5, 8):.2f}", "-g", f"{rng.uniform(0, .6):.2f}"]
        if rng.random() < 0.3:
            args += ["-y", str(rng.randint(1950, 2050))]
        ours, _ = pyrad_gensky(args, capsys)
        theirs, _ = radiance_gensky(radiance, args)
        assert_matches_radiance(ours, theirs)


@pytest.mark.oracle
@pytest.mark.parametrize("args, message", [
    ("6 21 12 -a 60 -o 0 -m 120", "-8.0 hours btwn. standard meridian and longitude"),
    ("-ang 89 45 +s", "sun too close to zenith, reducing altitude to 87 degrees"),
    ("3 3 12 -y 1900", "year should be in range 1950-2050"),
])
def test_warnings_like_radiance(radiance, capsys, args, message):
    _, ours = pyrad_gensky(args.split(), capsys)
    _, theirs = radiance_gensky(radiance, args.split())
    assert message in theirs
    assert message in ours


def test_zenith_warning_also_in_output(capsys):
    out, _ = pyrad_gensky(["-ang", "89", "45", "+s"], capsys)
    assert "# warning - sun too close to zenith, reducing altitude to 87 degrees" in out
    sun = [r for r in parse_rad(out) if r.type == "source"][0]
    assert math.degrees(math.asin(sun.reals[2])) == pytest.approx(87.0)


def test_sun_below_horizon_is_reported(capsys):
    out, err = pyrad_gensky(["-ang", "-10", "0", "+s"], capsys)
    assert [r.type for r in parse_rad(out)] == ["brightfunc"]
    assert "below the horizon" in err


@pytest.mark.oracle
@pytest.mark.parametrize("args", [
    "13 1 12", "0 1 12", "1 32 12", "1 0 12", "6 21 12XST", "6 21 +12EST", "6 21 12:30+1",
    "6 21 12 -q", "6 21", "-ang 30", "6 21 12 bogus",
])
def test_bad_input_rejected_like_radiance(radiance, capsys, args):
    theirs = radiance.run("gensky", *args.split(), check=False)
    assert theirs.returncode != 0
    capsys.readouterr()
    status = run_command("gensky", args.split())
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""
    assert captured.err.startswith("pyrad gensky: error: ")
    assert "Traceback" not in captured.err


@pytest.mark.parametrize("args, needle", [
    ("6 21 12 -t", "-t needs a value"), ("6 21 12 -t abc", "-t expects a number"),
    ("6 21 12 -sun", "-sun"), ("6 21 12:30 -a nan", "-a"), ("x 21 12", "month"),
    ("6 21 12XST", "unknown time zone"), ("6 21 +12EST", "bad time format"),
])
def test_error_messages_name_the_problem(capsys, args, needle):
    capsys.readouterr()
    assert run_command("gensky", args.split()) == 2
    assert needle in capsys.readouterr().err


def test_overflowing_values_are_an_error_not_inf(capsys):
    capsys.readouterr()
    assert run_command("gensky", ["-ang", "0.0001", "0", "+s", "-R", "1e308"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "overflow" in captured.err


@pytest.mark.oracle
def test_defaults_like_radiance(radiance, capsys):
    ours, _ = pyrad_gensky(["-defaults"], capsys)
    theirs, _ = radiance_gensky(radiance, ["-defaults"])
    assert [l.split("#")[0].split() for l in ours.splitlines()] == \
        [l.split("#")[0].split() for l in theirs.splitlines()]


def test_generate_gives_the_printed_primitives(capsys):
    args = "7 4 14:30EDT +s -a 42 -o 89".split()
    out, _ = pyrad_gensky(args, capsys)
    prims = generate(args, None)
    printed = parse_rad(out)
    assert [(p.modifier, p.type, p.name) for p in prims] == \
        [(r.modifier, r.type, r.name) for r in printed]
    for p, r in zip(prims, printed):
        assert p.reals == pytest.approx(r.reals, rel=1e-11)
    # The scene reader may hand over the program name too.
    assert generate(["gensky", *args]) == prims


@pytest.mark.oracle
def test_inline_gensky_in_a_scene(radiance):
    """The man page's sky scene: '!gensky' expands in the scene reader to Radiance's sky."""
    from pyrad.scene.reader import read_scene_text
    scene = ("!gensky 4 1 14 -a 42 -o 89\n\nskyfunc glow skyglow\n0\n0\n4 .99 .99 1.1 0\n"
             "\nskyglow source sky\n0\n0\n4 0 0 1 180\n")
    prims = read_scene_text(scene, "sky.rad")
    assert [p.name for p in prims] == ["solar", "sun", "skyfunc", "skyglow", "sky"]
    theirs = radiance_gensky(radiance, "4 1 14 -a 42 -o 89".split())[0]
    for prim, tokens in zip(prims, real_tokens(theirs)):
        for value, token in zip(prim.reals, tokens, strict=True):
            assert abs(value - float(token)) <= printed_half_unit(token) * 1.001 + 1e-12


def test_command_line_subprocess():
    result = run_pyrad("gensky", "-ang", "30", "20", "-c", check=True)
    text = result.stdout.decode()
    assert text.startswith("# gensky -ang 30 20 -c\n# Ground ambient level: 16.9\n")
    assert parse_rad(text)[0].reals[0] == 2.0


# ---- invariants that need no oracle ----------------------------------------------------------


def test_solar_noon_altitude_is_colatitude_plus_declination():
    """At solar noon the sun stands at 90 - latitude + declination, due south (azimuth 0)."""
    for lat in (-30.0, 0.0, 23.0, 51.5):
        for month, day in ((3, 21), (6, 21), (12, 21)):
            sky = compute_sky(parse_gensky_args([str(month), str(day), "+12", "-a", str(lat),
                                                 "-u"]))
            decl = solar.declination(solar.day_of_year(month, day))
            expected = 90.0 - abs(lat - math.degrees(decl))
            assert math.degrees(sky.altitude) == pytest.approx(expected, abs=1e-9)
            if lat > math.degrees(decl) + 1:
                assert math.degrees(sky.azimuth) == pytest.approx(0.0, abs=1e-9)


def test_sun_direction_is_a_unit_vector_west_of_south():
    sky = compute_sky(parse_gensky_args(["-ang", "30", "90"]))
    x, y, z = sky.sun_direction
    assert (x, y, z) == pytest.approx((-math.cos(math.radians(30)), 0.0,
                                       math.sin(math.radians(30))), abs=1e-12)


def test_ground_is_reflectance_times_horizontal_radiance():
    """Uniform sky of radiance L: horizontal irradiance pi*L, ground radiance rho*L."""
    sky = compute_sky(parse_gensky_args(["-ang", "40", "0", "-u", "-b", "10", "-g", ".3"]))
    assert sky.ground_brightness == pytest.approx(3.0)
    sky = compute_sky(parse_gensky_args(["-ang", "40", "0", "-u", "-B", "100", "-g", "1"]))
    assert sky.zenith_brightness == pytest.approx(100 / math.pi)


def test_solar_irradiance_option_sets_direct_horizontal_irradiance():
    sky = compute_sky(parse_gensky_args(["-ang", "30", "0", "+s", "-R", "600"]))
    assert sky.solar_radiance * 5.98e-5 * math.sin(math.radians(30)) == pytest.approx(600)


def test_time_forms():
    from pyrad.generators.gensky import parse_time
    assert parse_time("14:30") == (14.5, False, None)
    assert parse_time("14.25") == (14.25, False, None)
    assert parse_time("+9") == (9.0, True, None)
    assert parse_time("9:45EDT") == (9.75, False, 60.0)
    assert parse_time("12nzst") == (12.0, False, -180.0)
    for bad in ("+9PST", "9-1", "", "ab"):
        with pytest.raises(UsageError):
            parse_time(bad)
