"""The ``abacus:*`` attributes of a light prim, read into the plain values the abacus takes.

The abacus computes sun, sky and Moon from a site, a date and an hour; the prim carries them
(``abacus:latitude_deg``, ``abacus:date``, ``abacus:time``... the table in
:mod:`abacus.daylight`), with ``abacus:north`` for the world direction of geographic north.
Bad values are a :class:`~lightsim.errors.SceneError` naming the prim and its attributes.
"""

from __future__ import annotations

import numpy as np

from lightsim.errors import SceneError

__all__ = ["sky_parameters", "north_of", "sun_for_prim", "moon_for_prim",
           "overcast_illuminance_for_prim"]

_WHEN = "abacus:date / abacus:time / abacus:calendar / abacus:italian_epoch"


def _authored(prim, name: str):
    attr = prim.GetAttribute(name)
    return attr.Get() if attr and attr.HasAuthoredValue() else None


def sky_parameters(prim) -> dict:
    """The prim's site, date and sky parameters, :data:`abacus.daylight.SKY_DEFAULTS` filled
    in where it gives none."""
    from abacus.daylight import SKY_DEFAULTS

    params = dict(SKY_DEFAULTS)
    for key in params:
        value = _authored(prim, f"abacus:{key}")
        if value is not None:
            params[key] = value
    return params


def north_of(prim, up_axis: str) -> np.ndarray:
    """World unit vector of geographic north: ``abacus:north`` on the prim (projected on the
    horizontal plane), by default -Z for a Y-up stage and +Y for a Z-up one."""
    up = np.array({"Y": [0.0, 1.0, 0.0], "Z": [0.0, 0.0, 1.0]}[up_axis])
    value = _authored(prim, "abacus:north")
    north = np.array(value if value is not None else
                     ([0.0, 0.0, -1.0] if up_axis == "Y" else [0.0, 1.0, 0.0]), np.float64)
    north = north - up * np.dot(north, up)
    length = np.linalg.norm(north)
    if not np.isfinite(length) or length < 1e-9:
        raise SceneError(f"abacus:north {tuple(north)} has no horizontal direction",
                         prim_path=str(prim.GetPath()))
    return north / length


def sun_for_prim(prim, params: dict):
    """(instant, elevation deg, azimuth deg) of the sun for the prim's ``params``."""
    from abacus.daylight import sun_for

    try:
        return sun_for(params)
    except ValueError as error:
        raise SceneError(f"{error} ({_WHEN})", prim_path=str(prim.GetPath())) from None


def moon_for_prim(prim, params: dict) -> dict:
    """The Moon of the prim's ``params`` (:func:`abacus.moonlight.moon_for`), with its
    ``abacus:extinction_mag``."""
    from abacus.moonlight import EXTINCTION_MAG_PER_AIRMASS, moon_for

    extinction = _authored(prim, "abacus:extinction_mag")
    try:
        return moon_for(params, EXTINCTION_MAG_PER_AIRMASS if extinction is None
                        else float(extinction))
    except ValueError as error:
        raise SceneError(f"{error} ({_WHEN})", prim_path=str(prim.GetPath())) from None


def overcast_illuminance_for_prim(prim, source) -> tuple[float, dict]:
    """(horizontal illuminance lx, facts) of an overcast sky: ``abacus:illuminance_lx``; else,
    with an ``abacus:time``, the IES cloudy sky of the sun's elevation then; else the entry's."""
    from abacus.overcast import ies_cloudy_sky_illuminance_lx

    given = _authored(prim, "abacus:illuminance_lx")
    if given is not None:
        return float(given), {}
    if _authored(prim, "abacus:time") is not None:
        instant, elevation, _ = sun_for_prim(prim, sky_parameters(prim))
        return ies_cloudy_sky_illuminance_lx(elevation), {
            "sun_elevation_deg": elevation, "calendar_note": instant.note,
            "illuminance_from": "IES RP-21 (1984) cloudy sky, 0.3 + 21 sin h klx"}
    return float(source.illuminance_lx), {}
