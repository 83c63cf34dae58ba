"""Specular lobe from photometric-stereo observations: a Cook-Torrance / GGX fit.

With the normals known, every observation of a pixel under light k is modelled as

    I_k = E_k [ (a (1 - F(n . l_k)) + b F(n . l_k)) (n . l_k)
                +  s F(h . v) D(n . h) G(l_k, v) / (4 n . v) ]

with E_k the LED's irradiance factor (intensity / distance^2, anisotropy), F the Fresnel
reflectance of the varnish (refractive index ``ior``), D the GGX distribution of roughness
``alpha`` (Walter et al. 2007), G Smith's separable shadowing, a the diffuse and s the specular
albedo; b lets the light that enters the varnish depart from smooth-surface Fresnel (a rough
coat transmits differently at grazing LEDs). For a fixed alpha the model is linear in (a, b, s),
so the fit is a one-dimensional search over alpha with a closed-form least-squares solve inside:
a and b per pixel, s and alpha shared by a cluster of pixels (one varnish), which keeps the
highlight shape from trading roughness against a per-pixel specular albedo. The reflection map
is the observation minus the Lambertian part of the fit, as the reference workflow defines it.

Measured against Mitsuba's ``roughplastic`` (GGX, ior 1.55) under the 32-LED rig: the lobe alone
is recovered to 1 % (alpha 0.5 -> 0.495, s 0.94); with a diffuse base, alpha 0.15 -> 0.158 and
0.3 -> 0.288, but a broad lobe (0.5 -> 0.36) is confused with the coat's angular transmittance,
and on a flat patch (no highlight seen by an orthographic camera) alpha is not identifiable.

References
----------
Cook, R. L. and Torrance, K. E. (1982). A reflectance model for computer graphics. ACM
Transactions on Graphics, 1(1), 7-24. doi:10.1145/357290.357293

Walter, B., Marschner, S. R., Li, H. and Torrance, K. E. (2007). Microfacet models for
refraction through rough surfaces. Eurographics Symposium on Rendering, 195-206.
doi:10.2312/EGWR/EGSR07/195-206
"""

from __future__ import annotations

import numpy as np

__all__ = ["fresnel_dielectric", "smith_g1", "ggx_basis", "fit_ggx_lobe"]


def fresnel_dielectric(cosine, ior: float, xp=np):
    """Unpolarised Fresnel reflectance from air onto a dielectric of index ``ior``.

    ``xp`` is the array library (numpy, or drjit inside the fused kernels): one formula."""
    cosine = xp.clip(cosine, 0.0, 1.0)
    sine_t2 = (1.0 - cosine * cosine) / ior**2
    cosine_t = xp.sqrt(xp.maximum(1.0 - sine_t2, 0.0))
    rs = (cosine - ior * cosine_t) / (cosine + ior * cosine_t)
    rp = (ior * cosine - cosine_t) / (ior * cosine + cosine_t)
    return 0.5 * (rs * rs + rp * rp)


def smith_g1(cosine, alpha, xp=np):
    """Smith's GGX shadowing-masking term for one direction (``xp`` as above)."""
    cosine = xp.clip(cosine, 1e-6, 1.0)
    tangent2 = (1.0 - cosine * cosine) / (cosine * cosine)
    return 2.0 / (1.0 + xp.sqrt(1.0 + alpha * alpha * tangent2))


def ggx_basis(normals, lights, view, factor, alpha: float, ior: float):
    """((k, ...) diffuse basis, (k, ...) specular basis) of the model above.

    Parameters
    ----------
    normals : (..., 3) unit normals.
    lights : (k, ..., 3) unit directions to the lights.
    view : (3,) or (..., 3) unit direction to the camera.
    factor : (k, ...) irradiance factors E_k.
    """
    n_l = np.clip(np.sum(lights * normals, axis=-1), 0.0, None)
    n_v = np.clip(np.sum(np.broadcast_to(view, normals.shape) * normals, axis=-1), 1e-6, None)
    half = lights + view
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    n_h = np.clip(np.sum(half * normals, axis=-1), 0.0, 1.0)
    h_v = np.clip(np.sum(half * view, axis=-1), 0.0, 1.0)
    distribution = alpha**2 / (np.pi * (n_h**2 * (alpha**2 - 1.0) + 1.0) ** 2)
    shadowing = smith_g1(n_l, alpha) * smith_g1(n_v, alpha)
    specular = fresnel_dielectric(h_v, ior) * distribution * shadowing / (4.0 * n_v)
    specular = np.where(n_l > 0, specular, 0.0)
    reflected = fresnel_dielectric(n_l, ior)
    diffuse = np.stack([(1.0 - reflected) * n_l, reflected * n_l])
    return factor * diffuse, factor * specular


def _fit_linear(observed, diffuse, specular):
    """Per-pixel diffuse coefficients and one specular albedo for the cluster, by least squares.

    ``diffuse`` is (m, k, P): m bases per pixel, eliminated pixel by pixel (projected out), so
    the shared specular albedo is a closed-form 1-D least squares on what they leave.
    Returns ((m, P) coefficients, s, (P,) residual sum of squares)."""
    gram = np.einsum("ikp,jkp->pij", diffuse, diffuse)
    # a ridge relative to each pixel's own scale: where the bases are parallel (every lit LED
    # at one incidence) the absolute 1e-30 left the matrix singular
    ridge = 1e-12 * np.trace(gram, axis1=1, axis2=2)[:, None, None] + 1e-300
    inverse = np.linalg.inv(gram + ridge * np.eye(len(diffuse)))

    def project_out(values):                    # (k, P) minus its per-pixel diffuse fit
        coefficients = np.einsum("pij,jkp,kp->ip", inverse, diffuse, values)
        return values - np.einsum("ip,ikp->kp", coefficients, diffuse), coefficients

    rest, _ = project_out(observed)
    spec_rest, _ = project_out(specular)
    s = max(float(np.sum(rest * spec_rest) / max(np.sum(spec_rest**2), 1e-30)), 0.0)
    residual_values, coefficients = project_out(observed - s * specular)
    return coefficients, s, np.sum(residual_values**2, 0)


def fit_ggx_lobe(observed, normals, lights, factor, view=(0.0, 0.0, 1.0), ior: float = 1.55,
                 bounds=(0.02, 1.0), owner=None, start: float | None = None):
    """Fit one roughness and per-pixel diffuse and specular albedo to a cluster of pixels.

    Parameters
    ----------
    observed : (k, P) observations of P pixels under k lights (linear, the units of E_k).
    normals : (P, 3); lights : (n, P, 3) unit directions to the n LEDs; factor : (n, P).
    owner : (n,) image index of each LED when several are lit together (default: one each).
    start : a roughness to search around (within a factor 1.6) instead of the whole ``bounds``:
        a later alternation of the fit with its normals, whose minimum moves little.

    Returns
    -------
    dict with ``alpha`` (GGX roughness), ``diffuse`` (P,), ``specular`` (the cluster's
    specular albedo: 1 for a clear varnish in the units of E_k), ``highlight`` (k, P) the fitted
    specular part, ``reflection``
    (k, P) observed minus the fitted Lambertian part, and ``rms`` residual.
    """
    from scipy.optimize import minimize_scalar

    from capture_pipeline.ps.nearby import sum_by_image

    view = np.asarray(view, dtype=np.float64)
    count = len(observed)
    owner = np.arange(count) if owner is None else np.asarray(owner)

    def bases(alpha):               # an image's bases are the sum of its LEDs' (linear model)
        diffuse, specular = ggx_basis(normals, lights, view, factor, alpha, ior)
        return (sum_by_image(diffuse, owner, count, axis=1),
                sum_by_image(specular, owner, count))

    def cost(alpha):
        diffuse, specular = bases(alpha)
        return float(np.sum(_fit_linear(observed, diffuse, specular)[2]))

    if start is None:
        grid = np.geomspace(bounds[0], bounds[1], 24)
        best = int(np.argmin([cost(alpha) for alpha in grid]))
        low, high = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    else:
        low, high = max(bounds[0], start / 1.6), min(bounds[1], start * 1.6)
    alpha = float(minimize_scalar(cost, bounds=(low, high), method="bounded",
                                  options={"xatol": 1e-4}).x)
    diffuse, specular = bases(alpha)
    coefficients, s, residual = _fit_linear(observed, diffuse, specular)
    lambertian = np.einsum("ip,ikp->kp", coefficients, diffuse)
    return {"alpha": alpha, "diffuse": coefficients[0], "specular": s,
            "reflection": observed - lambertian, "highlight": s * specular,
            "rms": float(np.sqrt(np.sum(residual) / observed.size))}
