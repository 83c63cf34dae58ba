"""The one place where spectra become Mitsuba spectra, and where photometric units are fixed.

Mitsuba's spectral variants carry radiance in W m^-2 sr^-1 nm^-1 (area emitters), W sr^-1 nm^-1
(``point``) and W m^-2 nm^-1 (``directional``). Photometry follows CIE 015:2018: luminance
``L_v = K_m * integral(V(lambda) L(lambda) dlambda)`` with ``K_m = 683 lm/W`` and V the CIE 1931
2-degree ``ybar``. Mitsuba's ``hdrfilm`` in XYZ mode divides by ``integral(ybar)``, so a film
value Y is ``Y * K_m * integral(ybar)`` cd/m^2 (see ``LUMINANCE_PER_FILM_Y``).

RGB light colours are uplifted with the sRGB basis of Mallett and Yuksel (2019) times CIE D65, the
uplift the UsdLux specification asks for (it round-trips under the D65 rendering illuminant).

References
----------
Mallett, I. and Yuksel, C. (2019). Spectral Primary Decomposition for Rendering with sRGB
Reflectance. Eurographics Symposium on Rendering. doi:10.2312/sr.20191216
CIE 015:2018 Colorimetry, 4th edition. doi:10.25039/TR.015.2018
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from abacus.colorimetry import WAVELENGTHS_NM
from abacus.photometry import K_M

__all__ = [
    "K_M",
    "WAVELENGTHS_NM",
    "LUMINANCE_PER_FILM_Y",  # noqa: F822 (computed on first access, see __getattr__)
    "MI_CIE_Y_INTEGRAL",
    "cmfs_xyz",
    "luminance",
    "luminance_of",
    "rgb_luminance",
    "sd_to_array",
    "rgb_emission_spectrum",
    "blackbody_emission_spectrum",
    "scaled_to_luminance",
    "mitsuba_spectrum",
    "upsampled_reflectance",
]


@lru_cache(maxsize=1)
def cmfs_xyz() -> np.ndarray:
    """CIE 1931 2-degree colour-matching functions on ``WAVELENGTHS_NM``, shape (471, 3)."""
    import colour

    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy()
    return cmfs.align(colour.SpectralShape(360, 830, 1)).values.astype(np.float64)


def _integrate(values: np.ndarray) -> np.ndarray:
    """Integral over ``WAVELENGTHS_NM`` (1 nm steps, trapezoidal), over the last axis."""
    return np.trapezoid(values, WAVELENGTHS_NM, axis=-1)


MI_CIE_Y_INTEGRAL = 106.7502593
"""Mitsuba's own integral of ybar, by which ``hdrfilm`` divides Y (``MI_CIE_Y_NORMALIZATION``
= 1 / 106.7502593 in include/mitsuba/core/spectrum.h). colour-science's 1 nm table integrates
to 106.857: using it would read 0.1 % high (measured on an integrating sphere)."""


def _luminance_per_film_y() -> float:
    return K_M * MI_CIE_Y_INTEGRAL


def luminance(radiance: np.ndarray) -> np.ndarray:
    """Luminance of spectral radiance sampled on ``WAVELENGTHS_NM``.

    Parameters
    ----------
    radiance : (..., 471) float, W m^-2 sr^-1 nm^-1 (or per-nm intensity, irradiance)

    Returns
    -------
    (...) float, cd/m^2 (or cd, lx for the other quantities)
    """
    return K_M * _integrate(np.asarray(radiance, dtype=np.float64) * cmfs_xyz()[:, 1])


def sd_to_array(sd) -> np.ndarray:
    """A colour ``SpectralDistribution`` sampled on ``WAVELENGTHS_NM`` (extrapolated flat)."""
    from abacus.colorimetry import on_grid

    return on_grid(sd, "edge")


def luminance_of(sd) -> float:
    """Photopic integral ``683 * integral(V * sd)`` of a colour SpectralDistribution."""
    return float(luminance(sd_to_array(sd)))


def scaled_to_luminance(shape: np.ndarray, target: float) -> np.ndarray:
    """``shape`` rescaled so that its photopic integral is ``target`` (cd/m^2, cd or lx)."""
    current = float(luminance(shape))
    if target == 0.0:
        return np.zeros_like(shape)
    if not np.isfinite(current) or current <= 0.0:
        raise ValueError("a spectrum with no photopic content cannot carry a luminance")
    return shape * (target / current)


@lru_cache(maxsize=1)
def _mallett_basis_d65() -> np.ndarray:
    """Mallett-Yuksel sRGB basis times D65 on ``WAVELENGTHS_NM``, shape (3, 471)."""
    import colour
    from colour.recovery import MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019

    basis = MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019.copy()
    basis.extrapolator_kwargs = {"method": "Constant", "left": None, "right": None}
    basis = basis.align(colour.SpectralShape(360, 830, 1)).values.T
    d65 = sd_to_array(colour.SDS_ILLUMINANTS["D65"])
    return basis * d65[None, :]


def rgb_luminance(rgb) -> float:
    """Relative luminance of a linear Rec.709 colour (ITU-R BT.709 weights)."""
    r, g, b = (float(c) for c in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def rgb_emission_spectrum(rgb, luminance_white_cd_m2: float) -> np.ndarray:
    """Spectral radiance of a UsdLux emission ``L_scalar * color``.

    Parameters
    ----------
    rgb : (3,) float
        Linear Rec.709 colour (the rendering colour space).
    luminance_white_cd_m2 : float
        ``L_scalar``: the luminance that colour (1, 1, 1) would have, cd/m^2.

    Returns
    -------
    (471,) float, W m^-2 sr^-1 nm^-1, whose luminance is ``L_scalar * Y(rgb)``.
    """
    rgb = np.asarray(rgb, dtype=np.float64).reshape(3)
    if np.any(rgb < 0):
        raise ValueError(f"light colour {tuple(rgb)} has a negative component")
    shape = rgb @ _mallett_basis_d65()
    return scaled_to_luminance(shape, luminance_white_cd_m2 * rgb_luminance(rgb))


def blackbody_emission_spectrum(temperature_K: float, rgb, luminance_white_cd_m2: float):
    """Planck radiance at ``temperature_K`` tinted by ``rgb``, luminance ``L * Y(rgb)``.

    UsdLux multiplies a luminance-normalised blackbody colour into the emission; spectrally that
    is the Planck shape itself, tinted by the uplifted reflectance-like basis of ``rgb``.
    """
    import colour
    from colour.recovery import MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019

    if not 1000.0 <= temperature_K <= 25000.0:
        raise ValueError(f"colorTemperature {temperature_K} K is outside 1000-25000 K")
    planck = colour.colorimetry.planck_law(WAVELENGTHS_NM * 1e-9, temperature_K) * 1e-9
    basis = MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019.copy()
    basis.extrapolator_kwargs = {"method": "Constant", "left": None, "right": None}
    basis = basis.align(colour.SpectralShape(360, 830, 1)).values.T
    rgb = np.asarray(rgb, dtype=np.float64).reshape(3)
    shape = planck * (rgb @ basis)
    return scaled_to_luminance(shape, luminance_white_cd_m2 * rgb_luminance(rgb))


def mitsuba_spectrum(values: np.ndarray) -> dict:
    """A Mitsuba ``regular`` spectrum dict for values sampled on ``WAVELENGTHS_NM``."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape != WAVELENGTHS_NM.shape:
        raise ValueError(f"spectrum must have {WAVELENGTHS_NM.size} samples, got {values.shape}")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ValueError("spectrum values must be finite and non-negative")
    return {
        "type": "regular",
        "wavelength_min": float(WAVELENGTHS_NM[0]),
        "wavelength_max": float(WAVELENGTHS_NM[-1]),
        "values": ", ".join(f"{v:.9g}" for v in values),
    }


def __getattr__(name):
    if name == "LUMINANCE_PER_FILM_Y":
        return _luminance_per_film_y()
    raise AttributeError(name)


def upsampled_reflectance(rgb) -> np.ndarray:
    """The reflectance Mitsuba's spectral variants give a linear Rec.709 albedo ``rgb`` (its
    ``srgb`` texture: Jakob and Hanika's sigmoid of a quadratic, ``S(c0 l^2 + c1 l + c2)``
    with ``S(x) = 1/2 + x / (2 sqrt(1 + x^2))``; an infinite ``c2`` is the constant 0 or 1),
    on ``WAVELENGTHS_NM``, shape (471,).

    References
    ----------
    Jakob, W. and Hanika, J. (2019). A low-dimensional function space for efficient spectral
    upsampling. Computer Graphics Forum, 38(2), 147-155. doi:10.1111/cgf.13626
    """
    from lightsim.mitsuba.variant import mitsuba

    mi = mitsuba()[0]
    c0, c1, c2 = mi.srgb_model_fetch(mi.ScalarColor3f(*[float(c) for c in rgb]))
    lam = np.asarray(WAVELENGTHS_NM, np.float64)
    if np.isinf(c2):
        return np.full_like(lam, 1.0 if c2 > 0 else 0.0)
    x = (c0 * lam + c1) * lam + c2
    return 0.5 + 0.5 * x / np.sqrt(1.0 + x * x)
