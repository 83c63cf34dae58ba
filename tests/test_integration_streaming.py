"""Integration larger than memory (capture_pipeline/integration/streaming.py): exact on a
quadric's window, the in-memory least squares' result on a masked relief, resumable."""

import numpy as np
import pytest

from capture_pipeline.integration.streaming import integrate_streaming, residual_poisson_dirichlet


def test_the_window_solve_is_exact_where_its_border_is():
    """On a quadric the mean of two pixels' derivatives is exactly their height difference,
    so the window's residual solve, given the true heights on its border ring and any coarse
    heights inside, returns the quadric to 1e-9."""
    y, x = np.mgrid[0:40, 0:56].astype(float)
    z = 0.003 * x**2 - 0.002 * y**2 + 0.001 * x * y + 0.05 * x - 0.02 * y
    gradients = np.stack([0.006 * x + 0.001 * y + 0.05, -0.004 * y + 0.001 * x - 0.02], axis=2)
    bump = np.sin(np.pi * x / 55) * np.sin(np.pi * y / 39) * 0.7       # 0 on the ring
    solved = residual_poisson_dirichlet(gradients, np.ones(z.shape, bool), z + bump)
    assert np.abs(solved - z).max() < 1e-9


def _relief(h, w, seed=0):
    """Heights (mm) of a panel with brush-stroke-like ridges and a slow warp, its normals and
    an elliptical mask."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w].astype(float)
    z = 0.4 * np.sin(x / w * 2.1) * np.cos(y / h * 1.7)
    for _ in range(60):
        cx, cy, sx, sy = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(4, 30), \
            rng.uniform(2, 8)
        z += rng.uniform(0.05, 0.2) * np.exp(-((x - cx) / sx) ** 2 - ((y - cy) / sy) ** 2)
    pitch = 0.1
    dz_dx, dz_drow = np.gradient(z, axis=1) / pitch, np.gradient(z, axis=0) / pitch
    normals = np.stack([-dz_dx, dz_drow, np.ones_like(z)], axis=2)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    mask = ((x - w / 2) / (0.47 * w)) ** 2 + ((y - h / 2) / (0.45 * h)) ** 2 < 1
    return z, normals, mask, pitch


def _write_tiffs(folder, normals, mask):
    import pyvips

    folder.mkdir(parents=True, exist_ok=True)
    pyvips.Image.new_from_array(np.ascontiguousarray(normals, np.float32)).tiffsave(
        str(folder / "normal.tif"), tile=True)
    pyvips.Image.new_from_array(np.ascontiguousarray(mask.astype(np.uint8) * 255)).tiffsave(
        str(folder / "mask.tif"), tile=True)
    return folder / "normal.tif", folder / "mask.tif"


@pytest.fixture(scope="module")
def relief(tmp_path_factory):
    folder = tmp_path_factory.mktemp("streaming")
    z, normals, mask, pitch = _relief(600, 800)
    return folder, z, normals, mask, pitch, _write_tiffs(folder, normals, mask)


def _read(path):
    import pyvips

    return pyvips.Image.new_from_file(str(path)).numpy().astype(np.float64)


def test_streaming_integration_is_the_in_memory_least_squares(relief):
    """600 x 800 px in 5 x 7 blocks of 128 px over a coarse level reduced 4 times: the heights
    are the in-memory least squares' over the same mask within 0.13 % RMS of the relief's
    range (measured 0.111 %: the coarse level's own error at low frequencies, which the
    windows inherit through their borders; 0.072 % in blocks of 256 px, 0.18 % reduced 8
    times), no worse along the blocks' seams than elsewhere (within 1.15x; measured 0.97x),
    and NaN outside the mask."""
    from capture_pipeline.integration import integrate_normals

    folder, z, normals, mask, pitch, (normal_tif, mask_tif) = relief
    report = integrate_streaming(normal_tif, mask_tif, folder / "depth.tif", pitch,
                                 folder / "cache", block_px=128, coarse_pixels=600 * 800 // 16)
    assert report["coarse_factor"] == 4 and report["blocks"] == 35
    streamed = _read(folder / "depth.tif")
    assert np.isnan(streamed[~mask]).all() and np.isfinite(streamed[mask]).all()
    memory = integrate_normals(np.where(mask[..., None], normals, np.nan), mask, "lsq",
                               pixel_size=pitch)
    difference = (streamed - memory)[mask]
    difference -= difference.mean()
    spread = np.ptp(z[mask])
    rms = np.sqrt(np.mean(difference**2)) / spread
    seams = np.zeros(mask.shape, bool)
    for edge in range(128, 800, 128):
        seams[:, edge - 2:edge + 2] = True
        seams[edge - 2:edge + 2] = edge < 600
    full = np.full(mask.shape, np.nan)
    full[mask] = difference
    at_seams = np.sqrt(np.nanmean(full[seams & mask] ** 2))
    elsewhere = np.sqrt(np.nanmean(full[~seams & mask] ** 2))
    print(f"streaming vs in memory: {100 * rms:.3f} % RMS of the range; seams "
          f"{at_seams / elsewhere:.2f}x elsewhere")
    assert rms < 0.0013
    assert at_seams < 1.15 * elsewhere


def test_an_interrupted_integration_resumes_from_its_finished_blocks(relief, tmp_path):
    folder, z, normals, mask, pitch, (normal_tif, mask_tif) = relief
    arguments = (normal_tif, mask_tif, tmp_path / "depth.tif", pitch, tmp_path / "cache")
    options = dict(block_px=256, coarse_pixels=600 * 800 // 16)
    with pytest.raises(KeyboardInterrupt):
        integrate_streaming(*arguments, stop_after=2, **options)
    assert not (tmp_path / "depth.tif").exists()
    report = integrate_streaming(*arguments, **options)
    assert report["blocks_resumed"] == 2 and report["blocks"] == 12
    again = integrate_streaming(normal_tif, mask_tif, tmp_path / "whole.tif", pitch,
                                tmp_path / "fresh", **options)
    assert again["blocks_resumed"] == 0
    # the same heights to float32 rounding (the coarse level's conjugate gradients differ
    # in their last bits from one run to the next)
    np.testing.assert_allclose(_read(tmp_path / "depth.tif"), _read(tmp_path / "whole.tif"),
                               atol=1e-6 * np.ptp(z))
