"""``daylight/overcast``: the CIE standard overcast sky as an environment map.

Luminance at zenith angle theta: ``L(theta) = L_z (1 + 2 cos theta) / 3`` (Moon and Spencer
1942, adopted by the CIE as the standard overcast sky, CIE S 011/E:2003 type 16), zero below the
horizon. Its horizontal illuminance is ``E_h = 7 pi L_z / 9``, so ``L_z`` is set from the
illuminance the user asks for: ``abacus:illuminance_lx`` on the prim; else, when the prim gives
an ``abacus:time`` (with the site and date attributes of :mod:`abacus.daylight`), the IES mean
cloudy-sky illuminance ``E_h = 0.3 + 21 sin h`` klx at that sun elevation h (IES 1984); else
10 klx. The spectrum is CIE D65 (Mitsuba's uplift of a white environment).

References
----------
Moon, P. and Spencer, D. E. (1942). Illumination from a non-uniform sky. Illuminating
Engineering, 37, 707-726.
CIE S 011/E:2003 / ISO 15469:2004. Spatial Distribution of Daylight - CIE Standard General Sky.
IES Daylighting Committee (1984). Recommended Practice for the Calculation of Daylight
Availability (RP-21). Journal of the Illuminating Engineering Society, 13(4), 381-392.
doi:10.1080/00994480.1984.10748791
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from abacus.source import Source

__all__ = ["OvercastSource", "ies_cloudy_sky_illuminance_lx", "zenith_luminance_cd_m2",
           "overcast_luminance_map"]

MAP_HEIGHT = 256
"""Rows of the latitude-longitude map (the width is twice this)."""


def ies_cloudy_sky_illuminance_lx(sun_elevation_deg: float) -> float:
    """Mean horizontal illuminance of a cloudy sky, ``0.3 + 21 sin h`` klx (IES 1984)."""
    return 300.0 + 21000.0 * float(np.sin(np.radians(sun_elevation_deg)))


def zenith_luminance_cd_m2(horizontal_illuminance_lx: float) -> float:
    """``L_z = 9 E_h / (7 pi)``."""
    if not horizontal_illuminance_lx > 0:
        raise ValueError(f"horizontal illuminance {horizontal_illuminance_lx} lx must be > 0")
    return 9.0 * horizontal_illuminance_lx / (7.0 * np.pi)


def overcast_luminance_map(height: int = MAP_HEIGHT) -> np.ndarray:
    """(height, 2 height) relative luminance ``(1 + 2 cos theta) / 3`` in Mitsuba's latlong
    layout (row 0 at the zenith, +Y up), zero below the horizon."""
    theta = (np.arange(height) + 0.5) / height * np.pi
    row = np.where(theta < np.pi / 2, (1.0 + 2.0 * np.cos(theta)) / 3.0, 0.0)
    return np.repeat(row[:, None], 2 * height, axis=1)


@dataclass
class OvercastSource(Source):
    """The CIE overcast sky; ``illuminance_lx`` is the default horizontal illuminance."""

    sky_model = "overcast"
