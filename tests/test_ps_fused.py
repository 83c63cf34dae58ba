"""The fused Dr.Jit kernels (capture_pipeline.ps.fused) against the numpy estimators."""

import numpy as np
import pytest

from capture_pipeline.ps import fused
from tests.test_ps import DATA, _rendered_nearby_capture

pytestmark = [pytest.mark.skipif(not DATA.is_dir(), reason=f"reference data absent: {DATA}"),
              pytest.mark.skipif(not fused.available(), reason="no LLVM: fused kernels off")]


def test_fused_least_squares_equals_woodham_on_the_diligent_ball():
    """Normals to 1e-6 and albedo to 1e-6 relative, the same NaN pixels."""
    from capture_pipeline.ps.dataset import read_diligent
    from capture_pipeline.ps.woodham import estimate_Woodham1980

    data = read_diligent(DATA)
    reference = estimate_Woodham1980(data["images"], data["lights"], data["mask"])
    result = fused.woodham_fused(data["images"].astype(np.float32), data["lights"],
                                 data["mask"])
    for ours, theirs, tolerance in zip(result, reference, (1e-6, 1e-6 * np.nanmax(reference[1]))):
        assert np.array_equal(np.isnan(ours), np.isnan(theirs))
        assert np.nanmax(np.abs(ours - theirs)) < tolerance


@pytest.mark.parametrize("groups", [False, True])
def test_fused_nearby_equals_the_first_numpy_iteration(groups):
    """The rendered capture (single LEDs, and groups of 4), with anisotropic LEDs: the fused
    plane solve gives the numpy first iteration's normals to 1e-5."""
    from capture_pipeline.ps.nearby import estimate_nearby

    images, leds, px, py, pixel_size, _ = _rendered_nearby_capture(groups=groups)
    owner = np.repeat(np.arange(8), 4) if groups else None
    axes = -leds / np.linalg.norm(leds, axis=1, keepdims=True)
    mu = np.full(len(leds), 1.5)
    reference, _, _ = estimate_nearby(images, leds, px, py, pixel_size, 0.0, directions=axes,
                                      anisotropy=mu, owner=owner, iterations=1)
    normals, scale = fused.nearby_plane_fused(images.astype(np.float32), leds, px, py, 0.0,
                                              directions=axes, anisotropy=mu, owner=owner)
    assert np.abs(normals - reference).max() < 1e-5
    assert np.all(scale > 0)


def test_fused_residual_and_shadow_counts_equal_numpy():
    """The kernel's RMS residual and shadowed-observation counts are those computed in numpy
    from its own normals and albedo (DiLiGenT ball)."""
    from capture_pipeline.ps.dataset import read_diligent

    data = read_diligent(DATA)
    images = data["images"].astype(np.float32)
    normals, albedo, residual, shadowed = fused.woodham_fused(images, data["lights"],
                                                              data["mask"], statistics=True)
    mask = data["mask"] & np.isfinite(normals).all(axis=2)
    cosine = np.einsum("kj,hwj->khw", data["lights"], np.nan_to_num(normals))
    prediction = np.clip(cosine, 0, None)[..., None] * np.nan_to_num(albedo)[None]
    expected = np.sqrt(np.mean((prediction - images) ** 2, axis=(0, 3)))
    assert np.abs(residual[mask] - expected[mask]).max() < 1e-5 * images.max()
    np.testing.assert_array_equal(shadowed[mask], (cosine <= 0).sum(axis=0)[mask])
