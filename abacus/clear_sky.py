"""A clear sun and sky as a latitude-longitude luminance map, for USD clients without lightsim.

lightsim renders ``daylight/sun-sky`` with Mitsuba's Hosek-Wilkie model; other USD clients only
read a DomeLight's texture. This module gives them a clear sky they can read:

* the sky's luminance distribution is the CIE standard clear sky (CIE S 011/E:2003, ISO
  15469, type 12: gradation ``a = -1, b = -0.32``, indicatrix ``c = 10, d = -3, e = 0.45``),
  ``L / L_z = f(chi) phi(Z) / (f(Z_s) phi(0))`` with ``phi(Z) = 1 + a exp(b / cos Z)`` and
  ``f(chi) = 1 + c (exp(d chi) - exp(d pi / 2)) + e cos^2 chi``, ``chi`` the angle to the sun;
* its level is IES RP-21's clear-sky diffuse horizontal illuminance ``0.8 + 15.5 sin(h)^0.5``
  klx at sun elevation h, and the sun's the direct normal ``127.5 exp(-0.21 / sin h)`` klx (the
  mean extraterrestrial 127.5 klx, without the orbit's +-3.4 %), which the sun's pixel carries;
* the ground below the horizon is black (the scene has its own).

The map follows the OpenEXR latitude-longitude layout that UsdLux's DomeLight adopts (+Y up,
longitude 0 towards +Z, pi/2 towards +X; the top-left pixel at latitude +pi/2 and longitude
+pi), in a stage whose north is ``north`` (a unit vector in the horizontal plane).

References
----------
CIE S 011/E:2003 / ISO 15469:2004. Spatial Distribution of Daylight - CIE Standard General Sky.
IES Daylighting Committee (1984). Recommended Practice for the Calculation of Daylight
Availability (RP-21). Journal of the Illuminating Engineering Society, 13(4), 381-392.
doi:10.1080/00994480.1984.10748791
"""

from __future__ import annotations

import numpy as np

__all__ = ["CIE_CLEAR_SKY", "latlong_directions", "clear_sky_map", "ies_clear_sky_lx"]

CIE_CLEAR_SKY = {"a": -1.0, "b": -0.32, "c": 10.0, "d": -3.0, "e": 0.45}
"""Parameters of CIE standard general sky type 12 (CIE standard clear sky, low turbidity)."""


def ies_clear_sky_lx(sun_elevation_deg: float) -> tuple[float, float]:
    """(diffuse horizontal, direct normal) illuminance of IES RP-21's clear sky, in lux."""
    s = float(np.sin(np.radians(sun_elevation_deg)))
    if s <= 0:
        raise ValueError(f"sun elevation {sun_elevation_deg} deg: the sun is below the horizon")
    return 800.0 + 15500.0 * s**0.5, 127500.0 * float(np.exp(-0.21 / s))


def latlong_directions(height: int) -> np.ndarray:
    """(height, 2 height, 3) unit directions of the OpenEXR latitude-longitude pixels (the
    module's layout), pixel centres."""
    latitude = np.pi / 2 - (np.arange(height) + 0.5) / height * np.pi
    longitude = np.pi - (np.arange(2 * height) + 0.5) / (2 * height) * 2 * np.pi
    lat, lon = np.meshgrid(latitude, longitude, indexing="ij")
    return np.stack([np.cos(lat) * np.sin(lon), np.sin(lat), np.cos(lat) * np.cos(lon)], -1)


def _gradation(cos_z, p):
    return 1.0 + p["a"] * np.exp(p["b"] / np.maximum(cos_z, 1e-6))


def _indicatrix(chi, p):
    return 1.0 + p["c"] * (np.exp(p["d"] * chi) - np.exp(p["d"] * np.pi / 2)) + \
        p["e"] * np.cos(chi) ** 2


def clear_sky_map(sun_elevation_deg: float, sun_azimuth_deg: float, height: int = 128,
                  north=(0.0, 0.0, -1.0)) -> np.ndarray:
    """(height, 2 height) luminance in cd/m^2 of the clear sky and sun (the module's model):
    the sky's pixels integrate to the IES diffuse horizontal illuminance, the pixel holding
    the sun adds the direct normal illuminance over its solid angle. Azimuth is from north
    towards east, the stage +Y up."""
    north = np.asarray(north, float)
    east = np.cross(north, [0.0, 1.0, 0.0])
    h, azimuth = np.radians(sun_elevation_deg), np.radians(sun_azimuth_deg)
    sun = np.cos(h) * (np.cos(azimuth) * north + np.sin(azimuth) * east) + np.sin(h) * np.array(
        [0.0, 1.0, 0.0])
    d = latlong_directions(height)
    cos_z = d[..., 1]
    chi = np.arccos(np.clip(d @ sun, -1.0, 1.0))
    z_sun = np.pi / 2 - h
    p = CIE_CLEAR_SKY
    relative = _indicatrix(chi, p) * _gradation(cos_z, p) / (
        _indicatrix(z_sun, p) * _gradation(1.0, p))
    relative = np.where(cos_z > 0, relative, 0.0)
    solid_angle = (np.pi / height) * (np.pi / height) * np.sqrt(np.clip(1 - cos_z**2, 0, 1))
    diffuse, direct = ies_clear_sky_lx(sun_elevation_deg)
    luminance = relative * diffuse / float(np.sum(relative * cos_z * solid_angle))
    row, column = np.unravel_index(int(np.argmax(d @ sun)), relative.shape)
    luminance[row, column] += direct / solid_angle[row, column]
    return luminance
