"""Sun and sky of a site, date and local time, rendered with Mitsuba's Hosek-Wilkie ``sunsky``.

A light prim carrying ``abacus:source = "daylight/sun-sky"`` is parameterised by attributes on
the prim (all optional):

=========================  ==========  ====================================================
attribute                  default     meaning
=========================  ==========  ====================================================
``abacus:latitude_deg``    41.963      site latitude, degrees north (Villa d'Este, Tivoli)
``abacus:longitude_deg``   12.796      site longitude, degrees east
``abacus:date``            1572-06-15  ``YYYY-MM-DD``
``abacus:calendar``        auto        ``julian`` / ``gregorian`` / ``auto`` (Julian before
                                       15 October 1582)
``abacus:time``            10:00       local mean solar time ``HH:MM``, or an Italian hour
                                       (``"N italian"``, ``"second hour of the night"``)
``abacus:italian_epoch``   ave-maria   Italian hour 0: ``ave-maria`` (half an hour after
                                       sunset, clocks) or ``sunset`` (sundials)
``abacus:turbidity``       3.0         Linke-like turbidity of the Hosek-Wilkie model (1-10)
``abacus:ground_albedo``   0.2         albedo of the ground the sky model assumes
``abacus:north``           (0, 0, -1)  world direction of geographic north (scene units)
=========================  ==========  ====================================================

Mitsuba's sunsky radiance is absolute (W m^-2 sr^-1 nm^-1); its local frame has +Z up (its
``cos_theta`` is the local z), which ``to_world`` maps onto the stage's up axis, and it reads
``sun_direction`` in world space.

References
----------
Hosek, L. and Wilkie, A. (2012). An Analytic Model for Full Spectral Sky-Dome Radiance. ACM
Transactions on Graphics, 31(4), 95. doi:10.1145/2185520.2185591
Hosek, L. and Wilkie, A. (2013). Adding a Solar-Radiance Function to the Hosek-Wilkie Skylight
Model. IEEE Computer Graphics and Applications, 33(3), 44-52. doi:10.1109/MCG.2013.18
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from abacus.historical_time import resolve_instant
from abacus.solar_position import sun_position
from abacus.source import Source

__all__ = ["SITE_TIVOLI", "SKY_DEFAULTS", "SKY_LOCAL_FRAMES", "SunSkySource", "instant_for",
           "sun_direction_enu", "sun_for"]

SITE_TIVOLI = {"latitude_deg": 41.963, "longitude_deg": 12.796, "elevation_m": 230.0}
"""Villa d'Este, Tivoli."""

SKY_DEFAULTS = {"latitude_deg": SITE_TIVOLI["latitude_deg"],
                "longitude_deg": SITE_TIVOLI["longitude_deg"], "date": "1572-06-15",
                "calendar": "auto", "time": "10:00", "italian_epoch": "ave-maria",
                "turbidity": 3.0, "ground_albedo": 0.2}
"""A sky's site, date and model parameters when a prim does not give them (the table above)."""


def sun_direction_enu(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit vector towards the sun in (east, north, up)."""
    h, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.sin(a) * math.cos(h), math.cos(a) * math.cos(h), math.sin(h)])


SKY_LOCAL_FRAMES = {
    # Mitsuba's sunsky evaluates cos(theta) on its local +Z: local (x, y, z) = (east, north, up).
    "sunsky": ("east", "north", "up"),
    # Mitsuba's envmap is a latitude-longitude map with +Y up: (x, y, z) = (east, up, south).
    "envmap": ("east", "up", "south"),
}
"""How each Mitsuba environment emitter's local axes map onto geographic directions."""


def instant_for(params: dict):
    """The :class:`~abacus.historical_time.HistoricalInstant` of the date, time, calendar and
    Italian epoch of ``params`` (the keys of :data:`SKY_DEFAULTS`); ValueError if unreadable."""
    return resolve_instant(str(params["date"]), str(params["time"]),
                           float(params["latitude_deg"]), float(params["longitude_deg"]),
                           str(params["calendar"]), str(params["italian_epoch"]))


def sun_for(params: dict):
    """(instant, sun elevation deg, azimuth deg) for the site, date and time of ``params``.

    Raises
    ------
    ValueError
        A date or time that cannot be read, or a sun below the horizon.
    """
    instant = instant_for(params)
    elevation, azimuth = sun_position(instant.julian_day_ut, float(params["latitude_deg"]),
                                      float(params["longitude_deg"]))
    if elevation <= 0.0:
        raise ValueError(f"the sun is below the horizon (elevation {elevation:.2f} deg) at "
                         f"{params['date']} {params['time']}; choose a daytime or a night "
                         "lighting")
    return instant, elevation, azimuth


@dataclass
class SunSkySource(Source):
    """``daylight/sun-sky``: the spectrum is the sky model's, so ``spd`` is a placeholder; the
    sun and sky of a prim's site, date and hour are rendered by ``lightsim.mitsuba.sky``."""

    sky_model = "sunsky"
