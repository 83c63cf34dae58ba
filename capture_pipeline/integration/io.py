"""Reading normal maps and masks, writing depth, for ``lightsim capture integrate``."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from capture_pipeline.imageio import read_mask

__all__ = ["read_normals", "read_intrinsics", "read_depth", "integrate_files"]


class InputError(ValueError):
    """Bad input: the message names the file."""


def read_normals(path) -> np.ndarray:
    """(H, W, 3) float64 unit normals from ``normal.exr`` (channels nx, ny, nz or R, G, B) or a
    16-bit PNG (n = v / 65535 * 2 - 1, RGB)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    if path.suffix.lower() == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path), separate_channels=True) as exr:
            channels = {k: np.array(v.pixels) for k, v in exr.channels().items()}
        for names in (("nx", "ny", "nz"), ("R", "G", "B"), ("X", "Y", "Z")):
            if all(n in channels for n in names):
                return np.stack([channels[n] for n in names], axis=2).astype(np.float64)
        raise InputError(f"{path}: needs channels nx, ny, nz (or R, G, B); has {sorted(channels)}")
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None or image.ndim != 3 or image.shape[2] < 3:
        raise InputError(f"{path}: not a readable 3-channel image")
    if image.dtype != np.uint16:
        raise InputError(f"{path}: a normal PNG must be 16-bit (found {image.dtype})")
    return image[..., 2::-1].astype(np.float64) / 65535.0 * 2.0 - 1.0


def read_intrinsics(path, shape) -> np.ndarray:
    try:
        K = np.loadtxt(str(path), dtype=np.float64)
    except (OSError, ValueError) as error:
        raise InputError(f"{path}: not a 3x3 matrix of numbers ({error})") from None
    if K.shape != (3, 3) or K[2, 2] == 0 or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InputError(f"{path}: K must be a 3x3 intrinsic matrix with positive focals")
    h, w = shape
    if not (0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
        raise InputError(f"{path}: principal point ({K[0, 2]}, {K[1, 2]}) lies outside the "
                         f"{w}x{h} image; is K for another resolution?")
    return K


def read_depth(path, shape) -> np.ndarray:
    """(H, W) float64 depth prior from an EXR (channel Z, Y or R) or a ``.npy``; NaN = unknown."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file (the depth prior)")
    if path.suffix.lower() == ".npy":
        depth = np.load(path).astype(np.float64)
    elif path.suffix.lower() == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path), separate_channels=True) as exr:
            channels = {k: np.array(v.pixels) for k, v in exr.channels().items()}
        name = next((n for n in ("Z", "Y", "R") if n in channels), None)
        if name is None:
            raise InputError(f"{path}: a depth prior needs a Z (or Y, R) channel; has "
                             f"{sorted(channels)}")
        depth = channels[name].astype(np.float64)
    else:
        raise InputError(f"{path}: a depth prior must be .exr or .npy")
    if depth.shape != tuple(shape):
        raise InputError(f"{path}: the prior is {depth.shape[-1]}x{depth.shape[0]}, the normals "
                         f"{shape[1]}x{shape[0]}")
    return depth


def _fuse(depth, mask, prior, crossover_px, K):
    """Depth fused with a prior file or a named prior; returns (depth, report entries)."""
    from capture_pipeline.integration.prior_fusion import PRIORS, fuse_with_prior

    if prior in PRIORS:
        target = PRIORS[prior](depth, mask)
        scale = 1.0
    else:
        target = read_depth(prior, depth.shape)
        known = mask & np.isfinite(target) & np.isfinite(depth)
        if not known.any():
            raise InputError(f"{prior}: the prior has no finite value on the mask")
        # Perspective depth is relative (median 1): the prior gives it its metric scale.
        scale = float(np.median(target[known] / depth[known])) if K is not None else 1.0
        if K is None:
            target = target - np.median(target[known] - depth[known])
    fused = fuse_with_prior(scale * depth, target, mask, crossover_px)
    return fused, {"prior": str(prior), "prior_crossover_px": crossover_px,
                   "prior_scale": scale,
            "fusion": "screened Poisson, Nehab et al. 2005"}


def integrate_files(normals_path, out_dir, mask_path=None, K_path=None, method="dct",
                    pixel_size: float = 1.0, force: bool = False, prior=None,
                    crossover_px: float = 64.0) -> dict:
    """Integrate a normal map to ``out_dir/depth.exr`` and ``report.json``; returns the report.

    ``prior`` (a depth file in the output's units, or ``"plane"``) replaces the wavelengths
    above ``crossover_px`` pixels (see ``prior_fusion``); with K, the prior also sets the
    metric scale.
    """
    import OpenEXR

    from capture_pipeline.integration import integrate_normals
    from lightsim.atomic import atomic_path, write_text_atomic

    out = Path(out_dir)
    if (out / "depth.exr").exists() and not force:
        raise FileExistsError(f"{out / 'depth.exr'} exists; pass --force to overwrite")
    normals = read_normals(normals_path)
    finite = np.isfinite(normals).all(axis=2)
    mask = read_mask(mask_path, normals.shape[:2], "the normals") if mask_path else finite
    non_finite = int(np.count_nonzero(mask & ~finite))
    mask &= finite
    if not mask.any():
        raise InputError(f"{mask_path or normals_path}: the mask is empty")
    K = read_intrinsics(K_path, normals.shape[:2]) if K_path else None
    t0 = time.perf_counter()
    depth = integrate_normals(np.where(finite[..., None], normals, 0.0), mask, method, K,
                              pixel_size)
    fusion = {}
    if prior is not None:
        depth, fusion = _fuse(depth, mask, prior, crossover_px, K)
    seconds = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "depth.exr") as tmp:
        OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                     {"Z": np.ascontiguousarray(depth.astype(np.float32))}).write(str(tmp))
    report = {"normals": str(normals_path), "mask": str(mask_path) if mask_path else None,
              "K": K.tolist() if K is not None else None, "method": method,
              "projection": "perspective" if K is not None else "orthographic",
              "depth_units": "prior units" if fusion else
              "relative (median 1)" if K is not None else
              ("pixel_size units" if pixel_size != 1.0 else "pixels"),
              "pixels": int(mask.sum()), "non_finite_normals_masked": non_finite,
              "seconds": round(seconds, 3), **fusion}
    write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report
