"""Reading a nearby-LED rig manifest (JSON or YAML) for photometric stereo.

The manifest lists, per image, the LEDs that are on; lengths in mm in the camera frame (x right,
y up, z towards the camera)::

    {"camera": {"pixel_size_mm": 0.05}                      # orthographic, or
               {"focal_mm": 100, "pixel_pitch_mm": 0.0046},  # pinhole, principal point centred
     "plane_z_mm": -800,                                    # the painting plane z = const
     "mask": "mask.png",                                    # optional
     "images": [{"file": "g0.png",
                 "leds": [{"position_mm": [x, y, z], "direction": [dx, dy, dz],
                           "mu": 1.0, "intensity": [r, g, b]}, ...]}, ...]}

``direction`` and ``mu`` (radiance falls as cos^mu about the axis) are optional together; a
missing ``intensity`` is 1. For a pinhole camera each pixel is placed where its ray meets the
plane and the relief is then treated orthographically: the error is relief / distance (about
0.1 % for 1 mm of paint seen from 1 m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["MANIFEST_SUFFIXES", "manifest_layout", "nearby_geometry", "pixel_size_mm",
           "read_manifest", "read_manifest_file"]

MANIFEST_SUFFIXES = (".json", ".yaml", ".yml")


def read_manifest_file(path) -> dict:
    """The manifest file (JSON or YAML) as written, without checks beyond readability."""
    from capture_pipeline.specfile import read_spec_file

    return read_spec_file(path, "rig manifest")


def manifest_layout(path) -> dict:
    """The manifest without its images: ``names``, ``folder``, the LEDs (``positions_mm``,
    ``owner``, ``directions``, ``anisotropy``, ``rgb``), ``camera``, ``plane_z_mm``,
    ``intensities`` (k, 3: each image's summed LED intensity), distant-light ``lights`` and
    ``mask_path``."""
    path = Path(path)
    manifest = read_manifest_file(path)
    if not isinstance(manifest, dict):
        raise ValueError(f"{path}: a rig manifest is a mapping with camera, plane_z_mm, images")
    for key in ("camera", "plane_z_mm", "images"):
        if key not in manifest:
            raise ValueError(f"{path}: the manifest has no {key!r} (see capture_pipeline.ps."
                             "manifest for the layout)")
    entries = manifest["images"]
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ValueError(f"{path}: 'images' must be a list of {{file, leds}} entries")
    plane_z = _finite(path, "plane_z_mm", manifest["plane_z_mm"], 1)[0]
    _check_camera(path, manifest["camera"])
    names = [entry.get("file") for entry in entries]
    positions, owner, axes, mu, rgb = [], [], [], [], []
    for index, entry in enumerate(entries):
        leds = entry.get("leds") or []
        if not isinstance(names[index], str) or not names[index] or not isinstance(leds, list) \
                or not leds:
            raise ValueError(f"{path}: images[{index}] needs a 'file' and a list of LEDs")
        for j, led in enumerate(leds):
            where = f"images[{index}].leds[{j}]"
            if not isinstance(led, dict) or "position_mm" not in led:
                raise ValueError(f"{path}: {where} needs 'position_mm' [x, y, z] (mm, camera "
                                 "frame)")
            position = _finite(path, f"{where}.position_mm", led["position_mm"], 3)
            if position[2] <= plane_z:
                raise ValueError(f"{path}: {where} is at z = {position[2]:g} mm, behind the "
                                 f"painting plane z = {plane_z:g} mm; z points towards the "
                                 "camera")
            intensity = _finite(path, f"{where}.intensity", led.get("intensity", [1, 1, 1]), 3)
            if intensity.min() < 0 or intensity.max() <= 0:
                raise ValueError(f"{path}: {where}.intensity {intensity.tolist()} must be "
                                 "non-negative and not all zero")
            positions.append(position)
            owner.append(index)
            axes.append(_finite(path, f"{where}.direction", led.get("direction", [0, 0, -1]), 3))
            mu.append(_finite(path, f"{where}.mu", led.get("mu", 0.0), 1)[0]
                      if "direction" in led else 0.0)
            rgb.append(intensity)
    k = len(names)
    if k < 3:
        raise ValueError(f"{path}: {k} images; photometric stereo needs at least three lights")
    positions, owner, rgb = np.array(positions, float), np.array(owner), np.array(rgb, float)
    totals = np.zeros((k, 3))
    np.add.at(totals, owner, rgb)
    centroids = np.zeros((k, 3))
    np.add.at(centroids, owner, positions)
    centroids /= np.bincount(owner, minlength=k)[:, None]
    lights = centroids - [0.0, 0.0, plane_z]
    return {"names": names, "folder": path.parent, "positions_mm": positions, "owner": owner,
            "directions": np.array(axes, float), "anisotropy": np.array(mu, float), "rgb": rgb,
            "camera": manifest["camera"], "plane_z_mm": plane_z, "intensities": totals,
            "lights": lights / np.linalg.norm(lights, axis=1, keepdims=True),
            "mask_path": path.parent / manifest["mask"] if "mask" in manifest else None,
            "path": path}


def _finite(path, where: str, value, n: int) -> np.ndarray:
    """``value`` as n finite floats, or a ValueError naming the manifest key."""
    try:
        array = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        array = np.array([])
    if array.shape != (n,) or not np.isfinite(array).all():
        want = "a finite number" if n == 1 else f"{n} finite numbers"
        raise ValueError(f"{path}: {where} must be {want}, got {value!r}")
    return array


def _check_camera(path, camera) -> None:
    if not isinstance(camera, dict):
        raise ValueError(f"{path}: 'camera' must be a mapping with pixel_size_mm, or focal_mm "
                         "and pixel_pitch_mm")
    for key in ("pixel_size_mm", "focal_mm", "pixel_pitch_mm"):
        if key in camera and not _finite(path, f"camera.{key}", camera[key], 1)[0] > 0:
            raise ValueError(f"{path}: camera.{key} must be positive, got {camera[key]!r}")


def nearby_geometry(layout: dict, h: int, w: int, rows: slice = slice(None)) -> dict:
    """The ``"nearby"`` entries (without images) for image rows ``rows`` of an H x W frame."""
    pixel_x, pixel_y, pixel_size = _pixel_coordinates(layout["camera"], h, w,
                                                      layout["plane_z_mm"], layout["path"])
    pixel_x, pixel_y = pixel_x[rows], pixel_y[rows]
    if "pixel_size_mm" in layout["camera"]:
        view = np.array([0.0, 0.0, 1.0])
    else:                                   # towards the pinhole at the origin
        view = -np.stack([pixel_x, pixel_y, np.full_like(pixel_x, layout["plane_z_mm"])],
                         axis=2)
        view /= np.linalg.norm(view, axis=2, keepdims=True)
    return {key: layout[key] for key in ("positions_mm", "owner", "directions", "anisotropy",
                                         "rgb", "plane_z_mm")} | {
        "pixel_x_mm": pixel_x, "pixel_y_mm": pixel_y, "pixel_size_mm": pixel_size,
        "view": view}


def pixel_size_mm(layout: dict) -> float:
    """The size of a pixel on the painting plane (mm) of a :func:`manifest_layout`."""
    return _pixel_coordinates(layout["camera"], 1, 1, layout["plane_z_mm"], layout["path"])[2]


def read_manifest(path) -> dict:
    """The :func:`capture_pipeline.ps.dataset.read_diligent` dictionary plus ``"nearby"``.

    ``"lights"`` are the distant-light approximation (plane centre to each image's LED
    centroid) and ``"images"`` are divided by each image's summed LED intensity, so that the
    distant-light methods run on a manifest too; ``"nearby"`` keeps the raw images and the
    LED geometry for :func:`capture_pipeline.ps.nearby.estimate_nearby`.
    """
    from capture_pipeline.imageio import read_mask
    from capture_pipeline.ps.dataset import read_images

    layout = manifest_layout(path)
    raw = read_images(layout["folder"], layout["names"])
    k, h, w, _ = raw.shape
    totals = layout["intensities"]
    return {"images": raw / totals[:, None, None, :], "lights": layout["lights"],
            "intensities": totals, "mask": read_mask(layout["mask_path"], (h, w)),
            "names": layout["names"],
            "nearby": {**nearby_geometry(layout, h, w), "images": raw}}


def _pixel_coordinates(camera: dict, h: int, w: int, plane_z: float, path: Path):
    """(H, W) x and y in mm where each pixel's ray meets the plane, and the pixel size there."""
    if "pixel_size_mm" in camera:
        size = float(camera["pixel_size_mm"])
    elif "focal_mm" in camera and "pixel_pitch_mm" in camera:
        if plane_z >= 0:
            raise ValueError(f"{path}: plane_z_mm must be negative (in front of a pinhole "
                             "camera looking down -z)")
        size = float(camera["pixel_pitch_mm"]) / float(camera["focal_mm"]) * -plane_z
    else:
        raise ValueError(f"{path}: camera needs 'pixel_size_mm' (orthographic) or 'focal_mm' "
                         "and 'pixel_pitch_mm' (pinhole)")
    x = (np.arange(w) + 0.5 - w / 2) * size
    y = (h / 2 - np.arange(h) - 0.5) * size
    return np.broadcast_to(x, (h, w)), np.broadcast_to(y[:, None], (h, w)), size
