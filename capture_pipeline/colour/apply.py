"""``lightsim capture colour apply``: a profile applied to a session's RAW images.

Each image is read linearly (RAW demosaicked at full resolution by default, or 2x2-binned at
half resolution as the chart was; TIFF/PNG decoded; the same dark and flat frames subtracted and
divided), taken through the profile to XYZ (D50), then to a linear, explicitly tagged
output space — ProPhoto RGB (D50, no adaptation), ITU-R BT.2020 or sRGB (D65, Bradford
adaptation) — and written as float EXR (with ``chromaticities``) or 16-bit TIFF. A batch goes on
past a bad file and lists the failures; an image from another camera than the profile's fails,
one of another size than the chart's is warned about.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["SPACES", "FORMATS", "apply_to_images", "to_space"]

SPACES = {"prophoto": "ProPhoto RGB", "rec2020": "ITU-R BT.2020", "srgb": "sRGB"}
"""Output space name -> colour-science colourspace (used linearly)."""
FORMATS = ("exr", "tiff")


def to_space(xyz: np.ndarray, space: str) -> tuple[np.ndarray, tuple]:
    """((..., 3) linear RGB in output space ``space`` (a key of ``SPACES``), its
    chromaticities (primaries and white, 8 numbers)) of XYZ relative to D50."""
    import colour

    colourspace = colour.RGB_COLOURSPACES[SPACES[space]]
    rgb = colour.XYZ_to_RGB(xyz, colourspace, illuminant=np.array([0.3457, 0.3585]),
                            chromatic_adaptation_transform="Bradford", apply_cctf_encoding=False)
    primaries = np.asarray(colourspace.primaries).ravel().tolist()
    white = np.asarray(colourspace.whitepoint).tolist()
    return rgb, tuple(primaries + white)


def _write(path: Path, rgb: np.ndarray, chromaticities: tuple, fmt: str, metadata: dict):
    from lightsim.atomic import atomic_path
    from lightsim.exr import write_exr_file

    if fmt == "exr":
        import OpenEXR

        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
                  "chromaticities": chromaticities,
                  "lightsim:colour": json.dumps(metadata)}
        with atomic_path(path) as tmp:
            write_exr_file(OpenEXR.File(header, {
                c: np.ascontiguousarray(rgb[..., k].astype(np.float32))
                for k, c in enumerate("RGB")}), tmp)
    else:
        import cv2

        pixels = np.round(np.clip(rgb, 0, 1) * 65535).astype(np.uint16)[..., ::-1]
        with atomic_path(path, suffix=".tiff") as tmp:
            if not cv2.imwrite(str(tmp), np.ascontiguousarray(pixels)):
                raise OSError(f"{path}: cannot write TIFF")
        sidecar = path.with_suffix(".json")
        sidecar.write_text(json.dumps({**metadata, "encoding": "linear 16-bit",
                                       "chromaticities": chromaticities}, indent=2) + "\n")


def _check_camera(name, profile: dict, image: np.ndarray, resolution: str) -> str | None:
    """Raise for another camera; return a warning for another size (None if it matches)."""
    from capture_pipeline.colour.images import read_camera_model

    camera = read_camera_model(name)
    if camera and profile.get("camera") and camera != profile["camera"]:
        raise ValueError(f"{name}: taken with {camera!r}, the profile is for "
                         f"{profile['camera']!r}; calibrate a chart shot with this camera")
    size = profile.get("image_size")
    if size and Path(name).suffix.lower() not in (".tif", ".tiff", ".png"):
        expected = [v * (2 if resolution == "full" else 1) for v in size]
        if list(image.shape[1::-1]) not in (expected, [v + 1 for v in expected]):
            return (f"{name}: {image.shape[1]}x{image.shape[0]} pixels, the chart's frame was "
                    f"{expected[0]}x{expected[1]} at this resolution")
    return None


def apply_to_images(profile_path, images, out_dir, space: str = "prophoto",
                    fmt: str = "exr", progress: bool = False, resolution: str = "full",
                    dark=None, flat=None, transfer=None, force: bool = False) -> dict:
    """Apply a profile to every image; returns ``{"written": [...], "failed": {name: why},
    "warnings": [...]}``. The images that succeed are written as one set
    (:class:`lightsim.output.OutputSet`); existing ones are replaced only with ``force``."""
    from rich.progress import Progress

    from capture_pipeline.colour.calibrate import read_frames
    from capture_pipeline.colour.characterisation import apply_profile, read_profile
    from capture_pipeline.colour.images import dark_flat, read_linear
    from capture_pipeline.colour.raw import RawError
    from lightsim.output import OutputSet

    if space not in SPACES:
        raise ValueError(f"--space {space!r}: choose one of {sorted(SPACES)}")
    if fmt not in FORMATS:
        raise ValueError(f"--format {fmt!r}: choose one of {FORMATS}")
    profile = read_profile(profile_path)
    dark_frame, flat_frame = read_frames(dark, flat, resolution, transfer)
    names = [f"{Path(name).stem}.{fmt}" for name in images]
    if len(set(names)) != len(names):
        raise ValueError("two images share a file name stem; their outputs would collide")
    output = OutputSet(out_dir, names, force)
    out = output.folder
    written, failed, warnings = [], {}, []
    with output as stage, Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("applying", total=len(images))
        for name in images:
            try:
                camera_rgb, saturated, info = read_linear(name, resolution, transfer)
                warning = _check_camera(name, profile, camera_rgb, resolution)
                camera_rgb = dark_flat(camera_rgb, dark_frame, flat_frame, (name, dark, flat))
                xyz = apply_profile(camera_rgb, profile)
                rgb, chromaticities = to_space(xyz, space)
                target = out / f"{Path(name).stem}.{fmt}"
                _write(stage / target.name, rgb, chromaticities, fmt, {
                    "profile": str(profile_path), "model": profile["model"],
                    "space": SPACES[space], "linear": True, "source": str(name),
                    "input": info})
                warnings += [warning] if warning else []
                if saturated.any():
                    warnings.append(f"{name}: {int(saturated.sum())} saturated pixels")
                written.append(str(target))
            except (RawError, ValueError, OSError) as error:
                failed[str(name)] = str(error)
            bar.advance(task)
    return {"written": written, "failed": failed, "warnings": warnings}
