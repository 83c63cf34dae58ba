"""Normal integration against real reference data (../shared/data/integration)."""

import json
from pathlib import Path

import numpy as np
import pytest

from capture_pipeline.integration import integrate_gradients, integrate_normals
from capture_pipeline.imageio import read_mask
from capture_pipeline.integration.io import read_intrinsics, read_normals
from lightsim.cli import main

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "integration"
DATA_MARK = pytest.mark.data(DATA)


def _vase():
    import scipy.io

    data = scipy.io.loadmat(DATA / "vase.mat")
    # vase.mat: p = du/drow, q = du/dcol (checked against np.gradient of u).
    return (np.stack([data["q"], data["p"]], axis=2), data["u"],
            data["mask"].astype(bool))


def _rmse(z, truth, region):
    error = (z - truth)[region]
    return float(np.sqrt(np.mean((error - error.mean()) ** 2)))


@DATA_MARK
def test_vase_least_squares_on_the_mask():
    gradients, truth, mask = _vase()
    assert _rmse(integrate_gradients(gradients, mask, "least squares"), truth, mask) <= 0.15


@DATA_MARK
@pytest.mark.parametrize("method", ["DCT Poisson", "Frankot-Chellappa"])
def test_vase_full_square_solvers(method):
    """Integrating the whole square (the background included) costs accuracy on the vase:
    the survey's figure is about 2.1 for these solvers."""
    gradients, truth, mask = _vase()
    z = integrate_gradients(gradients, None, method)
    assert _rmse(z, truth, mask) <= 2.2


def _diligent(name):
    normals = read_normals(DATA / "diligent_depth" / name / "normal_map.png")
    mask = read_mask(DATA / "diligent_depth" / name / "mask.png", normals.shape[:2])
    K = read_intrinsics(DATA / "diligent_depth" / name / "K.txt", normals.shape[:2])
    truth = np.load(DATA / "diligent_depth" / name / "depth_gt.npz")["depth_gt"]
    return normals, mask, K, truth


def _mean_absolute_depth_error(depth, truth, mask):
    valid = mask & np.isfinite(truth) & np.isfinite(depth)
    scale = np.median(truth[valid] / depth[valid])
    return float(np.mean(np.abs(scale * depth[valid] - truth[valid])))


@DATA_MARK
@pytest.mark.parametrize("name, bound_mm", [("bear", 0.87), ("cat", 1.55), ("pot2", 0.72)])
def test_diligent_perspective_least_squares(name, bound_mm):
    """Perspective (log-depth) least squares on the mask, median-scale aligned: at least as good
    as the smooth-solver figures (bear 0.87, cat 1.55, pot2 0.72 mm); measured 0.52, 0.40, 0.16.
    The same normals read with the y axis flipped are an order of magnitude worse."""
    normals, mask, K, truth = _diligent(name)
    error = _mean_absolute_depth_error(integrate_normals(normals, mask, "lsq", K), truth, mask)
    assert error <= bound_mm
    flipped = normals * np.array([1.0, -1.0, 1.0])
    wrong = _mean_absolute_depth_error(integrate_normals(flipped, mask, "lsq", K), truth, mask)
    assert wrong > 5 * error


@DATA_MARK
def test_cli_integrate_writes_depth_and_report(tmp_path, capsys):
    base = DATA / "diligent_depth" / "pot2"
    out = tmp_path / "integration"
    args = ["capture", "integrate", str(base / "normal_map.png"), "--mask",
            str(base / "mask.png"), "--K", str(base / "K.txt"), "--method", "lsq",
            "--out", str(out)]
    assert main(args) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["projection"] == "perspective" and report["pixels"] > 1000
    import OpenEXR

    with OpenEXR.File(str(out / "depth.exr"), separate_channels=True) as exr:
        depth = np.array(exr.channels()["Z"].pixels)
    assert np.nanmedian(depth) == pytest.approx(1.0, rel=1e-3)
    assert main(args) == 2  # exists without --force


@DATA_MARK
def test_bad_inputs_are_clear_errors(tmp_path, capsys):
    base = DATA / "diligent_depth" / "pot2"
    from PIL import Image

    Image.fromarray(np.zeros((10, 10), np.uint8)).save(tmp_path / "empty.png")
    assert main(["capture", "integrate", str(base / "normal_map.png"), "--mask",
                 str(tmp_path / "empty.png"), "--out", str(tmp_path / "a")]) == 2
    assert "mask is 10x10" in capsys.readouterr().err
    np.savetxt(tmp_path / "K.txt", np.array([[100, 0, 5000], [0, 100, 20], [0, 0, 1.0]]))
    assert main(["capture", "integrate", str(base / "normal_map.png"), "--K",
                 str(tmp_path / "K.txt"), "--out", str(tmp_path / "b")]) == 2
    assert "principal point" in capsys.readouterr().err
    assert main(["capture", "integrate", str(tmp_path / "none.png"), "--out",
                 str(tmp_path / "c")]) == 2


@DATA_MARK
@pytest.mark.parametrize("name, measured_mm, published_mm", [
    ("bear", 0.390, 0.334), ("cat", 0.074, 0.074), ("pot2", 0.216, 0.220)])
def test_diligent_bilateral_holds_the_readme_figures(name, measured_mm, published_mm):
    """Bilateral normal integration (Cao et al. 2022), perspective, median-scale aligned: the
    README's figures (bear 0.390, cat 0.074, pot2 0.216 mm) within 15 %, and within 1.2 times
    the paper's (0.334, 0.074, 0.220 mm)."""
    normals, mask, K, truth = _diligent(name)
    depth = integrate_normals(normals, mask, "bilateral", K)
    error = _mean_absolute_depth_error(depth, truth, mask)
    assert error <= 1.15 * measured_mm and error <= 1.2 * published_mm



def test_prior_fusion_blends_at_the_crossover_and_both_solvers_agree():
    """A cosine mode of wavelength L keeps the fraction mu / (mu + lambda) of the normals'
    depth (Bhat et al. 2008): one half at the crossover, more above it, less below; the DCT
    closed form and the sparse masked solve are the same system."""
    from capture_pipeline.integration.prior_fusion import (_fuse_sparse, crossover_weight,
                                                           fuse_with_prior)

    h, w = 48, 96
    x = np.arange(w) + 0.5
    for wavelength, expected in ((32.0, 0.5), (12.0, None), (96.0, None)):
        mode = np.tile(np.cos(2 * np.pi * x / wavelength), (h, 1))
        kept = fuse_with_prior(mode, np.zeros_like(mode), None, 32.0)
        gain = float((kept * mode).sum() / (mode * mode).sum())
        mu, lam = 4 * np.sin(np.pi / wavelength) ** 2, crossover_weight(32.0)
        assert gain == pytest.approx(mu / (mu + lam), abs=1e-9)
        if expected is not None:
            assert gain == pytest.approx(expected, abs=1e-9)
    rng = np.random.default_rng(0)
    depth, prior = rng.normal(size=(2, h, w))
    dense = fuse_with_prior(depth, prior, None, 20.0)
    sparse = _fuse_sparse(depth, prior, np.ones((h, w), bool), crossover_weight(20.0))
    assert np.abs(dense - sparse).max() < 1e-6


def _bowl_biased(normals, degrees=6.0):
    """Normals tilted away from the image centre by up to ``degrees`` at the half-width: the
    smooth systematic error of photometric normals under an imperfect light model."""
    h, w = normals.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    angle = np.deg2rad(degrees) * np.hypot(xx - w / 2, yy - h / 2) / (w / 2)
    phi = np.arctan2(yy - h / 2, xx - w / 2)
    axis = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=2)
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return (normals * c + np.cross(axis, normals) * s
            + axis * (axis * normals).sum(axis=2, keepdims=True) * (1 - c))


@DATA_MARK
@pytest.mark.parametrize("name", ["bear", "pot2"])
def test_a_noisy_depth_prior_removes_the_warp_of_biased_normals(name):
    """DiLiGenT normals with a 6 deg bowl bias integrate to a warped depth (bear 1.9, pot2
    9.7 mm mean error); a dense prior with 0.5 mm noise is off by 0.4 mm; fused (crossover 8
    px) they are better than both (measured bear 0.11, pot2 0.21 mm)."""
    from capture_pipeline.integration.prior_fusion import fuse_with_prior

    normals, mask, K, truth = _diligent(name)
    depth = integrate_normals(_bowl_biased(normals), mask, "lsq", K)
    valid = mask & np.isfinite(truth) & np.isfinite(depth)
    prior = np.where(valid, truth + np.random.default_rng(1).normal(0, 0.5, truth.shape), np.nan)
    scale = np.median(prior[valid] / depth[valid])
    fused = fuse_with_prior(scale * depth, prior, valid, 8.0)

    def error(z):
        return float(np.mean(np.abs(z[valid] - truth[valid])))

    alone = min(_mean_absolute_depth_error(depth, truth, valid), error(prior))
    assert error(fused) < 0.6 * alone


def test_cli_plane_prior_flattens_the_bowl_and_keeps_the_relief(tmp_path):
    """Orthographic: a flat painting with a 0.5-px brush relief whose normals carry a 4 deg bowl
    bias; `--prior plane` (crossover 16 px) removes the bowl (RMSE 0.79 -> 0.11 px) and the
    relief survives (correlation 0.91; 0.95 without bias, the central-difference ceiling)."""
    import OpenEXR

    from capture_pipeline.imageio import write_png

    h, w = 96, 128
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    relief = 0.5 * np.sin(2 * np.pi * xx / 9) * np.cos(2 * np.pi * yy / 7)
    gx, gy = np.gradient(relief, axis=1), -np.gradient(relief, axis=0)  # y up in the normals
    normals = np.stack([-gx, -gy, np.ones_like(gx)], axis=2)
    normals = _bowl_biased(normals / np.linalg.norm(normals, axis=2, keepdims=True), 4.0)
    write_png(tmp_path / "normal.png", np.round((normals + 1) / 2 * 65535).astype(np.uint16))
    depths = {}
    for name, extra in (("plain", []), ("plane", ["--prior", "plane", "--prior-crossover", "16"])):
        assert main(["capture", "integrate", str(tmp_path / "normal.png"), "--out",
                     str(tmp_path / name), *extra]) == 0
        with OpenEXR.File(str(tmp_path / name / "depth.exr"), separate_channels=True) as exr:
            depths[name] = np.array(exr.channels()["Z"].pixels, dtype=np.float64)
    full = np.ones((h, w), bool)
    plain, fused = (_rmse(depths[k], relief, full) for k in ("plain", "plane"))
    assert plain > 0.5 and fused < 0.2 * plain
    kept = np.corrcoef((depths["plane"] - depths["plane"].mean()).ravel(), relief.ravel())[0, 1]
    assert kept > 0.85
    report = json.loads((tmp_path / "plane" / "report.json").read_text())
    assert report["prior"] == "plane" and report["prior_crossover_px"] == 16.0
    assert main(["capture", "integrate", str(tmp_path / "normal.png"), "--out",
                 str(tmp_path / "bad"), "--prior", str(tmp_path / "missing.exr")]) == 2
