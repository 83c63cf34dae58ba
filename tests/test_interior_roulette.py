"""The interior integrator's Russian roulette against the closed form of an integrating sphere.

A point source of intensity I at the centre of a Lambertian sphere (radius R, albedo rho)
gives every wall point the luminance ``L = rho I / (pi R^2 (1 - rho))``: every order of
interreflection adds the same image, scaled by rho, so the only noise left is that of the
roulette (and of the wavelengths). The threshold roulette must keep the mean (it is unbiased
only if survivors are divided by their survival probability) and must add far less noise than
Mitsuba's rule, which ends 97 % of the paths at depth 5 in a rho 0.5 room and boosts the rest 30
times.
"""

import math

import numpy as np
import pytest

INTENSITY = 100.0
RADIUS = 1.0
SPP = 64


def _sphere(rho):
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    return mi, mi.load_dict({
        "type": "scene",
        "shell": {"type": "sphere", "radius": RADIUS, "flip_normals": True,
                  "bsdf": {"type": "diffuse",
                           "reflectance": {"type": "spectrum", "value": rho}}},
        "source": {"type": "point", "intensity": {"type": "spectrum", "value": INTENSITY}},
        "sensor": {"type": "perspective", "fov": 40.0,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, -0.3],
                                                             target=[0, 0, -1], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 32, "height": 32,
                            "pixel_format": "luminance", "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": SPP}}})


def _relative_error(rho, rr_threshold, rr_depth=5, seed=0):
    """(mean / closed form - 1, pixel RMS / closed form) of one render."""
    from lightsim.mitsuba import spectra
    from lightsim.mitsuba.interior import interior_integrator

    mi, scene = _sphere(rho)
    integrator = interior_integrator(-1, rr_depth, rr_threshold=rr_threshold)
    image = np.array(mi.render(scene, integrator=integrator, seed=seed))[..., 0].astype(float)
    # Mitsuba's film divides Y by its own ybar integral, not the 1 nm table's (FACTS)
    film_y = spectra._integrate(spectra.cmfs_xyz()[:, 1]) / spectra.MI_CIE_Y_INTEGRAL
    exact = film_y * rho * INTENSITY / (math.pi * RADIUS**2 * (1 - rho))
    return image.mean() / exact - 1, np.sqrt(np.mean((image - exact) ** 2)) / exact


@pytest.mark.parametrize("rho", [0.5, 0.8])
@pytest.mark.parametrize("threshold", [0.01, 0.05])
def test_threshold_roulette_keeps_the_integrating_sphere_mean(rho, threshold):
    bias, rms = _relative_error(rho, threshold)
    # the mean of 1024 pixels has a standard error of rms / 32
    assert abs(bias) < max(4 * rms / 32, 1e-4), (bias, rms)


def test_threshold_roulette_adds_less_noise_than_mitsubas():
    _, threshold = _relative_error(0.5, 0.01)
    _, mitsuba_rule = _relative_error(0.5, None)
    _, no_roulette = _relative_error(0.5, None, rr_depth=64)
    # measured: 0.37 %, 1.9 % and 0.36 % at 64 spp
    assert threshold < 0.3 * mitsuba_rule, (threshold, mitsuba_rule)
    assert threshold < 1.15 * no_roulette, (threshold, no_roulette)
