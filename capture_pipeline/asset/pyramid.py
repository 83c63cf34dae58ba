"""Texture pyramids: PNG mip levels for renderers, tiled pyramidal TIFF for gigapixel maps.

A 100-megapixel albedo is too large for a GPU texture (16384 px is the usual limit) and wasteful
for a view from across the room. Two forms are written:

* mip levels ``NAME_mip1.png``, ``NAME_mip2.png``... halving (area average; in linear light
  for sRGB-encoded colour) down to ``MIP_MIN_SIZE``; a renderer picks the level its viewing
  distance needs;
* for maps larger than ``MAX_TEXTURE_SIZE`` (or on request), a tiled (256 x 256), deflate-
  compressed, BigTIFF pyramid through libvips (Martinez and Cupitt 2005), which image servers and
  viewers stream tile by tile without reading the whole map (its levels are libvips's, which
  average the code values, as image servers' do).

References
----------
Williams, L. (1983). Pyramidal parametrics. SIGGRAPH 83, 1-11. doi:10.1145/964967.801126
Martinez, K. and Cupitt, J. (2005). VIPS - a highly tuned image processing software
architecture. IEEE ICIP 2005, vol. 2, 574-577. doi:10.1109/ICIP.2005.1530120
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from capture_pipeline.imageio import write_png

__all__ = ["MAX_TEXTURE_SIZE", "MIP_MIN_SIZE", "TIFF_TILE", "fit_texture", "mip_levels",
           "write_mip_pngs", "write_pyramidal_tiff"]

MIP_MIN_SIZE = 256
"""The smallest mip level's longer side, pixels."""

MAX_TEXTURE_SIZE = 16384
"""The longest texture side that GPUs and game engines accept (Vulkan/D3D12 limits)."""

TIFF_TILE = 256
"""Tile side of the pyramidal TIFF, pixels."""


def _linear(pixels: np.ndarray) -> np.ndarray:
    """Integer sRGB-encoded ``pixels`` as linear float32 in [0, 1]."""
    from lightsim.display import srgb_decode

    return srgb_decode(pixels.astype(np.float32) / np.iinfo(pixels.dtype).max).astype(
        np.float32)


def _encoded(values: np.ndarray, dtype) -> np.ndarray:
    """Linear ``values`` in [0, 1] as sRGB-encoded integers of ``dtype``."""
    from lightsim.display import srgb_encode

    return np.round(np.clip(srgb_encode(values), 0.0, 1.0) * np.iinfo(dtype).max).astype(dtype)


def mip_levels(pixels: np.ndarray, min_size: int = MIP_MIN_SIZE, srgb: bool = False):
    """Yield (level, image) for level 1, 2, ...: halved by area averaging until the longer side
    is at most ``min_size``. ``srgb``: (H, W, C) uint8 or uint16 ``pixels`` are sRGB-encoded
    colour, averaged in linear light (a pixel checkerboard of 0 and 255 halves to 188, not the
    128 that averaging the code values gives: a fine dark-light texture seen from afar keeps
    its brightness)."""
    import cv2

    level, image = 1, (_linear(pixels) if srgb else pixels)
    while max(image.shape[:2]) > min_size:
        h, w = image.shape[:2]
        image = cv2.resize(image, (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA)
        yield level, (_encoded(image, pixels.dtype) if srgb else image)
        level += 1


def fit_texture(pixels: np.ndarray, srgb: bool = False) -> np.ndarray:
    """The first mip level (the map itself included) whose longer side is at most
    ``MAX_TEXTURE_SIZE``."""
    if max(pixels.shape[:2]) <= MAX_TEXTURE_SIZE:
        return pixels
    return next(image for _, image in mip_levels(pixels, 0, srgb)
                if max(image.shape[:2]) <= MAX_TEXTURE_SIZE)


def write_mip_pngs(path: Path, pixels: np.ndarray, srgb: bool = False) -> list[str]:
    """Write ``path`` (level 0) and its mip levels beside it (averaged in linear light when
    ``srgb``); returns the levels' file names."""
    path = Path(path)
    write_png(path, pixels)
    names = []
    for level, image in mip_levels(pixels, srgb=srgb):
        name = f"{path.stem}_mip{level}.png"
        write_png(path.with_name(name), image)
        names.append(name)
    return names


def write_pyramidal_tiff(path, pixels: np.ndarray) -> Path:
    """Write (H, W[, C]) uint8 or uint16 ``pixels`` as a tiled pyramidal BigTIFF, atomically."""
    import pyvips

    from lightsim.atomic import atomic_path

    pixels = np.ascontiguousarray(pixels)
    if pixels.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"{path}: a texture pyramid takes uint8 or uint16, not {pixels.dtype}")
    image = pyvips.Image.new_from_array(pixels)
    bands = 1 if pixels.ndim == 2 else pixels.shape[2]
    wide = pixels.dtype == np.uint16
    image = image.copy(interpretation=("rgb16" if wide else "srgb") if bands >= 3
                       else ("grey16" if wide else "b-w"))
    path = Path(path)
    with atomic_path(path) as tmp:
        image.tiffsave(str(tmp), tile=True, tile_width=TIFF_TILE, tile_height=TIFF_TILE,
                       pyramid=True, compression="deflate", bigtiff=True)
    return path
