"""Where the sun is: solar declination, solar time, altitude and azimuth.

Two methods, as gensky offers them:

* the IES Lighting Handbook formulas (no year given): declination and the equation of time as
  sine fits over the day of the year;
* Michalsky's approximation of the Astronomical Almanac (J. J. Michalsky, "The Astronomical
  Almanac's Algorithm for Approximate Solar Position (1950-2050)", Solar Energy 40(3), 1988),
  used when a year is known.

Angles are radians. Longitude and standard meridian are measured WEST of Greenwich (positive
west), latitude north, as in Radiance. Azimuth is measured from south towards west.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEGREE = math.pi / 180.0
HOURS_PER_RADIAN = 12.0 / math.pi

# Days before the first of each month in a common (non-leap) year.
_DAYS_BEFORE_MONTH = (0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334)


@dataclass(frozen=True)
class Site:
    """A place on Earth: latitude north, longitude and standard meridian west (radians)."""

    latitude: float
    longitude: float
    meridian: float


# Radiance's built-in site (San Francisco Bay area, Pacific time).
DEFAULT_SITE = Site(latitude=0.66, longitude=2.13, meridian=120.0 * DEGREE)


def day_of_year(month: int, day: int) -> int:
    """Day number within a common year (1 January is 1); leap days are ignored."""
    return _DAYS_BEFORE_MONTH[month - 1] + day


def solar_time_offset(day_number: int, site: Site) -> float:
    """Hours to add to local standard time to get solar time (equation of time + longitude)."""
    equation_of_time = (0.170 * math.sin(4.0 * math.pi / 373.0 * (day_number - 80))
                        - 0.129 * math.sin(2.0 * math.pi / 355.0 * (day_number - 8)))
    return equation_of_time + HOURS_PER_RADIAN * (site.meridian - site.longitude)


def declination(day_number: int) -> float:
    """Solar declination from the day of the year (IES handbook sine fit)."""
    return 0.4093 * math.sin(2.0 * math.pi / 365.0 * (day_number - 81))


def _hour_angle(solar_time: float) -> float:
    # Zero at midnight, pi at solar noon: the sign convention the formulas below expect.
    return solar_time * (math.pi / 12.0)


def altitude(site: Site, decl: float, solar_time: float) -> float:
    """Solar altitude above the horizon."""
    h = _hour_angle(solar_time)
    s = (math.sin(site.latitude) * math.sin(decl)
         - math.cos(site.latitude) * math.cos(decl) * math.cos(h))
    return math.asin(max(-1.0, min(1.0, s)))


def azimuth(site: Site, decl: float, solar_time: float) -> float:
    """Solar azimuth, measured from south towards west."""
    h = _hour_angle(solar_time)
    east_west = math.cos(decl) * math.sin(h)
    north_south = (-math.cos(site.latitude) * math.sin(decl)
                   - math.sin(site.latitude) * math.cos(decl) * math.cos(h))
    return -math.atan2(east_west, north_south)


# ---- Michalsky's algorithm -----------------------------------------------------------------


def _wrap(value: float, period: float) -> float:
    """value reduced into [0, period)."""
    value %= period
    return value - period if value >= period else value


def almanac_day(year: int, month: int, day: int, hour: float, site: Site) -> float:
    """Fractional days since noon UT on 1 January 2000, from local standard date and time."""
    days = day_of_year(month, day)
    if month > 2 and year % 4 == 0:
        days += 1
    years_since_1949 = year - 1949
    # Leap days since 1949, truncated towards zero as C integer division does.
    days += years_since_1949 * 365 + int(years_since_1949 / 4)
    universal_hour = hour + site.meridian * HOURS_PER_RADIAN
    julian_date_1949 = 2432916.5  # Julian date of 0 January 1949, 0h UT
    return days + universal_hour / 24.0 + (julian_date_1949 - 2451545.0)


def almanac_declination(mjd: float, site: Site) -> tuple[float, float]:
    """(declination, local solar time in hours) at almanac day ``mjd``."""
    mean_longitude = _wrap((280.460 + 0.9856474 * mjd) * DEGREE, 2.0 * math.pi)
    mean_anomaly = _wrap((357.528 + 0.9856003 * mjd) * DEGREE, 2.0 * math.pi)
    ecliptic_longitude = (mean_longitude + 1.915 * DEGREE * math.sin(mean_anomaly)
                          + 0.020 * DEGREE * math.sin(2.0 * mean_anomaly))
    obliquity = (23.439 - 4e-7 * mjd) * DEGREE
    sin_l = math.sin(ecliptic_longitude)

    right_ascension = math.atan2(sin_l * math.cos(obliquity), math.cos(ecliptic_longitude))
    universal_hours = 24.0 * (mjd - math.floor(mjd)) + 12.0
    greenwich_sidereal = 6.697375 + 0.0657098242 * mjd + universal_hours
    local_sidereal = greenwich_sidereal - site.longitude * HOURS_PER_RADIAN
    solar_time = _wrap(local_sidereal - right_ascension * HOURS_PER_RADIAN + 12.0, 24.0)
    decl = math.asin(math.sin(obliquity) * sin_l)
    return decl, solar_time
