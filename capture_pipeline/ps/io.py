"""``lightsim capture ps``: a DiLiGenT-layout dataset to albedo, normal, mask and residual maps."""

from __future__ import annotations

import json
import resource
import time
from pathlib import Path

import numpy as np

__all__ = ["DEFAULT_ALPHA", "layout_pitch_mm", "run_photometric_stereo", "write_ps_maps"]


FLAT_FIELD_MODES = ("radiometric", "bias")
LOBE_ALTERNATIONS = 3
"""Lobe fit / highlight removal / nearby re-estimation rounds of ``--method near``."""
DEFAULT_ALPHA = 0.2
"""GGX alpha written as the roughness map where no lobe is fitted (distant-light methods): an
assumed satin varnish, said so in the report, so that every method's maps make an asset."""


def layout_pitch_mm(layout: dict) -> float | None:
    """The pixel pitch on the painting (mm) of a rig manifest's camera; None for a DiLiGenT
    folder, which does not say."""
    if "camera" not in layout:
        return None
    from capture_pipeline.ps.manifest import pixel_size_mm

    return pixel_size_mm(layout)


def write_ps_maps(out: Path, albedo, normals, mask, residual, pitch_mm, alpha=None, labels=None,
                  specular=None) -> dict:
    """Write the stage's maps through the map contract; returns the report's ``maps`` entry.

    ``alpha`` (H, W) is the fitted GGX roughness (``DEFAULT_ALPHA`` when None), ``labels``
    the 1-based material labels and ``specular`` the reflection map, where a lobe was fitted.
    """
    from capture_pipeline.maps import write_map

    written = [write_map(out, "albedo", albedo, pitch_mm=pitch_mm),
               write_map(out, "normal", normals, pitch_mm=pitch_mm),
               write_map(out, "mask", mask, pitch_mm=pitch_mm),
               write_map(out, "residual", np.where(mask, residual, 0.0), pitch_mm=pitch_mm)]
    fitted = alpha is not None
    alpha = np.full(mask.shape, DEFAULT_ALPHA) if alpha is None else alpha
    written.append(write_map(out, "roughness", np.where(mask, alpha, 0.0), pitch_mm=pitch_mm,
                             fitted=fitted))
    if labels is not None:
        written.append(write_map(out, "materials", np.where(mask, labels, 0), pitch_mm=pitch_mm))
    if specular is not None:
        written.append(write_map(out, "specular", specular, pitch_mm=pitch_mm))
    return {"written": [meta["map"] for meta in written], "pixel_pitch_mm": pitch_mm,
            "roughness": "fitted GGX lobe" if fitted else
            f"assumed: GGX alpha {DEFAULT_ALPHA} everywhere (no lobe fitted by this method)"}


def _frame_count_and_size(layout: dict) -> tuple[int, int, int]:
    import pyvips

    first = Path(layout["folder"]) / layout["names"][0]
    try:
        header = pyvips.Image.new_from_file(str(first))
    except pyvips.Error as error:
        raise ValueError(f"{first}: not a readable image ({str(error).strip()})") from None
    return len(layout["names"]), header.width, header.height


def run_photometric_stereo(dataset, out_dir, method: str = "ls", force: bool = False,
                           flat=None, flat_mode: str = "radiometric", ior: float = 1.55,
                           memory="6GB", progress: bool = False, materials: int = 1) -> dict:
    """Estimate and write ``albedo.exr``, ``normal.exr``, ``normal.png`` (16-bit, n = v/65535*2-1),
    ``mask.png``, ``residual.exr`` (per-pixel RMS re-rendering error) and ``report.json``.

    ``dataset`` is a DiLiGenT-layout folder or a rig manifest (:mod:`.manifest`); ``method``
    is one of :data:`capture_pipeline.ps.METHODS` or "near" (nearby LEDs, manifest only).
    ``flat`` is a folder of flat-target frames, one per light (see
    :mod:`capture_pipeline.ps.flatfield`): ``flat_mode`` "radiometric" divides the images by
    them, "bias" removes the normal-bias field measured on them. With "near", a GGX lobe of a
    varnish of index ``ior`` is fitted too (:mod:`.specular`): ``roughness.exr`` and
    ``specular.exr`` (the reflection map: observed minus Lambertian, mean over the images),
    one lobe per material when ``materials`` > 1 (:mod:`.materials`: k-means on the albedo).

    When all frames at once would exceed ``memory`` (bytes, or "6GB"), the frames are
    streamed and solved by bands of rows with resume (:mod:`.tiled`); for "near" that route fits
    the lobe on a sample of pixels and removes it in a second pass, without surface refinement."""
    from capture_pipeline.ps import estimate_normals
    from capture_pipeline.ps.dataset import read_diligent, read_flat_frames
    from capture_pipeline.ps.flatfield import (check_flat_frames, correct_radiometric,
                                               rotate_by_bias)
    from capture_pipeline.ps.manifest import MANIFEST_SUFFIXES, read_manifest
    from capture_pipeline.ps.materials import fit_lobe_per_material
    from lightsim.atomic import write_text_atomic

    if flat_mode not in FLAT_FIELD_MODES:
        raise ValueError(f"flat-field mode {flat_mode!r}: choose one of {FLAT_FIELD_MODES}")
    out = Path(out_dir)
    if (out / "report.json").exists() and not force:
        raise FileExistsError(f"{out / 'report.json'} exists; pass --force to overwrite")
    is_manifest = Path(dataset).suffix.lower() in MANIFEST_SUFFIXES
    if method == "near" and not is_manifest:
        raise ValueError(f"{dataset}: --method near needs a rig manifest (.json/.yaml) with LED "
                         "positions; a DiLiGenT folder has distant lights only")
    from capture_pipeline.ps import tiled
    from capture_pipeline.ps.dataset import diligent_layout
    from capture_pipeline.ps.manifest import manifest_layout

    budget = tiled.parse_memory(memory)
    layout = manifest_layout(dataset) if is_manifest else diligent_layout(dataset)
    k, width, height = _frame_count_and_size(layout)
    if tiled.needs_tiles(budget, k, width, height, flats=flat is not None):
        if method not in ("ls", "robust", "near"):
            raise ValueError(f"unknown photometric-stereo method {method!r}")
        return tiled.run_tiled({**layout, "layout": layout}, out, method, budget, flat,
                               flat_mode, force, progress, ior=ior, materials=materials)
    data = read_manifest(dataset) if is_manifest else read_diligent(dataset)
    images, lights, mask = data["images"], data["lights"], data["mask"]
    flats = None if flat is None else read_flat_frames(flat, data)
    if flats is not None:
        check_flat_frames(flats)
        if method == "near":                # the LED model carries the intensities itself
            flats = flats * data["intensities"][:, None, None, :]
    if flats is not None and flat_mode == "radiometric" and method != "near":
        images = correct_radiometric(images, flats)
    finite = np.isfinite(images).all(axis=(0, 3))
    saturated = (images >= 0.999 * images.max()).any(axis=3).sum(axis=0) > 0
    mask = mask & finite
    t0 = time.perf_counter()
    if method == "near":
        gain_flats = flats if flat_mode == "radiometric" else None
        normals, albedo, vectors, images, points = _estimate_near(data["nearby"], mask,
                                                                  gain_flats)
    else:
        normals, albedo = estimate_normals(images, lights, mask, method)
        vectors = np.broadcast_to(lights[None, :, None, None, :],
                                  (3, len(lights)) + normals.shape)
    if flats is not None and flat_mode == "bias":
        if method == "near":
            flat_normals = _estimate_near({**data["nearby"], "images": flats},
                                          np.ones(mask.shape, bool))[0]
        else:
            flat_normals, _ = estimate_normals(flats, lights, None, method)
        normals = np.where(mask[..., None], rotate_by_bias(np.nan_to_num(normals),
                                                           np.nan_to_num(flat_normals)), np.nan)
    lobe = None
    for _ in range(LOBE_ALTERNATIONS if method == "near" else 0):
        # highlights bias the Lambertian normals: fit the lobe, remove it, re-estimate; a
        # pixel the last estimate left undefined (no light above its normal) sits out the fit
        fitted = mask & np.isfinite(normals).all(axis=2) & np.isfinite(albedo).all(axis=2)
        lobe = fit_lobe_per_material(data["nearby"], images, np.nan_to_num(normals), points,
                                     fitted, ior, np.nan_to_num(albedo), materials)
        diffuse_only = images - lobe["highlight"][..., None]
        normals, albedo, vectors, _, points = _estimate_near({**data["nearby"],
                                                              "images": diffuse_only}, mask)
    seconds = time.perf_counter() - t0
    shading = np.clip(np.einsum("ckhwj,hwj->khwc", vectors, np.nan_to_num(normals)), 0, None)
    prediction = shading * np.nan_to_num(albedo)[None]
    if lobe is not None:
        prediction = prediction + lobe["highlight"][..., None]
    residual = np.sqrt(np.mean((prediction - images) ** 2, axis=(0, 3)))
    shadowed = int(((shading[..., 0] <= 0) & mask[None]).sum())
    out.mkdir(parents=True, exist_ok=True)
    maps = write_ps_maps(out, albedo, normals, mask, residual, layout_pitch_mm(layout),
                         None if lobe is None else lobe["alpha_map"],
                         None if lobe is None else lobe["labels"] + 1,
                         None if lobe is None else lobe["reflection"])
    report = {"dataset": str(dataset), "method": method, "images": len(data["names"]),
              "flat_field": None if flat is None else {"frames": str(flat), "mode": flat_mode},
              "specular_lobe": None if lobe is None else {
                  "model": "GGX", "ior": ior, "materials": len(lobe["clusters"]),
                  "roughness": lobe["alpha"], "clusters": lobe["clusters"]},
              "maps": maps, "light_directions": lights.tolist(), "pixels": int(mask.sum()),
              "shadowed_observations": shadowed,
              "saturated_pixels": int((saturated & mask).sum()),
              "mean_residual": float(residual[mask].mean()), "seconds": round(seconds, 3),
              "route": "in memory", "memory_budget_gib": round(budget / 2**30, 3),
              "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report


def _estimate_near(nearby: dict, mask: np.ndarray, flats: np.ndarray | None = None):
    """Normals, (H, W, 3) albedo, (3, k, H, W, 3) per-channel irradiance vectors and the images
    used, for :func:`capture_pipeline.ps.nearby.estimate_nearby` (grey: the channels' mean).

    With ``flats``, each image is multiplied by the flat target's modelled over observed
    irradiance (normalised to mean 1): the LED model keeps the inverse-square and anisotropy
    falloff, the flat frames correct what it leaves out (vignetting, LED pattern)."""
    from capture_pipeline.ps.nearby import estimate_nearby, irradiance_vectors
    from capture_pipeline.ps.woodham import albedo_per_channel

    rgb, images, owner = nearby["rgb"], nearby["images"], nearby["owner"]
    geometry = dict(directions=nearby["directions"], anisotropy=nearby["anisotropy"])
    plane = np.stack([nearby["pixel_x_mm"], nearby["pixel_y_mm"],
                      np.full(nearby["pixel_x_mm"].shape, nearby["plane_z_mm"])], axis=2)

    def vectors_at(points):
        return np.stack([irradiance_vectors(points, nearby["positions_mm"], owner, len(images),
                                            intensities=rgb[:, c], **geometry)
                         for c in range(3)])

    if flats is not None:
        modelled = np.moveaxis(vectors_at(plane)[..., 2], 0, 3)      # (k, H, W, 3)
        gain = modelled / flats
        images = images * gain / gain.mean(axis=(1, 2), keepdims=True)
    normals, _, height = estimate_nearby(
        images.mean(axis=3), nearby["positions_mm"], nearby["pixel_x_mm"], nearby["pixel_y_mm"],
        nearby["pixel_size_mm"], nearby["plane_z_mm"], intensities=rgb.mean(axis=1),
        mask=mask, owner=owner, **geometry)
    points = np.concatenate([plane[..., :2], height[..., None]], axis=2)
    vectors = vectors_at(points)
    albedo = np.stack([albedo_per_channel(images[..., c:c + 1], vectors[c],
                                          np.nan_to_num(normals))[..., 0] for c in range(3)],
                      axis=2)
    return normals, np.where(mask[..., None], albedo, np.nan), vectors, images, points
