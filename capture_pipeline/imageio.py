"""Images of the capture pipeline that are not maps (textures, thumbnails, masks of foreign
datasets); the maps go through :mod:`capture_pipeline.maps`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["check_complete", "imread", "read_mask", "write_png"]

_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"
"""The IEND chunk every PNG ends with (ISO/IEC 15948, section 11.2.5)."""


def check_complete(path) -> None:
    """Refuse a missing, empty or truncated image file before any decoder sees it.

    OpenCV and libvips decode what they can of a truncated PNG or JPEG, warn on the terminal
    and return the rest as black, so a frame cut short by a copy would pass unnoticed. The
    checks cost one seek: a PNG must end with its IEND chunk, a JPEG with its EOI marker
    (FF D9, within its last kilobyte), and every strip or tile of a TIFF must lie inside the
    file.

    Raises
    ------
    ValueError
        Naming the file and what is wrong with it.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    size = path.stat().st_size
    if size == 0:
        raise ValueError(f"{path}: the file is empty")
    with open(path, "rb") as file:
        head = file.read(8)
        file.seek(max(0, size - 1024))
        tail = file.read()
    if head.startswith(b"\x89PNG") and not tail.endswith(_PNG_END):
        raise ValueError(f"{path}: truncated PNG (no IEND chunk at its end); copy it again")
    if head.startswith(b"\xff\xd8") and b"\xff\xd9" not in tail:
        raise ValueError(f"{path}: truncated JPEG (no end-of-image marker); copy it again")
    if head[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
        _check_tiff(path, size)


def _check_tiff(path: Path, size: int) -> None:
    import tifffile

    try:
        with tifffile.TiffFile(path) as tiff:
            ends = [offset + count for page in tiff.pages
                    for offset, count in zip(page.dataoffsets, page.databytecounts)]
    except Exception as error:      # tifffile raises several types for a damaged header
        raise ValueError(f"{path}: not a readable TIFF ({error})") from None
    if ends and max(ends) > size:
        raise ValueError(f"{path}: truncated TIFF ({max(ends) - size} bytes of image data "
                         "missing); copy it again")


def imread(path, flags=None, what: str = "image") -> np.ndarray:
    """``cv2.imread`` of a file checked by :func:`check_complete` (``flags`` default:
    ``IMREAD_UNCHANGED``); BGR(A) order as OpenCV gives it.

    Raises
    ------
    ValueError
        A missing, empty, truncated or undecodable file (named).
    """
    import cv2

    check_complete(path)
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED if flags is None else flags)
    if image is None:
        raise ValueError(f"{path}: not a readable {what}")
    return image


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
    mask = imread(path, cv2.IMREAD_GRAYSCALE, "mask image")
    if mask.shape != tuple(shape):
        raise ValueError(f"{path}: the mask is {mask.shape[1]}x{mask.shape[0]}, {against} "
                         f"{shape[1]}x{shape[0]}")
    return mask > 0
