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
    """(H, W, 3) float64 unit normals from a normal map (:mod:`capture_pipeline.maps`: the
    EXR's nx, ny, nz, or a foreign file's R, G, B; or a 16-bit PNG, n = v / 65535 * 2 - 1)."""
    from capture_pipeline.maps import read_map

    return read_map(path, "normal")[0]


def read_intrinsics(path, shape) -> np.ndarray:
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")         # an empty file: refused below
            K = np.loadtxt(str(path), dtype=np.float64)
    except (OSError, ValueError) as error:
        raise InputError(f"{path}: not a 3x3 matrix of numbers ({error})") from None
    if K.shape != (3, 3) or not np.isfinite(K).all() or K[2, 2] == 0 or K[0, 0] <= 0 \
            or K[1, 1] <= 0:
        raise InputError(f"{path}: K must be a 3x3 intrinsic matrix of finite numbers with "
                         "positive focals")
    h, w = shape
    if not (0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
        raise InputError(f"{path}: principal point ({K[0, 2]}, {K[1, 2]}) lies outside the "
                         f"{w}x{h} image; is K for another resolution?")
    return K


def read_depth(path, shape) -> tuple[np.ndarray, str | None]:
    """((H, W) float64 depth prior, its declared units or None) from a depth map EXR
    (:mod:`capture_pipeline.maps`), a foreign EXR (channel Z, Y or R) or a ``.npy``; NaN =
    unknown."""
    from capture_pipeline.maps import MapError, read_map

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file (the depth prior)")
    if path.suffix.lower() == ".npy":
        depth = np.load(path).astype(np.float64)
        units = None
    elif path.suffix.lower() == ".exr":
        import OpenEXR

        try:
            depth, meta = read_map(path, "depth")
            units = meta["units"]
        except MapError:                    # a foreign depth: no declared units
            with OpenEXR.File(str(path), separate_channels=True) as exr:
                channels = {k: np.array(v.pixels) for k, v in exr.channels().items()}
            name = next((n for n in ("Z", "Y", "R") if n in channels), None)
            if name is None:
                raise InputError(f"{path}: a depth prior needs a Z (or Y, R) channel; has "
                                 f"{sorted(channels)}") from None
            depth, units = channels[name].astype(np.float64), None
    else:
        raise InputError(f"{path}: a depth prior must be .exr or .npy")
    if depth.shape != tuple(shape):
        raise InputError(f"{path}: the prior is {depth.shape[-1]}x{depth.shape[0]}, the normals "
                         f"{shape[1]}x{shape[0]}")
    return depth, units


def _fuse(depth, mask, prior, crossover_px, K, units):
    """Depth fused with a prior file or a named prior; returns (depth, report entries, units).
    A prior file that declares its units must be in ``units`` (orthographic) or, with K, in
    millimetres; one that does not is taken to be in them."""
    from capture_pipeline.integration.prior_fusion import PRIORS, fuse_with_prior

    if prior in PRIORS:
        target = PRIORS[prior](depth, mask)
        scale = 1.0
    else:
        target, declared = read_depth(prior, depth.shape)
        if K is not None:
            units = declared or "mm"
        elif declared is not None and declared != units:
            raise InputError(f"{prior}: the prior is in {declared}, the integrated depth in "
                             f"{units}; give --pixel-size (or a prior in {units})")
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
                   "fusion": "screened Poisson, Nehab et al. 2005"}, units


def integrate_files(normals_path, out_dir, mask_path=None, K_path=None, method="dct",
                    pixel_size: float | None = None, force: bool = False, prior=None,
                    crossover_px: float = 64.0) -> dict:
    """Integrate a normal map to ``out_dir/depth.exr`` and ``report.json``; returns the report.

    The depth map (:mod:`capture_pipeline.maps`) is in millimetres when the pixel pitch is
    known (``pixel_size`` in mm, or the pitch the normal map declares; they must agree), in
    pixels otherwise, and relative (median 1) for a perspective integration (``K_path``)
    without a metric prior. ``prior`` (a depth file, or ``"plane"``) replaces the wavelengths
    above ``crossover_px`` pixels (see ``prior_fusion``); with K, the prior also sets the
    metric scale. Both files are written as one set (:class:`lightsim.output.OutputSet`).
    """
    from capture_pipeline.integration import integrate_normals
    from capture_pipeline.maps import read_map, write_map
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    output = OutputSet(out_dir, ["depth.exr", "report.json"], force)
    if pixel_size is not None and not (np.isfinite(pixel_size) and pixel_size > 0):
        raise InputError(f"--pixel-size {pixel_size}: must be a positive pitch in mm")
    normals, meta = read_map(normals_path, "normal")
    declared = meta.get("pixel_pitch_mm")
    if pixel_size is not None and declared is not None and abs(pixel_size / declared - 1) > 0.01:
        raise InputError(f"{normals_path}: the normal map declares a pitch of {declared:g} mm, "
                         f"--pixel-size says {pixel_size:g} mm")
    pitch = pixel_size if pixel_size is not None else declared
    finite = np.isfinite(normals).all(axis=2)
    mask = read_mask(mask_path, normals.shape[:2], "the normals") if mask_path else finite
    non_finite = int(np.count_nonzero(mask & ~finite))
    mask &= finite
    if not mask.any():
        raise InputError(f"{mask_path or normals_path}: the mask is empty")
    K = read_intrinsics(K_path, normals.shape[:2]) if K_path else None
    units = "relative" if K is not None else "mm" if pitch is not None else "px"
    t0 = time.perf_counter()
    depth = integrate_normals(np.where(finite[..., None], normals, 0.0), mask, method, K,
                              1.0 if pitch is None else pitch)
    fusion = {}
    if prior is not None:
        depth, fusion, units = _fuse(depth, mask, prior, crossover_px, K, units)
    seconds = time.perf_counter() - t0
    report = {"normals": str(normals_path), "mask": str(mask_path) if mask_path else None,
              "K": K.tolist() if K is not None else None, "method": method,
              "projection": "perspective" if K is not None else "orthographic",
              "depth_units": units, "pixel_pitch_mm": pitch,
              "pixels": int(mask.sum()), "non_finite_normals_masked": non_finite,
              "seconds": round(seconds, 3), **fusion}
    with output as stage:
        write_map(stage, "depth", depth, units=units, pitch_mm=pitch, method=method)
        write_text_atomic(stage / "report.json", json.dumps(report, indent=2) + "\n")
    return report
