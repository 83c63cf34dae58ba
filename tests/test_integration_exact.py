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


def test_least_squares_equals_a_dense_solve_of_the_same_equations_on_noisy_gradients():
    """A second implementation, written differently: the same equations (one per pair of
    4-neighbours inside the mask, right-hand side the mean of their two gradients) built one
    by one in a dense matrix and solved by numpy's SVD least squares. On gradients with no
    surface behind them (noise) and a mask of two separate pieces, the multigrid solver must
    give the same surface, up to each piece's mean."""
    rng = np.random.default_rng(11)
    h, w = 14, 17
    gradients = rng.normal(size=(h, w, 2))
    mask = np.zeros((h, w), bool)
    mask[1:8, 1:9] = True
    mask[3:6, 3:5] = False                      # a hole
    mask[9:13, 10:16] = True                    # a second piece
    pixels = list(zip(*np.nonzero(mask)))
    column = {pixel: k for k, pixel in enumerate(pixels)}
    rows, rhs = [], []
    for (i, j) in pixels:
        for (di, dj, component) in ((0, 1, 0), (1, 0, 1)):
            if (i + di, j + dj) in column:
                row = np.zeros(len(pixels))
                row[column[(i, j)]], row[column[(i + di, j + dj)]] = -1.0, 1.0
                rows.append(row)
                rhs.append(0.5 * (gradients[i, j, component]
                                  + gradients[i + di, j + dj, component]))
    dense, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    expected = np.full((h, w), np.nan)
    expected[mask] = dense
    for piece in (np.s_[0:9, 0:10], np.s_[9:14, 9:17]):
        expected[piece] -= np.nanmean(expected[piece])
    estimate = integrate_gradients(gradients, mask, "least squares")
    np.testing.assert_array_equal(np.isnan(estimate), ~mask)
    for piece in (np.s_[0:9, 0:10], np.s_[9:14, 9:17]):
        estimate[piece] -= np.nanmean(estimate[piece])
    np.testing.assert_allclose(estimate[mask], expected[mask], atol=1e-6)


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
