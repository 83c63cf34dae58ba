"""Reading captures linearly: camera RAW through LibRaw, TIFF and PNG with their transfer curve
decoded, optional dark-frame subtraction and flat-field division.

* RAW (DNG, Hasselblad .fff/.3fr, CR2, NEF, ARW...): at half resolution without demosaicking
  (``raw.read_raw_binned``, what characterisation samples) or at full resolution, demosaicked by
  LibRaw's AHD in the camera's own RGB with unit white balance, no gamma, no brightening and no
  maximum adjustment, so that both resolutions share one scale (checked to 0.2 %).
* TIFF (8/16-bit) and PNG (8/16-bit): the code values are decoded by the transfer curve of their
  ICC profile (sRGB and Display P3 share the IEC 61966-2-1 curve; ProPhoto's ROMM curve; a
  linear profile), of the PNG ``sRGB``/``gAMA`` chunks, or of ``transfer`` when given. A file
  that says nothing is taken as sRGB, and the returned info says it was assumed.
* Dark and flat frames (same reading route and size): ``(image - dark) / flat_n`` with
  ``flat_n = (flat - dark) / mean(flat - dark)`` per channel, so exposure is kept and only the
  light fall-off and vignetting are divided out.

References
----------
IEC 61966-2-1:1999. Multimedia systems and equipment - Colour measurement and management -
Part 2-1: Default RGB colour space - sRGB.
ISO 22028-2:2013. Photography and graphic technology - Extended colour encodings for digital
image storage, manipulation and interchange - Part 2: ROMM RGB.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from capture_pipeline.colour.raw import RawError, read_raw_binned

__all__ = ["ENCODED_SUFFIXES", "TRANSFERS", "read_linear", "read_raw_full", "dark_flat",
           "read_camera_model"]

ENCODED_SUFFIXES = {".tif", ".tiff", ".png"}
"""Display-encoded files; anything else is handed to LibRaw."""


def _srgb_decode(v):
    from lightsim.display import srgb_decode

    return srgb_decode(v)


def _romm_decode(v):
    return np.where(v < 16 * 0.001953125, v / 16.0, v ** 1.8)


TRANSFERS = {
    "linear": lambda v: v,
    "srgb": _srgb_decode,
    "p3": _srgb_decode,  # Display P3 uses the sRGB curve (its primaries do not matter here)
    "prophoto": _romm_decode,
}
"""Transfer curve name -> decoding function of code values in [0, 1]."""

_ICC_NAMES = (("display p3", "p3"), ("p3", "p3"), ("srgb", "srgb"), ("prophoto", "prophoto"),
              ("romm", "prophoto"), ("linear", "linear"))


def _transfer_of(path: Path) -> tuple[str | None, str]:
    """(transfer name or None, where it came from) from the file's own metadata."""
    from PIL import Image, ImageCms

    try:
        with Image.open(path) as image:
            info = dict(image.info)
    except OSError:
        return None, "no readable metadata"
    if info.get("icc_profile"):
        description = ImageCms.getProfileDescription(
            ImageCms.ImageCmsProfile(io.BytesIO(info["icc_profile"]))).strip()
        for key, name in _ICC_NAMES:
            if key in description.lower():
                return name, f"ICC profile {description!r}"
        raise ValueError(f"{path}: cannot tell the transfer curve of ICC profile "
                         f"{description!r}; pass --transfer {'|'.join(TRANSFERS)}")
    if "srgb" in info:
        return "srgb", "PNG sRGB chunk"
    if "gamma" in info and abs(float(info["gamma"]) - 1.0) < 1e-3:
        return "linear", "PNG gAMA 1.0"
    return None, "no colour metadata"


def _read_encoded(path: Path, transfer: str | None):
    from capture_pipeline.imageio import imread

    pixels = imread(path, what="TIFF or PNG")
    if pixels.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"{path}: {pixels.dtype} samples; give 8- or 16-bit RGB")
    if pixels.ndim != 3 or pixels.shape[2] < 3:
        raise ValueError(f"{path}: needs three colour channels, has shape {pixels.shape}")
    top = float(np.iinfo(pixels.dtype).max)
    codes = pixels[..., 2::-1].astype(np.float64) / top
    source = "--transfer"
    if transfer is None:
        transfer, source = _transfer_of(path)
        if transfer is None:
            transfer, source = "srgb", f"assumed ({source})"
    if transfer not in TRANSFERS:
        raise ValueError(f"--transfer {transfer!r}: choose one of {sorted(TRANSFERS)}")
    info = {"format": path.suffix.lower().lstrip("."), "bits": 8 * pixels.dtype.itemsize,
            "transfer": transfer, "transfer_source": source}
    return TRANSFERS[transfer](codes), (pixels[..., :3] >= top).any(axis=2), info


def read_raw_full(path) -> tuple[np.ndarray, np.ndarray]:
    """((H, W, 3) float64 linear camera RGB in [0, 1], (H, W) bool saturated), demosaicked."""
    import rawpy

    path = Path(path)
    try:
        with rawpy.imread(str(path)) as raw:
            white = float(raw.white_level)
            saturated = raw.raw_image_visible >= white - 1
            rgb = raw.postprocess(
                gamma=(1, 1), no_auto_bright=True, output_bps=16, use_camera_wb=False,
                use_auto_wb=False, user_wb=[1.0, 1.0, 1.0, 1.0],
                output_color=rawpy.ColorSpace.raw, user_flip=0, adjust_maximum_thr=0.0,
                demosaic_algorithm=rawpy.DemosaicAlgorithm.AHD,
                highlight_mode=rawpy.HighlightMode.Clip)
    except (rawpy.LibRawError, OSError) as error:
        raise RawError(f"{path}: LibRaw cannot read it ({error}); is it a complete RAW file?") \
            from None
    h, w = rgb.shape[:2]
    return rgb.astype(np.float64) / 65535.0, saturated[:h, :w]


def read_linear(path, resolution: str = "half", transfer: str | None = None):
    """(image (H, W, 3) float64 linear, saturated (H, W) bool, info dict) of any capture.

    ``resolution`` applies to RAW files: ``"half"`` (2x2 binning, no demosaicking) or
    ``"full"`` (demosaicked); TIFF and PNG are read at their size. ``transfer`` overrides the
    curve a TIFF or PNG declares.

    Raises
    ------
    RawError, ValueError
        A missing, unreadable or unsupported file (the message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise RawError(f"{path}: no such file")
    if path.suffix.lower() in ENCODED_SUFFIXES:
        return _read_encoded(path, transfer)
    if resolution not in ("half", "full"):
        raise ValueError(f"resolution {resolution!r}: choose half or full")
    image, saturated = read_raw_binned(path) if resolution == "half" else read_raw_full(path)
    return image, saturated, {"format": "raw", "resolution": resolution, "transfer": "linear",
                              "transfer_source": "sensor data"}


def read_camera_model(path) -> str | None:
    """``"Make Model"`` from the first IFD of a TIFF-based file (DNG, NEF, CR2, ARW, .fff,
    .3fr, TIFF), or None when the file has no such tags or is not TIFF-based."""
    import tifffile

    try:
        with tifffile.TiffFile(str(path)) as tif:
            tags = tif.pages[0].tags
            parts = [str(tags[code].value).strip("\x00 ") for code in (271, 272) if code in tags]
    except Exception:  # not TIFF-based (CR3, RAF...), or damaged: no model to compare
        return None
    return " ".join(p for p in parts if p) or None


def dark_flat(image: np.ndarray, dark: np.ndarray | None = None,
              flat: np.ndarray | None = None, names=("image", "dark", "flat")) -> np.ndarray:
    """``(image - dark) / normalised (flat - dark)`` (either frame optional; see module doc).

    Raises
    ------
    ValueError
        A frame of another size than the image, or a flat with non-positive pixels.
    """
    out = np.asarray(image, dtype=np.float64)
    for frame, name in ((dark, names[1]), (flat, names[2])):
        if frame is not None and frame.shape != out.shape:
            raise ValueError(f"{name}: {frame.shape[1]}x{frame.shape[0]} does not match "
                             f"{names[0]} {out.shape[1]}x{out.shape[0]}")
    if dark is not None:
        out = out - dark
    if flat is not None:
        field = flat - dark if dark is not None else np.asarray(flat, dtype=np.float64)
        if np.any(field <= 0):
            raise ValueError(f"{names[2]}: {int(np.sum(np.any(field <= 0, axis=-1)))} pixels "
                             "are not brighter than the dark frame; shoot the flat brighter")
        out = out / (field / field.reshape(-1, field.shape[-1]).mean(axis=0))
    return out
