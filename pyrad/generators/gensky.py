"""gensky: a CIE sky (clear, intermediate, overcast or uniform) as Radiance primitives.

The sky is a ``brightfunc skyfunc`` whose function ``skybr`` lives in skybright.cal, with the
same seven (or three) real arguments Radiance's gensky writes, so Radiance's skybright.cal and
pyrad's own can be used interchangeably:

    A1 sky type (1 clear, 2 overcast, 3 uniform, 4 intermediate)
    A2 zenith radiance, A3 ground radiance (W/sr/m2)
    A4 normalisation of the sky distribution, A5..A7 direction towards the sun (clear and
       intermediate skies only)

Clear and intermediate skies may also have a sun: ``void light solar`` and ``solar source
sun`` of 0.5 degrees. Axes: x east, y north, z zenith; azimuth is measured from south to west.

Radiances follow Radiance's conventions: zenith luminance formulas in kcd/m2 converted with the
luminous efficacy of daylight (203 lm/W for sky, 208 lm/W for the sun).

parse_gensky_args() reads gensky's command line; compute_sky() does the work.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from enum import IntEnum

from pyrad.diagnostics import warn
from pyrad.errors import PyradError, UsageError
from pyrad.generators import solar
from pyrad.options import expand_option_files, parse_float, parse_int, unknown_option
from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader

SKY_EFFICACY = 203.0   # lm/W, Radiance's D65 efficacy used for skylight
SUN_EFFICACY = 208.0   # lm/W, illuminant B, for direct sun
# Solid angle of the 0.5 degree solar disc, 2*pi*(1 - cos 0.25 deg): converts a horizontal
# direct irradiance (-R) to radiance, as Radiance 6 gensky does. Its older, rounder value is
# still what gensky uses for the sun's share of the ground's brightness.
SUN_SOLID_ANGLE = 5.98e-5  # sr
SUN_SOLID_ANGLE_GROUND = 6e-5  # sr
MAX_SUN_ALTITUDE = 87.0 * solar.DEGREE  # the clear-sky formula is singular at the zenith


class SkyType(IntEnum):
    CLEAR = 1
    OVERCAST = 2
    UNIFORM = 3
    INTERMEDIATE = 4

    @property
    def is_overcast(self) -> bool:
        """Overcast and uniform skies have no sun and no sun-dependent distribution."""
        return self in (SkyType.OVERCAST, SkyType.UNIFORM)


# Time zone name -> standard meridian in degrees west. Where gensky's table repeats a name
# (AST, ADT, NDT) its first entry is the one that is found, so only that one is kept here.
TIME_ZONES: dict[str, float] = {
    "YST": 135, "YDT": 120, "PST": 120, "PDT": 105, "MST": 105, "MDT": 90,
    "CST": 90, "CDT": 75, "EST": 75, "EDT": 60, "AST": 60, "ADT": 45,
    "NST": 52.5, "NDT": 37.5, "GMT": 0, "BST": -15, "CET": -15, "CEST": -30,
    "EET": -30, "EEST": -45, "GST": -60, "GDT": -75, "IST": -82.5, "IDT": -97.5,
    "JST": -135, "NZST": -180, "NZDT": -195,
}


@dataclass
class SkyRequest:
    """Everything gensky's command line says. Angles in degrees, as the user gives them."""

    month: int = 0          # 0: sun position given by altitude/azimuth instead of a date
    day: int = 0
    hour: float = 0.0
    solar_time: bool = False  # hour is local solar time ('+' before the time)
    zone_meridian: float | None = None  # meridian from a time zone suffix (overrides -m)
    sun_altitude: float = 0.0  # -ang form
    sun_azimuth: float = 0.0
    year: int = 0
    sky: SkyType = SkyType.CLEAR
    sun: bool = True
    ground_reflectance: float = 0.2
    zenith_value: float | None = None       # -b (radiance) or -B (horizontal irradiance)
    zenith_is_irradiance: bool = False
    solar_value: float | None = None        # -r (radiance) or -R (horizontal irradiance)
    solar_is_irradiance: bool = False
    turbidity: float = 2.45
    latitude: float = solar.DEFAULT_SITE.latitude / solar.DEGREE
    longitude: float = solar.DEFAULT_SITE.longitude / solar.DEGREE
    meridian: float = 120.0  # degrees west: DEFAULT_SITE.meridian

    def site(self) -> solar.Site:
        meridian = self.meridian if self.zone_meridian is None else self.zone_meridian
        return solar.Site(self.latitude * solar.DEGREE, self.longitude * solar.DEGREE,
                          meridian * solar.DEGREE)


@dataclass
class Sky:
    """The computed sky: numbers, the comment lines gensky prints, warnings and primitives."""

    altitude: float          # radians, after the 87 degree limit
    azimuth: float
    sun_direction: tuple[float, float, float]
    zenith_brightness: float
    ground_brightness: float
    normalization: float     # A4 (F2) for clear/intermediate skies, else 0
    solar_radiance: float    # 0 when there is no sun
    has_sun: bool
    sky: SkyType
    comments: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    primitives: list[Primitive] = field(default_factory=list)


# ---- command line --------------------------------------------------------------------------


# [+]hours, then :minutes or .fraction, then an optional time zone name.
_TIME_WORD = re.compile(r"(?P<solar>\+?)(?P<hours>[0-9]*)"
                        r"(?::(?P<minutes>[0-9]*)|(?P<fraction>\.[0-9]*))?(?P<zone>.*)", re.S)


def parse_time(text: str) -> tuple[float, bool, float | None]:
    """gensky's time word -> (hours, is_solar_time, zone meridian or None).

    Forms: ``14.5``, ``14:30``, ``+14:30`` (local solar time), ``14:30EST`` (standard time in
    a named zone, which fixes the standard meridian).
    """
    m = _TIME_WORD.fullmatch(text)
    solar_time, suffix = m["solar"] == "+", m["zone"]
    if m["minutes"] is not None:
        hours = int(m["hours"] or 0) + int(m["minutes"] or 0) / 60.0
    else:
        number = m["hours"] + (m["fraction"] or "")
        if number in ("", "."):
            raise UsageError(f"bad time format: {text}")
        hours = float(number)
    if not suffix:
        return hours, solar_time, None
    if solar_time or not suffix[0].isalpha():
        raise UsageError(f"bad time format: {text}")
    zone = suffix.upper()
    if zone not in TIME_ZONES:
        raise UsageError(f"unknown time zone: {suffix} (known zones: {' '.join(TIME_ZONES)})")
    return hours, False, float(TIME_ZONES[zone])


def parse_gensky_args(argv: list[str]) -> SkyRequest:
    """Read gensky's arguments (without the program name) into a SkyRequest."""
    words = expand_option_files(list(argv))
    if len(words) < 3:
        raise UsageError("arg count: gensky month day time [options], "
                         "or gensky -ang altitude azimuth [options]")
    request = SkyRequest()
    if words[0] == "-ang":
        request.sun_altitude = parse_float(words[1], "-ang")
        request.sun_azimuth = parse_float(words[2], "-ang")
    else:
        request.month = parse_int(words[0], "month")
        if not 1 <= request.month <= 12:
            raise UsageError(f"bad month: {words[0]}")
        request.day = parse_int(words[1], "day")
        if not 1 <= request.day <= 31:
            raise UsageError(f"bad day: {words[1]}")
        request.hour, request.solar_time, request.zone_meridian = parse_time(words[2])
    _parse_options(words[3:], request)
    return request


def _parse_options(words: list[str], request: SkyRequest) -> None:
    pos = 0

    def value(option: str) -> str:
        nonlocal pos
        if pos >= len(words):
            raise UsageError(f"option {option} needs a value")
        pos += 1
        return words[pos - 1]

    while pos < len(words):
        word = words[pos]
        pos += 1
        if word[:1] not in ("+", "-"):
            raise UsageError(f"bad option '{word}' (options start with - or +)")
        if len(word) != 2:
            raise unknown_option(word)
        # Like gensky, only the letter matters for most options ('+c' is '-c'); for -s/+s and
        # -i/+i the sign says whether the sun is included.
        sign_on, letter = word[0] == "+", word[1]
        if letter == "s":
            request.sky, request.sun = SkyType.CLEAR, sign_on
        elif letter == "i":
            request.sky, request.sun = SkyType.INTERMEDIATE, sign_on
        elif letter == "c":
            request.sky = SkyType.OVERCAST
        elif letter == "u":
            request.sky = SkyType.UNIFORM
        elif letter == "y":
            request.year = parse_int(value(word), word)
        elif letter in "rR":
            request.solar_value = parse_float(value(word), word)
            request.solar_is_irradiance = letter == "R"
        elif letter in "bB":
            request.zenith_value = parse_float(value(word), word)
            request.zenith_is_irradiance = letter == "B"
        elif letter == "t":
            request.turbidity = parse_float(value(word), word)
        elif letter == "g":
            request.ground_reflectance = parse_float(value(word), word)
        elif letter == "a":
            request.latitude = parse_float(value(word), word)
        elif letter == "o":
            request.longitude = parse_float(value(word), word)
        elif letter == "m":
            # A time zone on the time wins over -m, as in gensky; the value is still checked.
            request.meridian = parse_float(value(word), word)
        else:
            raise unknown_option(word)


# ---- the sky -------------------------------------------------------------------------------


def _sun_position(request: SkyRequest, sky: list[str]) -> tuple[float, float]:
    """(altitude, azimuth) in radians, adding gensky's comment lines for a dated sky."""
    if not request.month:
        return request.sun_altitude * solar.DEGREE, request.sun_azimuth * solar.DEGREE
    site = request.site()
    if request.year:
        mjd = solar.almanac_day(request.year, request.month, request.day, request.hour, site)
        decl, almanac_solar_time = solar.almanac_declination(mjd, site)
        solar_time = request.hour if request.solar_time else almanac_solar_time
    else:
        day_number = solar.day_of_year(request.month, request.day)
        decl = solar.declination(day_number)
        solar_time = request.hour
        if not request.solar_time:
            solar_time += solar.solar_time_offset(day_number, site)
    alt = solar.altitude(site, decl, solar_time)
    azi = solar.azimuth(site, decl, solar_time)
    sky.append(f"Local solar time: {solar_time:.2f}")
    sky.append(f"Solar altitude and azimuth: {alt / solar.DEGREE:.1f} {azi / solar.DEGREE:.1f}")
    return alt, azi


def _distribution_polynomial(sky: SkyType, altitude: float) -> float:
    """Fit of (horizontal illuminance * F2 / zenith luminance) over the sun's altitude."""
    if sky == SkyType.INTERMEDIATE:
        coefficients = (3.5556, -2.7152, -1.3081, 1.0660, 0.60227)
    else:
        coefficients = (2.766521, 0.547665, -0.369832, 0.009237, 0.059229)
    x = (altitude - math.pi / 4.0) / (math.pi / 4.0)
    result = 0.0
    for c in reversed(coefficients):
        result = result * x + c
    return result


def _normalization(sky: SkyType, altitude: float, sun_z: float) -> tuple[float, float]:
    """(F2, ratio of horizontal sky radiance to zenith radiance) for the sky type.

    F2 is the CIE distribution's integral-normalising factor passed to skybright.cal as A4;
    the ratio times the zenith brightness is the sky's cosine-weighted average radiance.
    """
    zenith_angle = math.pi / 2.0 - altitude
    if sky == SkyType.UNIFORM:
        return 0.0, 1.0
    if sky == SkyType.OVERCAST:
        return 0.0, 0.777778  # (1+2 cos)/3 weighted by cosine over the hemisphere: 7/9
    if sky == SkyType.CLEAR:
        f2 = 0.274 * (0.91 + 10.0 * math.exp(-3.0 * zenith_angle) + 0.45 * sun_z * sun_z)
    else:
        f2 = ((2.739 + 0.9891 * math.sin(0.3119 + 2.6 * altitude))
              * math.exp(-zenith_angle * (0.4441 + 1.48 * altitude)))
    return f2, _distribution_polynomial(sky, altitude) / f2 / math.pi


def _zenith_brightness(request: SkyRequest, altitude: float, sun_z: float,
                       ratio: float) -> float:
    """Zenith radiance (W/sr/m2): given (-b), from irradiance (-B) or from CIE formulas."""
    if request.zenith_value is not None:
        if request.zenith_is_irradiance:
            return request.zenith_value / (ratio * math.pi)
        return request.zenith_value
    overcast_kcd = 8.6 * sun_z + 0.123        # zenith luminance, kcd/m2
    if request.sky.is_overcast:
        luminance = overcast_kcd
    else:
        luminance = (1.376 * request.turbidity - 1.81) * math.tan(altitude) + 0.38
        if request.sky == SkyType.INTERMEDIATE:
            luminance = (luminance + overcast_kcd) / 2.0
    return max(luminance, 0.0) * 1000.0 / SKY_EFFICACY


def _solar_radiance(request: SkyRequest, sun_z: float) -> float:
    """Solar radiance (W/sr/m2) for a sun above the horizon."""
    if request.solar_value is not None:
        if request.solar_is_irradiance:
            return request.solar_value / (SUN_SOLID_ANGLE * sun_z)
        return request.solar_value
    radiance = 1.5e9 / SUN_EFFICACY * (1.147 - 0.147 / max(sun_z, 0.16))
    if request.sky == SkyType.INTERMEDIATE:
        radiance *= 0.15  # gensky's subdued sun for intermediate skies
    return radiance


def compute_sky(request: SkyRequest) -> Sky:
    """The sky a gensky command line describes (comments, warnings, primitives included)."""
    comments: list[str] = []
    warnings: list[str] = []
    _site_warnings(request, warnings)
    altitude, azimuth = _sun_position(request, comments)
    if not request.sky.is_overcast and altitude > MAX_SUN_ALTITUDE:
        message = "sun too close to zenith, reducing altitude to 87 degrees"
        warnings.append(message)
        comments.append(f"warning - {message}")
        altitude = MAX_SUN_ALTITUDE
    sun_dir = (-math.sin(azimuth) * math.cos(altitude),
               -math.cos(azimuth) * math.cos(altitude),
               math.sin(altitude))
    f2, ratio = _normalization(request.sky, altitude, sun_dir[2])
    zenith = _zenith_brightness(request, altitude, sun_dir[2], ratio)

    ground = zenith * ratio   # horizontal sky radiance before the sun and reflectance
    comments.append(f"Ground ambient level: {ground:.1f}")
    sun_wanted = request.solar_value is None or request.solar_value > 0.0
    has_sun_light = not request.sky.is_overcast and sun_dir[2] > 0.0 and sun_wanted
    solar_radiance = 0.0
    if has_sun_light:
        solar_radiance = _solar_radiance(request, sun_dir[2])
        ground += SUN_SOLID_ANGLE_GROUND / math.pi * solar_radiance * sun_dir[2]
    elif request.sun and not request.sky.is_overcast and sun_wanted and sun_dir[2] <= 0.0:
        warnings.append("sun is below the horizon: no sun source generated")
    ground *= request.ground_reflectance
    has_sun = has_sun_light and request.sun

    sky = Sky(altitude=altitude, azimuth=azimuth, sun_direction=sun_dir,
              zenith_brightness=zenith, ground_brightness=ground,
              normalization=f2, solar_radiance=solar_radiance if has_sun_light else 0.0,
              has_sun=has_sun, sky=request.sky, comments=comments, warnings=warnings)
    _check_finite(sky)
    sky.primitives = sky_primitives(sky)
    return sky


def _site_warnings(request: SkyRequest, warnings: list[str]) -> None:
    if request.year and not 1950 <= request.year <= 2050:
        warnings.append("year should be in range 1950-2050")
    site = request.site()
    if request.month and not request.solar_time and \
            abs(site.meridian - site.longitude) > 45.0 * solar.DEGREE:
        hours = (site.longitude - site.meridian) * solar.HOURS_PER_RADIAN
        warnings.append(f"{hours:.1f} hours btwn. standard meridian and longitude")
    if request.turbidity < 1.0 and not request.sky.is_overcast and request.zenith_value is None:
        warnings.append(f"turbidity {request.turbidity:g} is below 1 (physically impossible)")


def _check_finite(sky: Sky) -> None:
    values = (sky.zenith_brightness, sky.ground_brightness, sky.normalization,
              sky.solar_radiance, *sky.sun_direction)
    if not all(math.isfinite(v) for v in values):
        raise PyradError("gensky: the options given make the sky's radiance overflow "
                         f"(zenith {sky.zenith_brightness:g}, sun {sky.solar_radiance:g})")


def sky_primitives(sky: Sky) -> list[Primitive]:
    """The sun (when there is one) and the skyfunc brightfunc."""
    prims: list[Primitive] = []
    if sky.has_sun:
        r = sky.solar_radiance
        prims.append(Primitive("void", "light", "solar", reals=(r, r, r)))
        prims.append(Primitive("solar", "source", "sun", reals=(*sky.sun_direction, 0.5)))
    if sky.sky.is_overcast:
        args: tuple[float, ...] = (float(sky.sky), sky.zenith_brightness, sky.ground_brightness)
    else:
        args = (float(sky.sky), sky.zenith_brightness, sky.ground_brightness,
                sky.normalization, *sky.sun_direction)
    prims.append(Primitive("void", "brightfunc", "skyfunc",
                           strings=("skybr", "skybright.cal"), reals=args))
    return prims


def defaults_text(request: SkyRequest | None = None) -> str:
    """What ``gensky -defaults`` prints: the default options, one per line."""
    request = request or SkyRequest()
    names = {
        (SkyType.OVERCAST, True): ("-c", "Cloudy sky"),
        (SkyType.OVERCAST, False): ("-c", "Cloudy sky"),
        (SkyType.UNIFORM, True): ("-u", "Uniform cloudy sky"),
        (SkyType.UNIFORM, False): ("-u", "Uniform cloudy sky"),
        (SkyType.INTERMEDIATE, True): ("+i", "Intermediate sky with sun"),
        (SkyType.INTERMEDIATE, False): ("-i", "Intermediate sky without sun"),
        (SkyType.CLEAR, True): ("+s", "Sunny sky with sun"),
        (SkyType.CLEAR, False): ("-s", "Sunny sky without sun"),
    }
    flag, label = names[(request.sky, request.sun)]
    lines = [f"{flag}\t\t\t\t# {label}",
             f"-g {request.ground_reflectance:f}\t\t\t# Ground plane reflectance"]
    if request.zenith_value is not None and request.zenith_value > 0.0:
        lines.append(f"-b {request.zenith_value:f}\t\t\t# Zenith radiance (watts/ster/m2)")
    else:
        lines.append(f"-t {request.turbidity:f}\t\t\t# Atmospheric turbidity")
    lines += [f"-a {request.latitude:f}\t\t\t# Site latitude (degrees)",
              f"-o {request.longitude:f}\t\t\t# Site longitude (degrees)",
              f"-m {request.meridian:f}\t\t\t# Standard meridian (degrees)"]
    return "\n".join(lines) + "\n"


def strip_program_name(argv: list[str]) -> list[str]:
    # The scene reader may pass the whole '!gensky ...' command line; no gensky argument can
    # be the word 'gensky', so dropping it is unambiguous.
    return argv[1:] if argv and argv[0] == "gensky" else argv


def generate(argv: list[str], input: list[Primitive] | None = None,
             reader: SceneReader | None = None) -> list[Primitive]:
    """The primitives of ``!gensky ARGS`` in a scene. gensky reads no input: primitives piped
    into it are dropped, as Radiance's gensky never reads its standard input."""
    sky = compute_sky(parse_gensky_args(strip_program_name(list(argv))))
    for message in sky.warnings:
        warn(f"gensky: {message}")
    return sky.primitives
