"""The viewer's rod signal: scotopic luminance per pixel from RGB materials and spectral lights.

The viewer shades in linear Rec.709, but the mesopic and scotopic models of ``lightsim
tonemap`` need each pixel's scotopic luminance (CIE 1951 V', 1700 lm/W), which no RGB triple
holds: a reddish wall under candlelight and a bluish one reflect very different rod signals
for the same luminance. The viewer computes it alongside its colour, in the float target's
alpha channel: each light carries its *scotopic intensity* ``I_s = 1700 integral(I V')`` and
each material a *scotopic albedo under that light*, the fraction of the light's rod signal the
surface reflects,

    rho_s = integral(rho(lambda) I(lambda) V'(lambda)) / integral(I V'),

where ``rho(lambda)`` is the reflectance the path tracer gives an RGB albedo (Mitsuba's
spectral upsampling, Jakob and Hanika 2019). ``rho_s`` is close to linear in the albedo, so the
viewer takes it as ``w . rgb`` with ``w`` (:func:`rod_weights`) fitted by least squares over
albedos spanning the unit cube, one ``w`` per light spectrum. The coat's specular reflection is
spectrally flat and reflects the scotopic intensity as it is.

References
----------
Jakob, W. and Hanika, J. (2019). A low-dimensional function space for efficient spectral
upsampling. Computer Graphics Forum, 38(2), 147-155. doi:10.1111/cgf.13626
CIE 1951 scotopic luminous efficiency function (CIE 015:2018, table 2).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["FIT_ALBEDOS", "scotopic_intensity", "rod_weights"]

FIT_ALBEDOS = 5
"""Albedos per axis of the unit cube the weights are fitted over (5^3 = 125)."""


def _v_prime() -> np.ndarray:
    """(471,) CIE 1951 V' on 360-830 nm."""
    from lightsim.mitsuba.film import vision_sensitivities

    return vision_sensitivities()[0][3]


def scotopic_intensity(intensity: np.ndarray) -> float:
    """Scotopic intensity (scotopic cd) of a spectral intensity (471,) in W sr^-1 nm^-1."""
    from abacus.photometry import K_M_SCOTOPIC
    from lightsim.mitsuba.spectra import WAVELENGTHS_NM

    return float(K_M_SCOTOPIC * np.trapezoid(np.asarray(intensity) * _v_prime(),
                                             WAVELENGTHS_NM))


@lru_cache(maxsize=1)
def _upsampled() -> tuple[np.ndarray, np.ndarray]:
    """((K, 3) linear Rec.709 albedos, (K, 471) the reflectances the path tracer gives them)."""
    from lightsim.mitsuba.spectra import upsampled_reflectance

    levels = np.linspace(0.0, 1.0, FIT_ALBEDOS)
    albedos = np.stack(np.meshgrid(levels, levels, levels, indexing="ij"), -1).reshape(-1, 3)
    return albedos, np.asarray([upsampled_reflectance(rgb) for rgb in albedos])


def rod_weights(intensity: np.ndarray) -> np.ndarray:
    """(3,) ``w`` with ``w . rgb`` the scotopic albedo, under a light of spectral intensity
    (471,) (any scale), of a material of linear Rec.709 albedo ``rgb``."""
    albedos, reflectances = _upsampled()
    signal = np.asarray(intensity, np.float64) * _v_prime()
    total = signal.sum()
    if total <= 0:
        return np.array([0.2126, 0.7152, 0.0722])
    scotopic_albedo = reflectances @ signal / total
    return np.linalg.lstsq(albedos, scotopic_albedo, rcond=None)[0]
