"""The reference real-time shader, in numpy: Lambert diffuse plus Cook-Torrance GGX specular.

This is equation (1) of the reference workflow, the model a Unity or Three.js viewer of a
painting computes per pixel, for point-like lights:

    L_o = sum over lights  E_l(n . l) [ albedo / pi * k_d + D(h) G2(l, v) F(v . h) / (4 (n.l)(n.v)) ]

* ``D``: GGX / Trowbridge-Reitz distribution with ``alpha = roughness^2`` (Walter et al. 2007);
* ``G2``: Smith height-correlated masking-shadowing, ``1 / (1 + Lambda(l) + Lambda(v))``
  (Heitz 2014);
* ``F``: the exact unpolarised Fresnel reflectance of a dielectric of index ``ior``;
* ``E_l = I_l / d^2``: the illuminance of a point light of intensity ``I_l`` (for a sphere light
  ``I = L pi r^2``, exact for its diffuse part).

A metal (``metal_f0`` given where a pixel is one) has no diffuse term and Schlick's Fresnel
``F0 + (1 - F0)(1 - v.h)^5`` per colour channel, ``F0`` its normal-incidence reflectance: the
real-time approximation of a conductor (or of lightsim's coated conductor, whose F0 then holds
the coat's reflection and absorption; the coat's own mirror glint and the light it sends back
down are not in it).

``k_d`` selects the diffuse weighting: ``"reference"`` is equation (1) as published (``k_d = 1``);
``"coat"`` is what Mitsuba's ``roughplastic`` does for a varnish over paint, the diffuse light
crossing the rough interface twice, ``k_d = T(n.l) T(n.v) / (eta^2 (1 - F_dr))`` with
``T = 1 - R`` (R the single-scattering GGX reflectance of the interface) and ``F_dr`` its
cosine-weighted internal reflectance. The difference between the two is the real disagreement
between the reference shader and the physically based ground truth: at roughness 0.3 the coat
darkens the paint by about 10 %.

References
----------
Walter, B., Marschner, S., Li, H. and Torrance, K. (2007). Microfacet Models for Refraction
through Rough Surfaces. EGSR. doi:10.2312/EGWR/EGSR07/195-206
Heitz, E. (2014). Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs.
Journal of Computer Graphics Techniques, 3(2), 48-107.
Cook, R. L. and Torrance, K. E. (1982). A Reflectance Model for Computer Graphics. ACM
Transactions on Graphics, 1(1), 7-24. doi:10.1145/357290.357293
Schlick, C. (1994). An Inexpensive BRDF Model for Physically-based Rendering. Computer
Graphics Forum, 13(3), 233-246. doi:10.1111/1467-8659.1330233
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["PointLight", "fresnel_dielectric", "fresnel_schlick", "ggx_distribution",
           "smith_lambda",
           "rough_reflectance", "internal_diffuse_reflectance", "DIFFUSE_MODELS", "shade"]


@dataclass
class PointLight:
    """A point-like light: ``position`` (3,) metres, ``intensity_rgb`` (3,) linear Rec.709
    luminous-intensity-scaled RGB (cd per unit colour)."""

    position: np.ndarray
    intensity_rgb: np.ndarray


def fresnel_dielectric(cos_i: np.ndarray, eta: float) -> np.ndarray:
    """Unpolarised Fresnel reflectance from outside (index 1) onto index ``eta``."""
    cos_i = np.clip(cos_i, 1e-9, 1.0)
    sin_t2 = (1.0 - cos_i**2) / eta**2
    cos_t = np.sqrt(np.clip(1.0 - sin_t2, 0.0, 1.0))
    r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    r_p = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return np.where(sin_t2 >= 1.0, 1.0, 0.5 * (r_s**2 + r_p**2))


def fresnel_schlick(cos_i: np.ndarray, f0: np.ndarray) -> np.ndarray:
    """Schlick's approximation ``F0 + (1 - F0)(1 - cos)^5``; ``cos_i`` (...), ``f0`` (..., 3)."""
    weight = (1.0 - np.clip(cos_i, 0.0, 1.0)) ** 5
    return f0 + (1.0 - f0) * weight[..., None]


def ggx_distribution(cos_h: np.ndarray, alpha) -> np.ndarray:
    """GGX normal distribution D(h) for ``cos_h = n . h``."""
    a2 = np.asarray(alpha) ** 2
    denom = cos_h**2 * (a2 - 1.0) + 1.0
    return a2 / (np.pi * denom**2)


def smith_lambda(cos_theta: np.ndarray, alpha) -> np.ndarray:
    """GGX Smith Lambda of a direction at ``cos_theta`` from the normal."""
    cos2 = np.clip(cos_theta, 1e-7, 1.0) ** 2
    tan2 = (1.0 - cos2) / cos2
    return 0.5 * (-1.0 + np.sqrt(1.0 + np.asarray(alpha) ** 2 * tan2))


@lru_cache(maxsize=64)
def _rough_reflectance_table(alpha: float, eta: float, size: int = 32) -> np.ndarray:
    """Directional albedo of the single-scattering GGX reflection lobe of a dielectric
    interface (Smith separable masking, exact Fresnel), on ``mu = linspace(0, 1, size)``.

    Estimated with deterministic stratified samples of the half vector drawn from D:
    ``R(mu) = E[F G (wi . h) / (mu cos_h)]``."""
    n = 64
    u1, u2 = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
    u1, u2 = u1.ravel(), u2.ravel()
    tan2_h = alpha**2 * u1 / (1.0 - u1)
    cos_h = 1.0 / np.sqrt(1.0 + tan2_h)
    sin_h = np.sqrt(1.0 - cos_h**2)
    phi = 2.0 * np.pi * u2
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)
    table = np.empty(size)
    for k, mu in enumerate(np.linspace(1e-4, 1.0, size)):
        wi = np.array([np.sqrt(1.0 - mu**2), 0.0, mu])
        wi_h = h @ wi
        wo = 2.0 * wi_h[:, None] * h - wi
        ok = (wi_h > 0) & (wo[:, 2] > 0)
        g = 1.0 / ((1.0 + smith_lambda(np.full_like(wi_h, mu), alpha))
                   * (1.0 + smith_lambda(np.clip(wo[:, 2], 1e-7, 1), alpha)))
        f = fresnel_dielectric(np.clip(wi_h, 0, 1), eta)
        table[k] = np.mean(np.where(ok, f * g * wi_h / (mu * cos_h), 0.0))
    return table


def rough_reflectance(mu, alpha: float, eta: float) -> np.ndarray:
    """Single-scattering GGX reflectance of an interface at incidence ``mu`` (cos theta)."""
    table = _rough_reflectance_table(round(float(alpha), 6), round(float(eta), 6))
    return np.interp(np.clip(mu, 0.0, 1.0), np.linspace(1e-4, 1.0, table.size), table)


def internal_diffuse_reflectance(alpha: float, eta: float) -> float:
    """Cosine-weighted hemispherical average of the interface's reflectance seen from inside
    (relative index ``1/eta``): ``2 integral R(mu) mu dmu``."""
    mu = np.linspace(1e-4, 1.0, 32)
    return float(2.0 * np.trapezoid(rough_reflectance(mu, alpha, 1.0 / eta) * mu, mu))


def _kd_reference(cos_l, cos_v, alpha, eta):
    return np.ones_like(cos_l)


def _kd_coat(cos_l, cos_v, alpha, eta):
    t_l = 1.0 - rough_reflectance(cos_l, alpha, eta)
    t_v = 1.0 - rough_reflectance(cos_v, alpha, eta)
    return t_l * t_v / (eta**2 * (1.0 - internal_diffuse_reflectance(alpha, eta)))


DIFFUSE_MODELS = {"reference": _kd_reference, "coat": _kd_coat}
"""Diffuse weighting k_d: equation (1) as published, or a varnish crossed twice."""


def shade(position, normal, albedo, roughness, ior, camera_position, lights,
          diffuse_model: str = "reference", fresnel: bool = True,
          metal_f0=None) -> np.ndarray:
    """Outgoing radiance towards the camera, per pixel.

    Parameters
    ----------
    position, normal : (H, W, 3) float
        World positions (m) and unit shading normals.
    albedo : (H, W, 3) float
        Linear Rec.709 diffuse albedo.
    roughness, ior : (H, W) float
        Perceptual roughness (``alpha = roughness^2``) and refractive index per pixel.
    camera_position : (3,) float, m
    lights : list of PointLight
    diffuse_model : {"reference", "coat"}
    fresnel : bool
        False replaces F by 1 (a deliberately wrong shader, for validation tests).
    metal_f0 : (H, W, 3) float, optional
        A metal's normal-incidence reflectance (linear Rec.709) where the pixel is a metal,
        NaN elsewhere.

    Returns
    -------
    (H, W, 3) float, linear Rec.709 radiance on the cd/m^2 scale. NaN where ``normal`` is NaN.
    """
    kd_model = DIFFUSE_MODELS[diffuse_model]
    view = np.asarray(camera_position)[None, None, :] - position
    view /= np.linalg.norm(view, axis=2, keepdims=True)
    alpha = np.maximum(np.asarray(roughness, dtype=np.float64) ** 2, 1e-4)
    cos_v = np.sum(normal * view, axis=2)
    radiance = np.zeros_like(position, dtype=np.float64)
    for light in lights:
        to_light = np.asarray(light.position)[None, None, :] - position
        distance2 = np.sum(to_light**2, axis=2)
        l_dir = to_light / np.sqrt(distance2)[..., None]
        cos_l = np.sum(normal * l_dir, axis=2)
        lit = (cos_l > 0) & (cos_v > 0)
        half = l_dir + view
        half /= np.linalg.norm(half, axis=2, keepdims=True)
        cos_h = np.clip(np.sum(normal * half, axis=2), 0.0, 1.0)
        cos_vh = np.clip(np.sum(view * half, axis=2), 0.0, 1.0)
        eta = np.asarray(ior, dtype=np.float64)
        f = fresnel_dielectric(cos_vh, eta) if fresnel else np.ones_like(cos_vh)
        g2 = 1.0 / (1.0 + smith_lambda(cos_l, alpha) + smith_lambda(cos_v, alpha))
        lobe = ggx_distribution(cos_h, alpha) * g2 / np.maximum(4 * cos_l * cos_v, 1e-7)
        specular = lobe * f
        kd = np.ones_like(cos_l)
        eta_map = np.broadcast_to(eta, cos_l.shape)
        alpha_map = np.broadcast_to(alpha, cos_l.shape)
        finite = np.isfinite(eta_map) & np.isfinite(alpha_map)
        for a, n in {(float(a), float(n)) for a, n in zip(alpha_map[finite], eta_map[finite])}:
            mask = finite & (alpha_map == a) & (eta_map == n)
            kd[mask] = 1.0 if n == 1.0 else kd_model(np.clip(cos_l[mask], 0, 1),
                                                     np.clip(cos_v[mask], 0, 1), a, n)
        brdf = albedo / np.pi * kd[..., None] + specular[..., None]
        if metal_f0 is not None:
            metal = np.isfinite(metal_f0[..., 0])
            conductor = fresnel_schlick(cos_vh, np.nan_to_num(metal_f0)) * lobe[..., None]
            brdf = np.where(metal[..., None], conductor, brdf)
        irradiance = np.where(lit, cos_l / distance2, 0.0)
        radiance += brdf * irradiance[..., None] * np.asarray(light.intensity_rgb)[None, None, :]
    return radiance
