"""The coat's transmission (capture_pipeline/ps/varnish.py) against Fresnel's equations and
against Mitsuba's BSDF it tabulates."""

import numpy as np

from capture_pipeline.ps.varnish import _diffuse_over_lambert, _roughplastic, coat_factor

IOR = 1.55


def _fresnel(cosine, eta):
    """Unpolarised reflectance at relative index ``eta``, total internal reflection included
    (written out here, independently of capture_pipeline.ps.specular)."""
    sine_t2 = (1 - cosine**2) / eta**2
    cosine_t = np.sqrt(np.clip(1 - sine_t2, 0, None))
    rs = (cosine - eta * cosine_t) / (cosine + eta * cosine_t)
    rp = (eta * cosine - cosine_t) / (eta * cosine + cosine_t)
    return np.where(sine_t2 >= 1, 1.0, 0.5 * (rs**2 + rp**2))


def test_a_smooth_coat_transmits_what_fresnels_equations_let_through():
    """At GGX 0.001 the coat's diffuse factor is (1 - F(mu_l)) (1 - F(mu_v)) / (eta^2 (1 -
    F_dr)), F_dr the internal reflectance 2 int F(mu) mu dmu from inside (0.625 for 1.55):
    the angular shape within 0.1 % (measured 0.03 %) from 0.3 to 1; the level within 2 %
    (measured 1.56 % low: Mitsuba's tabulated internal reflectance is 0.619)."""
    mu = np.linspace(0, 1, 200001)[1:]
    internal = 2 * np.trapezoid(_fresnel(mu, 1 / IOR) * mu, mu)
    cosines = np.array([1.0, 0.9, 0.7, 0.5, 0.3])
    closed = (1 - _fresnel(cosines, IOR)) * (1 - _fresnel(1.0, IOR)) / (IOR**2 * (1 - internal))
    ours = coat_factor(cosines, 1e-3, IOR) * coat_factor(1.0, 1e-3, IOR)
    ratio = ours / closed
    assert np.ptp(ratio) < 1e-3
    assert abs(ratio.mean() - 1) < 0.02


def test_the_rough_coats_lobe_is_one_factor_per_direction():
    """Mitsuba's roughplastic diffuse at a view 53 deg from the normal is g(mu_l) g(mu_v) of
    the table taken at normal view, within 0.2 %: the separation the module relies on; and
    at GGX 0.25 the base under the reference rig's 45 deg LEDs is seen at 0.703 (the 0.69
    the chain test finds once the 15 deg LEDs are averaged in)."""
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    cosines = np.array([0.95, 0.8, 0.6, 0.4])
    for alpha in (0.1, 0.25, 0.5):
        direct = _diffuse_over_lambert(mi, _roughplastic(mi, alpha, IOR), cosines, 0.6)
        separated = coat_factor(cosines, alpha, IOR) * coat_factor(0.6, alpha, IOR)
        np.testing.assert_allclose(separated, direct, rtol=2e-3)
    at_45 = coat_factor(np.cos(np.radians(45)), 0.25, IOR) * coat_factor(1.0, 0.25, IOR)
    assert abs(at_45 - 0.703) < 0.002


def test_no_interface_lets_everything_through():
    assert np.all(coat_factor(np.linspace(0, 1, 5), 0.3, 1.0) == 1.0)


def test_a_failed_normal_is_left_out_of_the_mean_not_let_into_it():
    """A normal facing away from the camera (a failed fit: 5 of seed 0's 6912 pixels) has no
    transmission; the sample's mean is that of the others, and the count says how many were
    left out (it made the whole mean NaN, and the asset divided by it)."""
    from capture_pipeline.ps.varnish import rig_transmission, sampled_transmission

    normals = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 0.995], [0.0, 0.0, -1.0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    view = np.tile([0.0, 0.0, 1.0], (3, 1))
    unit = np.array([[[0.0, np.sin(a), np.cos(a)]] * 3 for a in np.radians([15, 45])])
    factor = np.ones((2, 3))
    each = rig_transmission(normals, view, unit, factor, 0.25, IOR)
    assert np.isfinite(each[:2]).all() and np.isnan(each[2])
    sampled = sampled_transmission(normals, np.full(3, 0.25), view, unit, factor, IOR)
    assert sampled["transmission"] == round(float(each[:2].mean()), 4)
    assert (sampled["pixels"], sampled["undefined"]) == (2, 1)
    assert sampled_transmission(normals[2:], np.full(1, 0.25), view[2:], unit[:, 2:],
                                factor[:, 2:], IOR) is None
