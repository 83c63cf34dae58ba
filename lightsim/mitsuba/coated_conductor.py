"""A conductor under an absorbing dielectric coat: silver leaf under a yellow varnish (corami),
gold leaf under nothing (mordant gilding).

Weidlich and Wilkie's (2007) layered model with one smooth coat. A ray meets the coat's smooth
interface (relative index ``eta``, Fresnel ``F``); the part ``F`` is reflected as a mirror (the
varnish's glint), the rest refracts, is attenuated by the coat on the way down and back up
(Beer-Lambert, single-pass normal-incidence transmittance ``T0``, path ``1/cos`` inside), and is
reflected by a rough conductor (GGX) whose complex index is the metal's divided by the coat's.
For outside directions ``wi``, ``wo`` and their refractions ``wi'``, ``wo'``:

    f(wi, wo) = (1 - F(wi)) (1 - F(wo)) T0^(1/cos wi' + 1/cos wo') f_base(wi', wo') / eta^2

(the ``1/eta^2`` is the solid-angle compression of the refraction, which makes the irradiance
on the base equal the transmitted irradiance). Light reflected back down by the coat's inside
is not followed (the model's one approximation: at normal incidence it loses
``F (1 - F)^2 R_base^2 T0^4 / (1 - F R_base T0^2)`` of the albedo, the rest of the geometric
series of inter-reflections; 3 % for silver under a clear coat of index 1.5). With ``eta`` 1
and ``T0`` 1 it is the base alone.

The coat's surface may be rough (``coat_alpha`` > 0): its reflection is then the microfacet
lobe ``F(wi.h) D(h) G(wi, wo) / (4 cos wi cos wo)`` (GGX, sampled by its visible normals) in
place of the mirror, chosen with the same probability ``F(wi)``, and the light entering the
coat still refracts through the mean surface (the lobe's shadowing loses a little at grazing
angles: 3.6 % of the albedo at 75 deg for alpha 0.05). Light sampling can evaluate a glossy
glint; a mirror's image of a small light (a candle flame) only BSDF sampling finds, as rare,
bright paths on every surface that faces the mirror.

The metal's index is Mitsuba's own table (``mitsuba/data/ior/<metal>.eta.spd`` and ``.k.spd``),
and the base is Mitsuba's ``roughconductor``.

References
----------
Weidlich, A. and Wilkie, A. (2007). Arbitrarily layered micro-facet surfaces. GRAPHITE '07,
171-178. doi:10.1145/1321261.1321292
Heitz, E. and d'Eon, E. (2014). Importance Sampling Microfacet-Based BSDFs using the
Distribution of Visible Normals. Computer Graphics Forum 33(4). doi:10.1111/cgf.12417
Walter, B., Marschner, S., Li, H. and Torrance, K. (2007). Microfacet Models for Refraction
through Rough Surfaces. EGSR. doi:10.2312/EGWR/EGSR07/195-206
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ["PLUGIN", "metal_index", "register", "coated_conductor_dict",
           "normal_incidence_reflectance"]

PLUGIN = "lightsim_coated_conductor"
"""The Mitsuba plugin name this module registers."""


@lru_cache(maxsize=None)
def metal_index(metal: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wavelengths nm, n, k) of ``metal`` from Mitsuba's tables, shape (N,) each.

    Raises
    ------
    ValueError
        Mitsuba has no table for ``metal``.
    """
    import mitsuba

    folder = Path(mitsuba.__file__).parent / "data" / "ior"
    tables = [folder / f"{metal}.{part}.spd" for part in ("eta", "k")]
    if not all(t.is_file() for t in tables):
        known = sorted({p.name.split(".")[0] for p in folder.glob("*.eta.spd")})
        raise ValueError(f"no complex index for conductor {metal!r}; Mitsuba has {known}")
    eta, k = (np.loadtxt(t, comments="#") for t in tables)
    return eta[:, 0], eta[:, 1], np.interp(eta[:, 0], k[:, 0], k[:, 1])


def normal_incidence_reflectance(metal: str, coat_ior: float = 1.0,
                                 coat_rgb=None) -> np.ndarray:
    """The model's reflectance at normal incidence for a smooth base, on 360-830 nm (1 nm),
    shape (471,): ``F + (1 - F)^2 R_base T0^2``, with ``F = ((eta - 1)/(eta + 1))^2``, the
    metal's Fresnel reflectance ``R_base = ((n - eta)^2 + k^2) / ((n + eta)^2 + k^2)`` against
    the coat, and ``T0`` the coat colour ``coat_rgb`` as Mitsuba upsamples it (None: clear)."""
    from lightsim.mitsuba.spectra import WAVELENGTHS_NM, upsampled_reflectance

    lam = np.asarray(WAVELENGTHS_NM, float)
    wavelengths, n, k = metal_index(metal)
    n, k = np.interp(lam, wavelengths, n), np.interp(lam, wavelengths, k)
    base = ((n - coat_ior) ** 2 + k**2) / ((n + coat_ior) ** 2 + k**2)
    fresnel = ((coat_ior - 1.0) / (coat_ior + 1.0)) ** 2
    t0 = 1.0 if coat_rgb is None else upsampled_reflectance(coat_rgb)
    return fresnel + (1.0 - fresnel) ** 2 * base * t0**2


def _regular(wavelengths, values) -> dict:
    """A Mitsuba ``regular`` spectrum on 360-830 nm, 1 nm: the table resampled onto the
    wavelengths lightsim renders."""
    grid = np.arange(360.0, 831.0, 1.0)
    return {"type": "regular", "wavelength_min": 360.0, "wavelength_max": 830.0,
            "values": ", ".join(f"{v:.6f}" for v in np.interp(grid, wavelengths, values))}


def coated_conductor_dict(metal: str, alpha: float, coat_ior: float = 1.5,
                          coat_transmittance=None, coat_alpha: float = 0.0) -> dict:
    """The Mitsuba dict of the plugin: ``metal`` (a Mitsuba table name), GGX ``alpha`` of the
    base, the coat's index, its single-pass normal-incidence transmittance (a Mitsuba
    texture or spectrum dict; None for a clear coat) and the GGX ``coat_alpha`` of its
    surface (0: a mirror)."""
    wavelengths, n, k = metal_index(metal)
    base = {"type": "roughconductor", "distribution": "ggx", "alpha": float(alpha),
            "eta": _regular(wavelengths, n / coat_ior),
            "k": _regular(wavelengths, k / coat_ior)}
    if coat_ior == 1.0 and coat_transmittance is None:
        return base                                          # no coat: the metal alone
    plugin = {"type": PLUGIN, "coat_ior": float(coat_ior), "base": base}
    if coat_alpha > 0.0:
        plugin["coat_alpha"] = float(coat_alpha)
    if coat_transmittance is not None:
        plugin["coat_transmittance"] = coat_transmittance
    return plugin


def _plugin_class(mi):
    import drjit as dr

    class CoatedConductor(mi.BSDF):
        """The layered BSDF (see the module)."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.eta = float(props.get("coat_ior", 1.5))
            if self.eta < 1.0:
                raise ValueError(f"{PLUGIN}: coat_ior {self.eta} must be at least 1")
            self.base = props.get("base")
            self.transmittance = (props.get_texture("coat_transmittance")
                                  if "coat_transmittance" in props else None)
            coat_alpha = float(props.get("coat_alpha", 0.0))
            if not 0.0 <= coat_alpha <= 1.0:
                raise ValueError(f"{PLUGIN}: coat_alpha {coat_alpha} must be in [0, 1]")
            # a rough coat: its reflection a GGX lobe (visible normals) that light sampling can
            # evaluate, where a mirror's reflection of a small flame only BSDF sampling finds
            self.coat = (mi.MicrofacetDistribution(mi.MicrofacetType.GGX, coat_alpha, True)
                         if coat_alpha > 0.0 else None)
            delta = mi.BSDFFlags.DeltaReflection | mi.BSDFFlags.FrontSide
            glossy = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            self.m_components = [delta if self.coat is None else glossy, glossy]
            self.m_flags = self.m_components[0] | glossy

        def _refract_in(self, w):
            """``w`` (outside, z > 0) refracted into the coat, pointing away from the
            surface, and the coat's Fresnel reflectance for it."""
            cos_theta = mi.Frame3f.cos_theta(w)
            fresnel = mi.fresnel(cos_theta, self.eta)[0] if self.eta > 1.0 else mi.Float(0.0)
            inv = 1.0 / self.eta
            # cos'^2 = 1 - (1 - cos^2) / eta^2, arranged to be exact for eta 1 at grazing angles
            cos_in = dr.safe_sqrt(self.eta * self.eta - 1.0 + cos_theta * cos_theta) * inv
            return mi.Vector3f(w.x * inv, w.y * inv, cos_in), fresnel

        def _attenuation(self, si, cos_in_i, cos_in_o, active):
            if self.transmittance is None:
                return mi.Spectrum(1.0)
            t0 = dr.clip(self.transmittance.eval(si, active), 1e-6, 1.0)
            # the cosines bounded away from 0: without a coat (eta 1) a grazing ray's 1/cos is
            # infinite and log(1) * inf a NaN
            path = dr.rcp(dr.maximum(cos_in_i, 1e-4)) + dr.rcp(dr.maximum(cos_in_o, 1e-4))
            return dr.exp(dr.log(t0) * path)

        def sample(self, ctx, si, sample1, sample2, active=True):
            active = active & (mi.Frame3f.cos_theta(si.wi) > 0)
            wi_in, f_i = self._refract_in(si.wi)
            mirror = sample1 < f_i
            inner = mi.SurfaceInteraction3f(si)
            inner.wi = wi_in
            base, base_weight = self.base.sample(
                ctx, inner, dr.clip((sample1 - f_i) / (1.0 - f_i), 0.0, 0.999999), sample2,
                active & ~mirror)
            cos_in_o = mi.Frame3f.cos_theta(base.wo)
            eta2 = self.eta * self.eta
            cos2_out = 1.0 - eta2 + eta2 * cos_in_o * cos_in_o   # < 0: reflected inside the coat
            leaves = (cos2_out > 0.0) & (cos_in_o > 0) & (base.pdf > 0)
            wo = mi.Vector3f(base.wo.x * self.eta, base.wo.y * self.eta, dr.safe_sqrt(cos2_out))
            if self.coat is not None:
                return self._sample_rough(ctx, si, mirror, wo, leaves, sample2, active)
            cos_o = mi.Frame3f.cos_theta(wo)
            f_o = mi.fresnel(cos_o, self.eta)[0] if self.eta > 1.0 else mi.Float(0.0)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = dr.select(mirror, mi.reflect(si.wi), wo)
            bs.pdf = dr.select(mirror, f_i, (1.0 - f_i) * base.pdf * cos_o
                               / (self.eta * self.eta * dr.maximum(cos_in_o, 1e-8)))
            bs.eta = 1.0
            bs.sampled_component = dr.select(mirror, mi.UInt32(0), mi.UInt32(1))
            bs.sampled_type = dr.select(mirror, mi.UInt32(+mi.BSDFFlags.DeltaReflection),
                                        mi.UInt32(+mi.BSDFFlags.GlossyReflection))
            weight = base_weight * (1.0 - f_o) * self._attenuation(
                si, wi_in.z, cos_in_o, active & ~mirror & leaves)
            weight = dr.select(mirror, mi.Spectrum(1.0), weight)
            ok = active & (mirror | leaves)
            bs.pdf = dr.select(ok, bs.pdf, 0.0)      # a base sample below the surface: NaN
            return bs, dr.select(ok, weight, 0.0)

        def _sample_rough(self, ctx, si, coat, base_wo, leaves, sample2, active):
            """The coat lobe chosen with probability F(wi) as the mirror was, else the base's
            direction ``base_wo`` (``leaves``: it left the coat); both lobes are glossy, so the
            sample's pdf and weight are the mixture's (eval / pdf)."""
            m, _ = self.coat.sample(si.wi, sample2)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = dr.select(coat, mi.reflect(si.wi, m), base_wo)
            value, pdf = self.eval_pdf(ctx, si, bs.wo, active)
            ok = active & (coat | leaves) & (pdf > 0) & (mi.Frame3f.cos_theta(bs.wo) > 0)
            bs.pdf = dr.select(ok, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_component = dr.select(coat, mi.UInt32(0), mi.UInt32(1))
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            return bs, dr.select(ok, value / dr.maximum(pdf, 1e-20), 0.0)

        def _coat_lobe(self, si, wo, active):
            """(value with the cosine, pdf) of the rough coat's reflection: F(wi.h) D G /
            (4 cos wi), its pdf the visible normals' D_wi(h) / (4 wo.h)."""
            h = dr.normalize(si.wi + wo)
            cos_h = dr.dot(si.wi, h)
            fresnel = mi.fresnel(cos_h, self.eta)[0] if self.eta > 1.0 else mi.Float(0.0)
            cos_i = mi.Frame3f.cos_theta(si.wi)
            value = fresnel * self.coat.eval(h) * self.coat.G(si.wi, wo, h) / (4.0 * cos_i)
            pdf = self.coat.pdf(si.wi, h) / (4.0 * dr.abs(dr.dot(wo, h)))
            ok = active & (cos_h > 0)
            return dr.select(ok, value, 0.0), dr.select(ok, pdf, 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            cos_o = mi.Frame3f.cos_theta(wo)
            active = active & (mi.Frame3f.cos_theta(si.wi) > 0) & (cos_o > 0)
            wi_in, f_i = self._refract_in(si.wi)
            wo_in, f_o = self._refract_in(wo)
            inner = mi.SurfaceInteraction3f(si)
            inner.wi = wi_in
            value, pdf = self.base.eval_pdf(ctx, inner, wo_in, active)
            # d omega' / d omega
            jacobian = cos_o / (self.eta * self.eta * dr.maximum(wo_in.z, 1e-8))
            value = value * (1.0 - f_i) * (1.0 - f_o) * jacobian * self._attenuation(
                si, wi_in.z, wo_in.z, active)
            pdf = pdf * (1.0 - f_i) * jacobian
            if self.coat is not None:
                coat_value, coat_pdf = self._coat_lobe(si, wo, active)
                value, pdf = value + coat_value, pdf + f_i * coat_pdf
            return dr.select(active, value, 0.0), dr.select(active, pdf, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return self.eval_pdf(ctx, si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self.eval_pdf(ctx, si, wo, active)[1]

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"CoatedConductor[coat_ior={self.eta}, base={self.base}]"

    return CoatedConductor


_REGISTERED: set[str] = set()


def register(mi) -> None:
    """Register the plugin with Mitsuba for the active variant (once per variant)."""
    variant = mi.variant()
    if variant in _REGISTERED:
        return
    cls = _plugin_class(mi)
    mi.register_bsdf(PLUGIN, lambda props: cls(props))
    _REGISTERED.add(variant)
