"""The fused Dr.Jit kernels (capture_pipeline.ps.fused) against the numpy estimators."""

import numpy as np
import pytest

from capture_pipeline.ps import fused
from tests.test_ps import DATA, DATA_MARK, _rendered_nearby_capture

pytestmark = pytest.mark.skipif(not fused.available(), reason="no LLVM: fused kernels off")


@DATA_MARK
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


@DATA_MARK
def test_fused_residual_and_shadow_counts_equal_numpy():
    """The kernel's RMS residual, shadowed-observation counts and mean reflection are those
    computed in numpy from its own normals and albedo (DiLiGenT ball)."""
    from capture_pipeline.ps.dataset import read_diligent

    data = read_diligent(DATA)
    images = data["images"].astype(np.float32)
    normals, albedo, residual, shadowed, reflection = fused.woodham_fused(
        images, data["lights"], data["mask"], statistics=True)
    mask = data["mask"] & np.isfinite(normals).all(axis=2)
    cosine = np.einsum("kj,hwj->khw", data["lights"], np.nan_to_num(normals))
    prediction = np.clip(cosine, 0, None)[..., None] * np.nan_to_num(albedo)[None]
    expected = np.sqrt(np.mean((prediction - images) ** 2, axis=(0, 3)))
    assert np.abs(residual[mask] - expected[mask]).max() < 1e-5 * images.max()
    np.testing.assert_array_equal(shadowed[mask], (cosine <= 0).sum(axis=0)[mask])
    observed_minus_lambertian = np.mean(images - prediction, axis=(0, 3))
    assert np.abs(reflection[mask] - observed_minus_lambertian[mask]).max() < 1e-5 * images.max()


@pytest.mark.parametrize("groups", [False, True])
def test_fused_nearby_colour_statistics_equal_numpy(groups):
    """Colour frames (each LED group with its own RGB): the kernel's normals (from the channels'
    mean), per-channel albedo, RMS residual, shadow counts and mean reflection equal the numpy
    passes (irradiance vectors per channel, albedo_per_channel) on the rendered capture."""
    from capture_pipeline.ps.nearby import estimate_nearby, irradiance_vectors
    from capture_pipeline.ps.woodham import albedo_per_channel

    grey, leds, px, py, pixel_size, _ = _rendered_nearby_capture(groups=groups)
    owner = np.repeat(np.arange(8), 4) if groups else np.arange(len(leds))
    k = len(grey)
    rgb_image = np.random.default_rng(5).uniform(0.6, 1.4, (k, 3))
    rgb = rgb_image[owner]
    images = (grey[..., None] * rgb_image[:, None, None, :]).astype(np.float32)
    axes = -leds / np.linalg.norm(leds, axis=1, keepdims=True)
    geometry = dict(directions=axes, anisotropy=np.full(len(leds), 1.5))
    normals, albedo, residual, shadowed, reflection = fused.nearby_plane_fused(
        images, leds, px, py, 0.0, intensities=rgb.mean(axis=1), owner=owner,
        channel_intensities=rgb, **geometry)

    reference, _, height = estimate_nearby(images.mean(axis=3), leds, px, py, pixel_size, 0.0,
                                           intensities=rgb.mean(axis=1), owner=owner,
                                           iterations=1, **geometry)
    points = np.stack([np.broadcast_to(px, height.shape), np.broadcast_to(py, height.shape),
                       height], axis=2)
    vectors = np.stack([irradiance_vectors(points, leds, owner, k, intensities=rgb[:, c],
                                           **geometry) for c in range(3)])
    expected_albedo = np.stack([albedo_per_channel(images[..., c:c + 1], vectors[c],
                                                   reference)[..., 0] for c in range(3)], axis=2)
    shading = np.clip(np.einsum("ckhwj,hwj->khwc", vectors, reference), 0, None)
    expected_residual = np.sqrt(np.mean((shading * expected_albedo - images) ** 2, axis=(0, 3)))
    expected_reflection = np.mean(images - shading * expected_albedo, axis=(0, 3))
    assert np.abs(normals - reference).max() < 1e-5
    assert np.abs(albedo - expected_albedo).max() < 1e-4 * expected_albedo.max()
    assert np.abs(residual - expected_residual).max() < 1e-4 * images.max()
    np.testing.assert_array_equal(shadowed, (shading[..., 0] <= 0).sum(axis=0))
    assert np.abs(reflection - expected_reflection).max() < 1e-4 * images.max()


def _lobe_case():
    """The rendered capture's normals and LEDs grouped 4 an image (8 images), anisotropic, of
    unequal intensities, and two roughnesses side by side."""
    _, leds, px, py, _, truth = _rendered_nearby_capture()
    h, w = truth.shape[:2]
    owner = np.repeat(np.arange(8), 4)
    axes = -leds / np.linalg.norm(leds, axis=1, keepdims=True)
    mu, intensity = np.full(len(leds), 1.5), np.linspace(0.8, 1.2, len(leds))
    alpha = np.where(np.arange(w)[None, :] < w // 2, 0.15, 0.4) * np.ones((h, 1))
    return truth, leds, px, py, owner, axes, mu, intensity, alpha


def test_fused_ggx_highlight_equals_the_numpy_basis():
    """Per-pixel lobes (two roughnesses side by side) under grouped anisotropic LEDs: the
    kernel's highlights equal ``s`` times the specular basis of specular.ggx_basis summed over
    each image's LEDs, to 1e-4 of the largest."""
    from capture_pipeline.ps.nearby import light_field, sum_by_image
    from capture_pipeline.ps.specular import ggx_basis

    truth, leds, px, py, owner, axes, mu, intensity, alpha = _lobe_case()
    h, w = truth.shape[:2]
    specular = np.full((h, w), 2.0e6)
    view = np.array([0.0, 0.0, 1.0])
    ours = fused.ggx_highlight_fused(truth, leds, px, py, 0.0, view, alpha, specular, 1.55,
                                     directions=axes, anisotropy=mu, intensities=intensity,
                                     owner=owner)
    points = np.stack([np.broadcast_to(px, (h, w)), np.broadcast_to(py, (h, w)),
                       np.zeros((h, w))], axis=2)
    unit, factor = light_field(points, leds, axes, mu, intensity)
    expected = np.zeros((8, h, w))
    for value in (0.15, 0.4):
        where = alpha == value
        _, basis = ggx_basis(truth[where], unit[:, where], view, factor[:, where], value, 1.55)
        expected[:, where] = 2.0e6 * sum_by_image(basis, owner, 8)
    assert np.abs(ours - expected).max() < 1e-4 * expected.max()
    assert expected.max() > 0


def _walter_fresnel(cosine, ior):
    """Unpolarised dielectric Fresnel in Walter et al. (2007, eq. 22)'s form, g = sqrt(eta^2 -
    1 + c^2): another formula than ``specular.fresnel_dielectric``'s s/p amplitudes."""
    c = np.clip(cosine, 0.0, 1.0)
    g = np.sqrt(ior**2 - 1.0 + c * c)
    return 0.5 * ((g - c) / (g + c)) ** 2 * (
        1.0 + ((c * (g + c) - 1.0) / (c * (g - c) + 1.0)) ** 2)


def test_fused_ggx_highlight_equals_the_microfacet_formula_written_out():
    """The fused kernel against the Cook-Torrance GGX lobe written here from the papers, with
    none of the module's helpers: D = a^2 / (pi ((a^2 - 1) cos^2 + 1)^2), Smith's
    G1 = 2 c / (c + sqrt(a^2 + (1 - a^2) c^2)) (Walter et al. 2007, eqs. 33 and 34), Fresnel
    as above, f = F D G1(l) G1(v) / (4 n.l n.v), summed over each image's LEDs with their
    irradiance. A kernel that dropped Fresnel (F = 1) would be 20x too bright; one with
    Schlick's approximation, up to 23 % off (at a half-angle cosine of 0.55)."""
    from capture_pipeline.ps.nearby import light_field

    truth, leds, px, py, owner, axes, mu, intensity, alpha = _lobe_case()
    h, w = truth.shape[:2]
    view = np.array([0.0, 0.0, 1.0])
    ours = fused.ggx_highlight_fused(truth, leds, px, py, 0.0, view, alpha, np.ones((h, w)),
                                     1.55, directions=axes, anisotropy=mu,
                                     intensities=intensity, owner=owner)
    points = np.stack([np.broadcast_to(px, (h, w)), np.broadcast_to(py, (h, w)),
                       np.zeros((h, w))], axis=2)
    unit, factor = light_field(points, leds, axes, mu, intensity)      # (k, h, w, 3), (k, h, w)
    n_l = np.einsum("khwc,hwc->khw", unit, truth)
    n_v = np.clip(truth @ view, 1e-6, 1.0)
    half = unit + view
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    n_h = np.einsum("khwc,hwc->khw", half, truth)
    a2 = alpha**2

    def g1(c):
        c = np.clip(c, 1e-6, 1.0)
        return 2 * c / (c + np.sqrt(a2 + (1 - a2) * c * c))

    d = a2 / (np.pi * ((a2 - 1) * n_h**2 + 1) ** 2)
    lobe = _walter_fresnel(half @ view, 1.55) * d * g1(n_l) * g1(n_v) / (4 * n_v)
    per_led = np.where(n_l > 0, factor * lobe, 0.0)      # radiance x E = f n.l E_perp
    expected = np.zeros((8, h, w))
    np.add.at(expected, owner, per_led)
    assert expected.max() > 0
    assert np.abs(ours - expected).max() < 1e-4 * expected.max()
