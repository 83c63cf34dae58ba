"""Images of the capture pipeline that are not maps (textures, thumbnails, masks of foreign
datasets); the maps go through :mod:`capture_pipeline.maps`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["read_mask", "write_png"]


def write_png(path: Path, pixels: np.ndarray) -> None:
    """PNG of (H, W) or (H, W, 3) RGB uint8/uint16 pixels (OpenCV keeps 16 bits)."""
    import cv2

    from lightsim.atomic import atomic_path

    image = pixels[..., ::-1] if pixels.ndim == 3 else pixels
    with atomic_path(path, suffix=".png") as tmp:
        if not cv2.imwrite(str(tmp), np.ascontiguousarray(image)):
            raise OSError(f"{path}: cannot write PNG")


def read_mask(path, shape, against: str = "the images") -> np.ndarray:
    """(H, W) bool mask from an image file (non-zero = inside); all True when ``path`` is None.

    Raises
    ------
    ValueError
        An unreadable file, or a mask of another size than ``shape`` (named ``against``).
    """
    import cv2

    if path is None:
        return np.ones(shape, bool)
    mask = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if mask is None:
        raise ValueError(f"{path}: not a readable mask image")
    if mask.shape != tuple(shape):
        raise ValueError(f"{path}: the mask is {mask.shape[1]}x{mask.shape[0]}, {against} "
                         f"{shape[1]}x{shape[0]}")
    return mask > 0
