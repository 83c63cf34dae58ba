"""``moon/night``: the Moon of a site, date and hour — its direction, phase and illuminance.

Position: the low-precision lunar theory of the Astronomical Almanac (geocentric ecliptic
longitude within about 0.3 deg, latitude 0.2 deg, horizontal parallax 0.003 deg), made
topocentric by the parallax in altitude; the horizontal transform and sidereal time are those of
:mod:`abacus.solar_position`. Phase angle from the Sun-Moon elongation (Meeus 1998, eq. 48.2-48.3).

Illuminance outside the atmosphere (Krisciunas and Schaefer 1991, eq. 20), in foot-candles at
the mean lunar distance: ``I = 10^(-0.4 (3.84 + 0.026 |a| + 4e-9 a^4))`` for phase angle a in
degrees — 0.313 lx at full moon — scaled by the inverse square of the distance, then dimmed by
``10^(-0.4 k X)`` with the airmass ``X = (1 - 0.96 sin^2 Z)^-1/2`` (their eq. 3) and the
V-band extinction ``k`` (0.172 mag per airmass at their Mauna Kea site; ``abacus:extinction_mag``).

The spectrum is that of ``moon/full`` (CIE D-series at 4100 K, an assumed CCT).

References
----------
Krisciunas, K. and Schaefer, B. E. (1991). A Model of the Brightness of Moonlight. Publications
of the Astronomical Society of the Pacific, 103, 1033-1039. doi:10.1086/132921
Meeus, J. (1998). Astronomical Algorithms, 2nd edition, chapters 47-48. Willmann-Bell.
U.S. Naval Observatory and H.M. Nautical Almanac Office. The Astronomical Almanac, section D,
"Low-precision formulae for the Moon's coordinates".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from abacus.solar_position import horizontal_coordinates, refracted, solar_coordinates
from abacus.source import Source

__all__ = ["EARTH_RADIUS_KM", "MEAN_DISTANCE_KM", "EXTINCTION_MAG_PER_AIRMASS", "MoonSource",
           "illuminated_fraction", "lunar_coordinates", "moon_for", "moon_position",
           "moon_illuminance_lx", "phase_angle_deg"]

EARTH_RADIUS_KM = 6378.14
MEAN_DISTANCE_KM = 384400.0
"""Mean Earth-Moon distance, the distance of Krisciunas and Schaefer's formula."""
EXTINCTION_MAG_PER_AIRMASS = 0.172
"""V-band extinction coefficient used by Krisciunas and Schaefer (1991)."""
_FOOT_CANDLE_LX = 10.7639
_AU_KM = 149597870.7

# (amplitude deg, phase deg, rate deg per Julian century) of the Almanac's series.
_LONGITUDE = [(6.29, 135.0, 477198.87), (-1.27, 259.3, -413335.36), (0.66, 235.7, 890534.22),
              (0.21, 269.9, 954397.74), (-0.19, 357.5, 35999.05), (-0.11, 186.5, 966404.03)]
_LATITUDE = [(5.13, 93.3, 483202.02), (0.28, 228.2, 960400.89), (-0.28, 318.3, 6003.15),
             (-0.17, 217.6, -407332.21)]
_PARALLAX = [(0.0518, 135.0, 477198.87), (0.0095, 259.3, -413335.36),
             (0.0078, 235.7, 890534.22), (0.0028, 269.9, 954397.74)]


def _series(terms, t, function):
    return sum(a * function(math.radians(phase + rate * t)) for a, phase, rate in terms)


def lunar_coordinates(jd: float) -> tuple[float, float, float]:
    """Geocentric (right ascension deg, declination deg, distance km) of the Moon."""
    t = (jd - 2451545.0) / 36525.0
    longitude = math.radians(218.32 + 481267.881 * t + _series(_LONGITUDE, t, math.sin))
    latitude = math.radians(_series(_LATITUDE, t, math.sin))
    parallax = math.radians(0.9508 + _series(_PARALLAX, t, math.cos))
    obliquity = math.radians(23.439291 - 0.0130042 * t)
    x = math.cos(latitude) * math.cos(longitude)
    y = (math.cos(obliquity) * math.cos(latitude) * math.sin(longitude)
         - math.sin(obliquity) * math.sin(latitude))
    z = (math.sin(obliquity) * math.cos(latitude) * math.sin(longitude)
         + math.cos(obliquity) * math.sin(latitude))
    return (math.degrees(math.atan2(y, x)) % 360.0, math.degrees(math.asin(z)),
            EARTH_RADIUS_KM / math.sin(parallax))


def moon_position(jd_ut: float, latitude_deg: float, longitude_deg: float,
                  refraction: bool = True) -> tuple[float, float, float]:
    """Topocentric (elevation deg, azimuth deg, distance km) of the Moon for a site (the Earth
    taken as a sphere)."""
    ra, dec, distance = lunar_coordinates(jd_ut)
    elevation, azimuth = horizontal_coordinates(jd_ut, latitude_deg, longitude_deg, ra, dec)
    # The observer sits one Earth radius off the Earth's centre, towards the zenith.
    sin_h = math.sin(math.radians(elevation))
    topocentric = math.sqrt(distance**2 + EARTH_RADIUS_KM**2 - 2 * distance * EARTH_RADIUS_KM
                            * sin_h)
    elevation = math.degrees(math.asin((distance * sin_h - EARTH_RADIUS_KM) / topocentric))
    return (refracted(elevation) if refraction else elevation), azimuth, topocentric


def phase_angle_deg(jd: float) -> float:
    """Sun-Moon-Earth angle (0 at full moon, 180 at new moon), degrees (Meeus eq. 48.3)."""
    sun_ra, sun_dec = (math.radians(v) for v in solar_coordinates(jd))
    ra, dec, distance = lunar_coordinates(jd)
    ra, dec = math.radians(ra), math.radians(dec)
    elongation = math.acos(max(-1.0, min(1.0, math.sin(sun_dec) * math.sin(dec)
                                         + math.cos(sun_dec) * math.cos(dec)
                                         * math.cos(sun_ra - ra))))
    return math.degrees(math.atan2(_AU_KM * math.sin(elongation),
                                   distance - _AU_KM * math.cos(elongation)))


def illuminated_fraction(phase_deg: float) -> float:
    """Fraction of the lunar disc lit, ``(1 + cos a) / 2`` (Meeus eq. 48.1)."""
    return (1.0 + math.cos(math.radians(phase_deg))) / 2.0


def moon_illuminance_lx(phase_deg: float, elevation_deg: float,
                        distance_km: float = MEAN_DISTANCE_KM,
                        extinction_mag: float = EXTINCTION_MAG_PER_AIRMASS) -> float:
    """Illuminance (lx) on a surface facing the Moon, at the ground (Krisciunas and Schaefer
    1991); zero with the Moon below the horizon."""
    if elevation_deg <= 0.0:
        return 0.0
    a = abs(phase_deg)
    outside = 10.0 ** (-0.4 * (3.84 + 0.026 * a + 4e-9 * a**4)) * _FOOT_CANDLE_LX
    outside *= (MEAN_DISTANCE_KM / distance_km) ** 2
    zenith = math.radians(90.0 - elevation_deg)
    airmass = (1.0 - 0.96 * math.sin(zenith) ** 2) ** -0.5
    return outside * 10.0 ** (-0.4 * extinction_mag * airmass)


@dataclass
class MoonSource(Source):
    """The Moon of the prim's site, date and hour (the ``abacus:*`` attributes of
    :mod:`abacus.daylight`, plus ``abacus:extinction_mag``), as a directional light."""

    sky_model = "moon"


def moon_for(params: dict, extinction_mag: float = EXTINCTION_MAG_PER_AIRMASS) -> dict:
    """The Moon of the site, date and hour of ``params`` (:data:`abacus.daylight.SKY_DEFAULTS`
    keys): its position, phase and illuminance, and the instant.

    Raises
    ------
    ValueError
        An unreadable date or time, or a Moon below the horizon.
    """
    from abacus.daylight import instant_for

    instant = instant_for(params)
    jd = instant.julian_day_ut
    elevation, azimuth, distance = moon_position(jd, float(params["latitude_deg"]),
                                                 float(params["longitude_deg"]))
    phase = phase_angle_deg(jd)
    if elevation <= 0.0:
        raise ValueError(f"the moon is below the horizon (elevation {elevation:.1f} deg, phase "
                         f"angle {phase:.0f} deg) at {params['date']} {params['time']}; choose "
                         "another hour or moon/full")
    illuminance = moon_illuminance_lx(phase, elevation, distance, extinction_mag)
    return {"instant": instant, "moon_elevation_deg": elevation, "moon_azimuth_deg": azimuth,
            "phase_angle_deg": phase, "illuminated_fraction": illuminated_fraction(phase),
            "illuminance_normal_lx": illuminance,
            "illuminance_horizontal_lx": illuminance * math.sin(math.radians(elevation)),
            "calendar_note": instant.note, "julian_day": jd}
