"""The coated conductor (``lightsim.mitsuba.coated_conductor``): its albedo against closed
forms written out here (a metal's Fresnel reflectance at normal incidence from its complex
index, the coat's Fresnel, Beer-Lambert in the coat), against Mitsuba's own rough conductor,
a white furnace, and its sampling against its own eval integrated over the hemisphere."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="module")
def mi():
    from lightsim.mitsuba.coated_conductor import register
    from lightsim.mitsuba.variant import mitsuba

    mi = mitsuba()[0]
    register(mi)
    return mi


def _table(metal):
    """(wavelengths nm, n, k) read from Mitsuba's data files, independently of the module."""
    import mitsuba

    folder = Path(mitsuba.__file__).parent / "data" / "ior"
    eta = np.loadtxt(folder / f"{metal}.eta.spd")
    k = np.loadtxt(folder / f"{metal}.k.spd")
    return eta[:, 0], eta[:, 1], np.interp(eta[:, 0], k[:, 0], k[:, 1])


def _interaction(mi, theta_deg, wavelength, n):
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f, n)
    t = np.radians(theta_deg)
    si.wi = mi.Vector3f(float(np.sin(t)), 0.0, float(np.cos(t)))
    si.wavelengths = mi.Spectrum(*[float(wavelength)] * 4)
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.sh_frame = mi.Frame3f(si.n)
    return si


def _albedo(mi, bsdf, theta_deg, wavelength, n=200_000, seed=0):
    """Mean sample weight: the directional albedo, delta lobe included."""
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n)
    si = _interaction(mi, theta_deg, wavelength, n)
    _, weight = bsdf.sample(mi.BSDFContext(), si, sampler.next_1d(), sampler.next_2d())
    return float(np.array(weight)[0].mean())


def _integrated_eval(mi, bsdf, theta_deg, wavelength, n=600):
    """The glossy lobe's albedo: its eval (cosine included) by the midpoint rule."""
    mu = (np.arange(n) + 0.5) / n
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    m, p = np.meshgrid(mu, phi, indexing="ij")
    s = np.sqrt(1 - m**2)
    si = _interaction(mi, theta_deg, wavelength, m.size)
    wo = mi.Vector3f(*(np.stack([s * np.cos(p), s * np.sin(p), m]).reshape(3, -1)
                       .astype(np.float32)))
    value = np.array(bsdf.eval(mi.BSDFContext(), si, wo))[0]
    return float(value.sum() / n * (2 * np.pi / (2 * n)))


def _fresnel_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance of a smooth dielectric interface (Hecht)."""
    sin_t2 = (1 - cos_i**2) / eta**2
    cos_t = np.sqrt(1 - sin_t2)
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 0.5 * (rs**2 + rp**2)


@pytest.mark.parametrize("coat_ior, t0", [(1.0, 0.5), (1.5, None), (1.5, 0.5)])
@pytest.mark.parametrize("wavelength", [450.0, 550.0, 650.0])
def test_normal_incidence_albedo_is_the_closed_form(mi, coat_ior, t0, wavelength):
    """A nearly smooth metal (GGX alpha 0.001) under a smooth coat at normal incidence:
    F + (1 - F)^2 R T0^2, with F = ((eta - 1)/(eta + 1))^2 and the metal's reflectance
    against the coat R = ((n - eta)^2 + k^2) / ((n + eta)^2 + k^2), from the table."""
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    coat = None if t0 is None else {"type": "uniform", "value": t0}
    bsdf = mi.load_dict(coated_conductor_dict("Ag", 0.001, coat_ior, coat))
    lam, n, k = _table("Ag")
    n, k = np.interp(wavelength, lam, n), np.interp(wavelength, lam, k)
    metal = ((n - coat_ior) ** 2 + k**2) / ((n + coat_ior) ** 2 + k**2)
    f = ((coat_ior - 1) / (coat_ior + 1)) ** 2
    expected = f + (1 - f) ** 2 * metal * (1.0 if t0 is None else t0) ** 2
    assert _albedo(mi, bsdf, 0.0, wavelength) == pytest.approx(expected, abs=1e-3)


def test_bare_silver_reflects_its_published_fraction(mi):
    """Silver at normal incidence from its complex index: 0.96 at 550 nm and 0.92 at 450 nm
    (the luxpop table Mitsuba ships), and the model without a coat is Mitsuba's own rough
    conductor of that index."""
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    bare = mi.load_dict(coated_conductor_dict("Ag", 0.001, 1.0))
    assert _albedo(mi, bare, 0.0, 550.0) == pytest.approx(0.960, abs=0.003)
    assert _albedo(mi, bare, 0.0, 450.0) == pytest.approx(0.918, abs=0.003)
    ours = mi.load_dict(coated_conductor_dict("Ag", 0.3**2, 1.0))
    mitsubas = mi.load_dict({"type": "roughconductor", "material": "Ag", "alpha": 0.09,
                             "distribution": "ggx"})
    for theta in (0.0, 40.0, 75.0):
        assert _albedo(mi, ours, theta, 550.0) == pytest.approx(
            _albedo(mi, mitsubas, theta, 550.0), abs=2e-3)


@pytest.mark.parametrize("theta", [0.0, 35.0, 65.0])
def test_the_coat_absorbs_as_beer_lambert_along_the_refracted_path(mi, theta):
    """What the metal returns through an absorbing coat, against a clear one: T0 to the power
    2 / cos(theta'), theta' the refracted angle (Snell), over the same coat Fresnel."""
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    eta, t0 = 1.5, 0.6
    clear = mi.load_dict(coated_conductor_dict("Ag", 0.001, eta))
    tinted = mi.load_dict(coated_conductor_dict("Ag", 0.001, eta, {"type": "uniform",
                                                                  "value": t0}))
    f = _fresnel_dielectric(np.cos(np.radians(theta)), eta)
    cos_in = np.sqrt(1 - np.sin(np.radians(theta)) ** 2 / eta**2)
    through_clear = _albedo(mi, clear, theta, 550.0) - f
    through_tinted = _albedo(mi, tinted, theta, 550.0) - f
    assert through_tinted / through_clear == pytest.approx(t0 ** (2 / cos_in), rel=3e-3)


@pytest.mark.parametrize("alpha", [0.001, 0.1, 0.4])
def test_a_white_furnace_loses_only_what_the_model_does_not_follow(mi, alpha):
    """A perfect white metal under a clear coat of index 1.5: the albedo never exceeds 1;
    at normal incidence, nearly smooth, it is 1 - F (1 - F) (the light the coat reflects back
    down is not followed), F = 0.04."""
    from lightsim.mitsuba.coated_conductor import PLUGIN

    bsdf = mi.load_dict({"type": PLUGIN, "coat_ior": 1.5, "base": {
        "type": "roughconductor", "material": "none", "alpha": alpha, "distribution": "ggx"}})
    albedos = [_albedo(mi, bsdf, theta, 550.0) for theta in (0.0, 30.0, 60.0, 85.0)]
    assert max(albedos) <= 1.0 + 2e-3, albedos
    if alpha < 0.01:
        assert albedos[0] == pytest.approx(1 - 0.04 * 0.96, abs=1e-3)


@pytest.mark.parametrize("theta", [20.0, 60.0])
def test_sampling_agrees_with_the_integrated_eval(mi, theta):
    """Mean sample weight minus the coat's mirror reflection is the glossy lobe's albedo,
    the eval integrated over the hemisphere: the sampled directions, their pdf (with the
    refraction's Jacobian) and the eval agree."""
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    bsdf = mi.load_dict(coated_conductor_dict("Ag", 0.3**2, 1.5,
                                              {"type": "rgb", "value": [1.0, 0.88, 0.57]}))
    for wavelength in (450.0, 600.0):
        mirror = _fresnel_dielectric(np.cos(np.radians(theta)), 1.5)
        sampled = _albedo(mi, bsdf, theta, wavelength, n=400_000) - mirror
        assert sampled == pytest.approx(_integrated_eval(mi, bsdf, theta, wavelength),
                                        rel=0.01)


def test_a_tinted_film_without_an_interface_is_finite_at_grazing_angles(mi):
    """A coat of index 1 that absorbs (a tinted film, no interface): eval and pdf finite over
    the whole sphere of directions, grazing ones included, and equal to the bare metal times
    T0^(1/cos wi + 1/cos wo) (no refraction). Before the fix, 1/cos of a grazing ray was
    infinite, log(1) * inf a NaN, and one such pixel made a render's mean NaN."""
    import drjit as dr

    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    t0, n = 0.7, 200_000
    film = mi.load_dict({"type": "twosided", "bsdf": coated_conductor_dict(
        "Ag", 0.0625, 1.0, {"type": "uniform", "value": t0})})
    bare = mi.load_dict({"type": "twosided", "bsdf": coated_conductor_dict("Ag", 0.0625, 1.0)})
    rng = np.random.default_rng(5)

    def directions():
        v = rng.normal(size=(n, 3))
        v[: n // 10, 2] = rng.uniform(-1e-6, 1e-6, n // 10)       # grazing
        v /= np.linalg.norm(v, axis=1)[:, None]
        return v

    wi, wo = directions(), directions()
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(*wi.T.astype(np.float32))
    si.wavelengths = mi.Spectrum(*[550.0] * 4)
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.sh_frame = mi.Frame3f(si.n)
    ctx = mi.BSDFContext()
    value, pdf = (np.array(a) for a in film.eval_pdf(ctx, si, mi.Vector3f(*wo.T.astype(
        np.float32))))
    assert np.isfinite(value).all() and np.isfinite(pdf).all()
    sample, weight = film.sample(ctx, si, mi.Float(rng.random(n).astype(np.float32)),
                                 mi.Point2f(*rng.random((2, n)).astype(np.float32)))
    assert np.isfinite(np.array(weight)).all() and np.isfinite(np.array(sample.pdf)).all()
    reference = np.array(bare.eval(ctx, si, mi.Vector3f(*wo.T.astype(np.float32))))[0]
    same_side = (wi[:, 2] * wo[:, 2] > 0) & (np.abs(wi[:, 2]) > 0.05) & (np.abs(wo[:, 2]) > 0.05)
    expected = reference * t0 ** (1 / np.abs(wi[:, 2]) + 1 / np.abs(wo[:, 2]))
    lit = same_side & (expected > 1e-3)
    np.testing.assert_allclose(value[0][lit], expected[lit], rtol=2e-3)


@pytest.mark.parametrize("theta", [0.0, 40.0, 75.0])
def test_a_rough_coat_tends_to_the_mirror_and_samples_its_own_eval(mi, theta):
    """A coat of GGX alpha 0.001 reflects what the mirror coat does (the directional albedo
    within 1e-3); at alpha 0.05 and 0.2 the whole BSDF is glossy, and its mean sample weight is
    its eval integrated over the hemisphere (within 1 %)."""
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    tint = {"type": "rgb", "value": [1.0, 0.88, 0.57]}

    def bsdf(coat_alpha):
        return mi.load_dict(coated_conductor_dict("Ag", 0.0625, 1.52, tint, coat_alpha))

    assert _albedo(mi, bsdf(0.001), theta, 550.0, n=400_000) == pytest.approx(
        _albedo(mi, bsdf(0.0), theta, 550.0, n=400_000), abs=1e-3)
    for coat_alpha in (0.05, 0.2):
        rough = bsdf(coat_alpha)
        assert _albedo(mi, rough, theta, 550.0, n=400_000) == pytest.approx(
            _integrated_eval(mi, rough, theta, 550.0, n=800), rel=0.01)


def test_a_rough_coats_reflection_is_the_ggx_microfacet_formula(mi):
    """With the base extinguished (T0 1e-6), the eval is the coat's reflection alone: against
    F(wi.h) D(h) G1(wi) G1(wo) / (4 cos wi) (the cosine included; Trowbridge-Reitz D, Smith
    G1, Hecht's Fresnel at the half vector), written out here, at random direction pairs."""
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict

    alpha, eta = 0.1, 1.52
    coat = mi.load_dict(coated_conductor_dict("Ag", 0.0625, eta, {"type": "uniform",
                                                                   "value": 1e-6}, alpha))
    rng = np.random.default_rng(7)
    n = 2000

    def hemisphere():
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2]) + 0.05
        return v / np.linalg.norm(v, axis=1)[:, None]

    wi, wo = hemisphere(), hemisphere()
    si = _interaction(mi, 0.0, 550.0, n)
    si.wi = mi.Vector3f(*wi.T.astype(np.float32))
    value = np.array(coat.eval(mi.BSDFContext(), si, mi.Vector3f(*wo.T.astype(np.float32))))[0]
    h = wi + wo
    h /= np.linalg.norm(h, axis=1)[:, None]

    def tan2(z):
        return (1 - z**2) / z**2

    d = alpha**2 / (np.pi * h[:, 2] ** 4 * (alpha**2 + tan2(h[:, 2])) ** 2)

    def g1(v):
        return 2 / (1 + np.sqrt(1 + alpha**2 * tan2(v[:, 2])))

    expected = (_fresnel_dielectric(np.sum(wi * h, axis=1), eta) * d * g1(wi) * g1(wo)
                / (4 * wi[:, 2]))
    seen = expected > 1e-3
    np.testing.assert_allclose(value[seen], expected[seen], rtol=2e-3)


def test_the_corami_have_golds_colour_and_the_fallbacks_are_the_models(mi):
    """Silver under the corami's varnish has gold's chromaticity at normal incidence (what
    the technique imitated; within 0.003 in CIE xy), and each layered metal's
    UsdPreviewSurface colour is the model's normal-incidence reflectance under D65 in linear
    Rec.709 (within 0.01), computed here with colour-science."""
    import colour

    from lightsim.mitsuba.coated_conductor import normal_incidence_reflectance
    from scenes.materials import METALS

    shape = colour.SpectralShape(360, 830, 1)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values

    def xyz(reflectance):
        return (reflectance * d65) @ cmfs / (d65 @ cmfs[:, 1])

    gold = colour.XYZ_to_xy(xyz(normal_incidence_reflectance("Au")))
    np.testing.assert_allclose(gold, (0.3808, 0.4000), atol=5e-4)        # the README's
    for name, spec in METALS.items():
        coated = spec["coat_ior"] > 1.0
        r = normal_incidence_reflectance(spec["conductor"], spec["coat_ior"],
                                         spec["coat_transmittance"] if coated else None)
        rgb = colour.XYZ_to_RGB(xyz(r), "sRGB", apply_cctf_encoding=False,
                                chromatic_adaptation_transform=None)
        np.testing.assert_allclose(np.clip(rgb, 0, 1), spec["fallback"], atol=0.01)
        assert np.hypot(*(colour.XYZ_to_xy(xyz(r)) - gold)) < 0.003, name
        if name == "corami":
            np.testing.assert_allclose(colour.XYZ_to_xy(xyz(r)), (0.3816, 0.4023), atol=5e-4)
