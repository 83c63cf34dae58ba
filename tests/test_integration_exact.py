"""Normal integration where the answer is exact: gradients consistent with each solver's own
discretisation by construction (no reference data needed).

* DCT Poisson (Simchony et al. 1990) is the least-squares solution of forward differences with
  the Neumann border: fed the forward differences of any surface, it returns that surface (up
  to its mean) to rounding.
* Least squares on the mask constrains each edge by the mean of its two pixels' gradients (the
  trapezoid rule), exact for a quadric's analytic gradients.
* Frankot-Chellappa assumes periodic gradients: on a tilted quadric it is far from the surface.
"""

import numpy as np

from capture_pipeline.integration import integrate_gradients


def _quadric(h=64, w=80):
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    z = 0.01 * (x - 30) ** 2 + 0.02 * x * y + 0.3 * y - 0.004 * (y - 20) ** 2
    dz_dx = 0.02 * (x - 30) + 0.02 * y
    dz_dy = 0.02 * x + 0.3 - 0.008 * (y - 20)
    return z, np.stack([dz_dx, dz_dy], axis=2)


def _max_error(estimate, truth, region=None):
    region = np.ones(truth.shape, bool) if region is None else region
    error = (estimate - truth)[region]
    return float(np.max(np.abs(error - error.mean())))


def test_dct_poisson_returns_the_surface_of_its_forward_differences():
    rng = np.random.default_rng(3)
    z = np.cumsum(rng.normal(size=(48, 72)), axis=1) + 5 * rng.normal(size=(48, 72))
    gradients = np.zeros(z.shape + (2,))
    gradients[:, :-1, 0] = np.diff(z, axis=1)
    gradients[:-1, :, 1] = np.diff(z, axis=0)
    assert _max_error(integrate_gradients(gradients, None, "dct"), z) < 1e-9 * np.ptp(z)


def test_least_squares_is_exact_for_a_quadric_on_a_mask():
    z, gradients = _quadric()
    y, x = np.mgrid[0:64, 0:80]
    mask = (x - 40) ** 2 / 35**2 + (y - 32) ** 2 / 28**2 < 1
    estimate = integrate_gradients(gradients, mask, "least squares")
    assert _max_error(estimate, z, mask) < 1e-9 * np.ptp(z[mask])


def test_frankot_chellappa_assumes_periodic_gradients():
    """Central differences of the quadric (what a normal map gives): DCT Poisson within 0.4 % of
    the relief (measured 0.38 %, the central differences' own error at the border),
    Frankot-Chellappa's periodic solution 65 % off."""
    z, _ = _quadric()
    gradients = np.stack([np.gradient(z, axis=1), np.gradient(z, axis=0)], axis=2)
    dct = _max_error(integrate_gradients(gradients, None, "dct"), z)
    fft = _max_error(integrate_gradients(gradients, None, "fft"), z)
    assert dct < 0.0045 * np.ptp(z)
    assert fft > 0.55 * np.ptp(z)
