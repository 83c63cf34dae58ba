"""What photometric stereo sees of a varnished paint: the coat's transmission at the rig.

Photometric stereo's albedo is the diffuse light that leaves a varnished painting, which is
what glTF and UsdPreviewSurface clients take a base colour to be, and what the asset's
UsdPreviewSurface carries. A renderer that models the varnish as a coat over the paint
(lightsim's ``varnished_paint``, Mitsuba's ``roughplastic``: GGX of roughness ``alpha``, index
``ior``, ``nonlinear`` off) needs the base beneath it instead: light crosses the interface
twice and part of it is reflected back inside (Weidlich and Wilkie 2007), so the base reflects
about 1.45 times the albedo at GGX 0.25, ior 1.55, under the reference rig.

The coat's diffuse lobe separates into one factor per direction,

    f(l, v) = base / pi * g(n . l) g(n . v),   g(mu) = T(mu) / (eta sqrt(1 - F_dr)),

with T the rough interface's transmittance and F_dr its internal diffuse reflectance.
:func:`coat_factor` tabulates g by evaluating Mitsuba's own BSDF, so the base is taken from
exactly the coat the renderer puts back. A least-squares photometric stereo over lights k of
irradiance factors E_k then reads, per pixel,

    albedo = base * g(n . v) * sum_k w_k g(n . l_k) / sum_k w_k,   w_k = (E_k n . l_k)^2

over the lit lights (:func:`rig_transmission`); the stage reports its mean over a sample of
pixels, each with its material's fitted roughness (:func:`sampled_transmission`), in the
albedo's metadata, and the asset divides it out for lightsim's renderer only.

References
----------
Weidlich, A. and Wilkie, A. (2007). Arbitrarily layered micro-facet surfaces. GRAPHITE '07,
171-178. doi:10.1145/1321261.1321292

Jakob, W., Speierer, S., Roussel, N., Nimier-David, M., Vicini, D., Zeltner, T., Nicolet, B.,
Crespo, M., Leroy, V. and Zhang, Z. (2022). Mitsuba 3 renderer. https://mitsuba-renderer.org
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["COAT_SAMPLES", "coat_factor", "rig_transmission", "sampled_transmission"]

COAT_SAMPLES = 65
"""Cosines at which g is tabulated (0 ... 1, uniform; linear interpolation between)."""


def _roughplastic(mi, alpha: float, ior: float):
    return mi.load_dict({"type": "roughplastic", "distribution": "ggx", "alpha": float(alpha),
                         "int_ior": float(ior), "nonlinear": False,
                         "diffuse_reflectance": {"type": "uniform", "value": 1.0},
                         "specular_reflectance": {"type": "uniform", "value": 0.0}})


def _diffuse_over_lambert(mi, bsdf, mu_light: np.ndarray, mu_view: float) -> np.ndarray:
    """f(l, v) / (cos(l) / pi) of ``bsdf`` for lights at cosines ``mu_light``, view at
    ``mu_view``, both in one plane (the lobe is isotropic)."""
    sin_light = np.sqrt(np.maximum(1.0 - mu_light**2, 0.0))
    sin_view = np.sqrt(max(1.0 - mu_view**2, 0.0))
    context = mi.BSDFContext()
    if mi.variant().startswith("scalar"):
        values = []
        for mu, sine in zip(mu_light.tolist(), sin_light.tolist()):
            si = mi.SurfaceInteraction3f()
            si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
            si.wi = mi.Vector3f(sin_view, 0.0, mu_view)
            si.wavelengths = mi.Spectrum(550.0) if mi.is_spectral else si.wavelengths
            values.append(float(bsdf.eval(context, si, mi.Vector3f(-sine, 0.0, mu))[0]))
        response = np.array(values)
    else:
        n = len(mu_light)
        si = mi.SurfaceInteraction3f()
        si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
        si.wi = mi.Vector3f(np.full(n, sin_view), np.zeros(n), np.full(n, mu_view))
        if mi.is_spectral:
            si.wavelengths = mi.Spectrum(550.0)
        value = bsdf.eval(context, si, mi.Vector3f(-sin_light, np.zeros(n), mu_light))
        response = np.array(value[0], dtype=np.float64).reshape(n)
    return response * np.pi / mu_light


@lru_cache(maxsize=64)
def _table(alpha: float, ior: float) -> np.ndarray:
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    bsdf = _roughplastic(mi, max(alpha, 1e-3), ior)
    mu = np.linspace(0.0, 1.0, COAT_SAMPLES)
    mu[0] = 1e-3                            # f / cos is finite there; cos 0 divides by zero
    at_normal = _diffuse_over_lambert(mi, bsdf, np.array([1.0]), 1.0)[0]
    return _diffuse_over_lambert(mi, bsdf, mu, 1.0) / np.sqrt(at_normal)


def coat_factor(mu, alpha: float, ior: float) -> np.ndarray:
    """g(mu): the coat's diffuse factor per direction (module docstring), at cosines ``mu``
    (any shape; clipped to [0, 1]), for GGX ``alpha`` and index ``ior`` (1: no coat, g = 1)."""
    mu = np.clip(np.asarray(mu, dtype=np.float64), 0.0, 1.0)
    if abs(float(ior) - 1.0) < 1e-6:
        return np.ones_like(mu)
    table = _table(round(float(alpha), 6), round(float(ior), 6))
    return np.interp(mu, np.linspace(0.0, 1.0, COAT_SAMPLES), table)


def rig_transmission(normals, view, unit, factor, alpha: float, ior: float) -> np.ndarray:
    """(...) albedo photometric stereo sees over the base, per pixel (module docstring): NaN
    where no light reaches the normal or the normal faces away from the camera (a failed fit).

    Parameters
    ----------
    normals : (..., 3) float
        Unit normals (NaN where undefined: NaN out).
    view : (3,) or (..., 3) float
        Unit directions towards the camera.
    unit, factor : (k, ..., 3) and (k, ...) float
        Each light's unit direction and irradiance factor at each pixel.
    alpha, ior : float
        The varnish's GGX roughness and refractive index.
    """
    normals = np.asarray(normals, dtype=np.float32)
    cosines = np.einsum("k...j,...j->k...", np.asarray(unit, dtype=np.float32), normals)
    lit = np.clip(cosines, 0.0, None)
    weights = (np.asarray(factor, dtype=np.float32) * lit) ** 2
    total = np.sum(weights, axis=0)
    seen = np.sum(weights * coat_factor(lit, alpha, ior), axis=0) / np.where(total > 0, total, 1)
    mu_view = np.einsum("...j,...j->...", normals, np.broadcast_to(view, normals.shape))
    return np.where((total > 0) & (mu_view > 0), seen * coat_factor(mu_view, alpha, ior), np.nan)


def sampled_transmission(normals, alpha, view, unit, factor, ior: float) -> dict | None:
    """The coat's transmission over a sample of pixels, for the stage's report and the albedo's
    metadata (``varnish``): its mean, which the asset divides out (:mod:`lightsim.usd.layered`,
    ``varnished_paint``), and its 1st and 99th percentiles, over the pixels where it is defined
    (:func:`rig_transmission`); None where it is defined nowhere.

    Parameters
    ----------
    normals : (P, 3) float
        The sampled pixels' unit normals.
    alpha : (P,) float
        Their GGX roughness (the fitted lobe of their material).
    view, unit, factor : (P, 3), (k, P, 3), (k, P) float
        As :func:`rig_transmission` takes them.
    ior : float
    """
    transmission = np.empty(len(normals))
    for value in np.unique(alpha):
        where = alpha == value
        transmission[where] = rig_transmission(normals[where], view[where], unit[:, where],
                                               factor[:, where], float(value), ior)
    defined = np.isfinite(transmission)
    if not defined.any():
        return None
    transmission, alpha = transmission[defined], np.asarray(alpha)[defined]
    return {"ior": float(ior), "alpha": round(float(np.mean(alpha)), 4),
            "transmission": round(float(np.mean(transmission)), 4),
            "transmission_p1_p99": [round(float(np.percentile(transmission, q)), 4)
                                    for q in (1, 99)],
            "pixels": int(defined.sum()), "undefined": int((~defined).sum())}
