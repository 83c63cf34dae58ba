"""The films lightsim renders with: XYZ from ``hdrfilm``, vision bands from ``specfilm``.

The XYZ image comes from Mitsuba's spectral ``hdrfilm`` (its wavelength sampling gives 2.5 times
less chromatic noise than a ``specfilm`` band set, measured on the camerino); the vision channels
come from a second sensor with a ``specfilm`` whose bands integrate the spectral radiance against
their sensitivity curves. Multiplied by its efficacy each band is an absolute quantity:

=================  ================================  =========================================
EXR channel        sensitivity                       value
=================  ================================  =========================================
``X``, ``Y``, ``Z``  CIE 1931 2-degree (hdrfilm)       Y = 683 * integral(ybar L): cd/m^2
``scotopic.Y``     CIE 1951 scotopic V'(lambda)      1700 * integral(V' L): scotopic cd/m^2
``cone.L/M/S``     Stockman and Sharpe (2000) 2-deg  683 * integral(cone L): cone excitations
                   cone fundamentals (energy, peak   on a photopic-like scale
                   1), the CIE 2006 physiological
                   observer
=================  ================================  =========================================

References
----------
CIE 015:2018 Colorimetry, 4th edition. doi:10.25039/TR.015.2018
CIE 170-1:2006 Fundamental Chromaticity Diagram with Physiological Axes, Part 1.
Stockman, A. and Sharpe, L. T. (2000). The spectral sensitivities of the middle- and
long-wavelength-sensitive cones derived from measurements in observers of known genotype.
Vision Research, 40(13), 1711-1737. doi:10.1016/S0042-6989(00)00021-3
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from abacus.photometry import K_M_SCOTOPIC
from lightsim.mitsuba.spectra import K_M, WAVELENGTHS_NM, cmfs_xyz

__all__ = ["K_M_SCOTOPIC", "VISION_CHANNELS", "vision_sensitivities", "xyz_film", "vision_film",
           "channels_film"]

VISION_CHANNELS = ("X", "Y", "Z", "scotopic.Y", "cone.L", "cone.M", "cone.S")
"""Channel names of a render, in order: the XYZ film's three, then the vision film's bands."""


@lru_cache(maxsize=1)
def vision_sensitivities() -> tuple[np.ndarray, np.ndarray]:
    """((7, 471) sensitivities on ``WAVELENGTHS_NM``, (7,) scale factors from film values to the
    absolute channels) in VISION_CHANNELS order."""
    import colour

    shape = colour.SpectralShape(360, 830, 1)
    scotopic = colour.colorimetry.SDS_LEFS_SCOTOPIC["CIE 1951 Scotopic Standard Observer"].copy()
    scotopic.extrapolator_kwargs = {"method": "Constant", "left": 0.0, "right": 0.0}
    cones = colour.colorimetry.MSDS_CMFS_LMS["Stockman & Sharpe 2 Degree Cone Fundamentals"].copy()
    cones.extrapolator_kwargs = {"method": "Constant", "left": 0.0, "right": 0.0}
    curves = np.vstack([cmfs_xyz().T, scotopic.align(shape).values[None, :],
                        cones.align(shape).values.T])
    from lightsim.mitsuba.spectra import LUMINANCE_PER_FILM_Y

    # hdrfilm normalises by integral(ybar): its X, Y, Z scale by 683 * integral(ybar).
    efficacies = np.array([LUMINANCE_PER_FILM_Y] * 3 + [K_M_SCOTOPIC, K_M, K_M, K_M])
    return np.clip(np.nan_to_num(curves), 0.0, None), efficacies


def channels_film(width: int, height: int, rfilter: str = "gaussian") -> tuple[dict, np.ndarray]:
    """(a ``specfilm`` with all of ``VISION_CHANNELS`` as bands, (7,) scale factors from its
    values to the absolute channels). Each band is the integral of L times its curve, so X, Y,
    Z scale by K_m exactly: no film normalisation enters."""
    _, efficacies = vision_sensitivities()
    return vision_film(width, height, rfilter, first=0), np.array(
        [K_M] * 3 + list(efficacies[3:]))


def xyz_film(width: int, height: int, rfilter: str = "gaussian") -> dict:
    """Mitsuba's spectral ``hdrfilm`` in XYZ (film Y = integral(ybar L) / integral(ybar))."""
    return {"type": "hdrfilm", "width": int(width), "height": int(height),
            "pixel_format": "xyz", "component_format": "float32", "rfilter": {"type": rfilter}}


def vision_film(width: int, height: int, rfilter: str = "gaussian", first: int = 3) -> dict:
    """A Mitsuba ``specfilm`` with one band per vision channel from ``VISION_CHANNELS[first]``
    (3: the bands after X, Y, Z; 0: all seven, so that one pass renders every channel)."""
    curves, _ = vision_sensitivities()
    wavelengths = ", ".join(f"{w:g}" for w in WAVELENGTHS_NM)
    film = {"type": "specfilm", "width": int(width), "height": int(height),
            "component_format": "float32", "rfilter": {"type": rfilter}}
    for index, (name, curve) in list(enumerate(zip(VISION_CHANNELS, curves)))[first:]:
        film[f"band{index:02d}_{name.replace('.', '_')}"] = {
            "type": "irregular", "wavelengths": wavelengths,
            "values": ", ".join(f"{v:.6g}" for v in curve)}
    return film
