"""Integrating a normal map larger than memory: a coarse solve of the whole, then the fine
residual window by window (a two-level scheme after Kazhdan and Hoppe's streaming multigrid).

A 40-tile mosaic's normals are 2 gigapixels: its least-squares integration
(:mod:`.least_squares`) would need about 200 GB. Here no more than one window is ever held:

1. **Coarse.** The normals reduced by box averaging, by the smallest integer factor f that
   leaves at most :data:`COARSE_PIXELS`, are integrated in memory by least squares over the
   reduced mask (coverage above a half): heights z_c in mm, with every low frequency of the
   whole painting.
2. **Fine, window by window.** Each block of B x B pixels is read with a margin of M = 4 f
   on every side. Its height is z_c (bicubic) plus a residual r solving the least-squares
   normal equations of :mod:`.least_squares` (the 5-point Laplacian, each edge's gradient the
   mean of its two pixels'),

       L r = div g - L z_c,   r = 0 on the window's border,

   solved exactly on the window by a type-I sine transform. Outside the mask an edge takes
   z_c's own difference, so r is 0 there. Only the inner block is kept: the border
   condition's error is z_c's interpolation error, at a scale of f pixels, and decays into
   the window as exp(-pi d / f), e^-12 at the margin. Where the window leaves the map it is
   mirrored (each gradient's normal component negated): a free border, as least squares has.
3. **Resume and output.** Each finished block is kept in the cache folder (a TIFF, with the
   run's parameters), and the blocks are joined by libvips into a tiled pyramidal float
   TIFF, NaN outside the mask.

References
----------
Kazhdan, M. and Hoppe, H. (2008). Streaming multigrid for gradient-domain operations on large
images. ACM Transactions on Graphics, 27(3), 21. doi:10.1145/1360612.1360620
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import numpy as np

__all__ = ["BLOCK_PX", "COARSE_PIXELS", "coarse_factor", "integrate_streaming",
           "residual_poisson_dirichlet"]

COARSE_PIXELS = 2_000_000
"""Most pixels of the coarse level (its least squares takes about 20 s and 1.5 GB)."""

BLOCK_PX = 2048
"""Side of the blocks the fine level solves one at a time (with margins, about 12 float64
maps of 2.6 MP: 0.3 GB)."""


def coarse_factor(height: int, width: int, coarse_pixels: int = COARSE_PIXELS) -> int:
    """The smallest integer reduction that leaves at most ``coarse_pixels``."""
    return max(1, math.ceil(math.sqrt(height * width / coarse_pixels)))


def _edge_differences(gradients, inside, fallback):
    """((H, W-1) along columns, (H-1, W) along rows) edge differences: the mean of the two
    pixels' gradients where both are ``inside``, else ``fallback``'s own difference."""
    along_x = 0.5 * (gradients[:, 1:, 0] + gradients[:, :-1, 0])
    along_y = 0.5 * (gradients[1:, :, 1] + gradients[:-1, :, 1])
    both_x, both_y = inside[:, 1:] & inside[:, :-1], inside[1:] & inside[:-1]
    return (np.where(both_x, along_x, np.diff(fallback, axis=1)),
            np.where(both_y, along_y, np.diff(fallback, axis=0)))


def residual_poisson_dirichlet(gradients, inside, base) -> np.ndarray:
    """(H, W) heights ``base + r`` with r the least-squares residual of the module docstring,
    0 on the window's outer ring.

    Parameters
    ----------
    gradients : (H, W, 2) float
        dz/dcol and dz/drow per pixel (:mod:`.gradients`), in height units per pixel.
    inside : (H, W) bool
        Where the gradients hold; elsewhere the edges take ``base``'s differences.
    base : (H, W) float
        The coarse heights on the window.
    """
    from scipy.fft import dstn, idstn

    dx, dy = _edge_differences(gradients, inside, base)
    divergence = np.zeros(base.shape)
    divergence[:, :-1] += dx
    divergence[:, 1:] -= dx
    divergence[:-1] += dy
    divergence[1:] -= dy
    laplacian = np.zeros(base.shape)               # L base, with the same edges
    ex, ey = np.diff(base, axis=1), np.diff(base, axis=0)
    laplacian[:, :-1] += ex
    laplacian[:, 1:] -= ex
    laplacian[:-1] += ey
    laplacian[1:] -= ey
    # L r = -(sum of edge differences leaving each pixel); the ring is fixed at 0
    source = (laplacian - divergence)[1:-1, 1:-1]
    rows, cols = source.shape
    k = np.arange(1, rows + 1)[:, None]
    m = np.arange(1, cols + 1)[None, :]
    eigen = (2 * np.cos(np.pi * k / (rows + 1)) - 2) + (2 * np.cos(np.pi * m / (cols + 1)) - 2)
    residual = np.zeros(base.shape)
    residual[1:-1, 1:-1] = idstn(dstn(-source, type=1, norm="ortho") / eigen, type=1,
                                 norm="ortho")
    return base + residual


def _mirrored(array, pads, odd_axis=None):
    """``array`` padded by ``pads`` ((top, bottom), (left, right)) as a mirror (the edge
    pixel repeated: a free border); ``odd_axis`` 0 or 1 negates the padding along it."""
    if not any(sum(p) for p in pads):
        return array
    extra = ((0, 0),) * (array.ndim - 2)
    padded = np.pad(array, tuple(pads) + extra, mode="symmetric")
    if odd_axis is not None:
        (top, bottom), (left, right) = pads
        if odd_axis == 0:
            padded[:top] *= -1
            padded[padded.shape[0] - bottom:] *= -1
        else:
            padded[:, :left] *= -1
            padded[:, padded.shape[1] - right:] *= -1
    return padded


def _coarse_heights(normals_image, mask_image, factor: int, pitch_mm: float) -> np.ndarray:
    """(h, w) coarse heights in mm, filled outside the reduced mask with the nearest inside."""
    from scipy import ndimage

    from capture_pipeline.integration import integrate_normals

    normals = normals_image.shrink(factor, factor).numpy().astype(np.float64)
    covered = mask_image.shrink(factor, factor).numpy().astype(np.float64) / 255.0
    if covered.ndim == 3:
        covered = covered[..., 0]
    inside = covered > 0.5
    with np.errstate(invalid="ignore", divide="ignore"):
        normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    inside &= np.isfinite(normals).all(axis=2)
    if not inside.any():
        raise ValueError("the mask is empty at the coarse level: nothing to integrate")
    heights = integrate_normals(np.where(inside[..., None], normals, np.nan), inside, "lsq",
                                pixel_size=pitch_mm * factor)
    # (least squares leaves NaN where it could not solve, e.g. grazing normals)
    nearest = ndimage.distance_transform_edt(~np.isfinite(heights), return_distances=False,
                                             return_indices=True)
    return heights[tuple(nearest)]


def _window(normals_image, mask_image, coarse, factor, top, left, rows, cols, margin,
            pitch_mm):
    """Heights (mm) of the block at (top, left) of rows x cols pixels, from a window with
    ``margin`` on every side (mirrored beyond the map)."""
    from scipy import ndimage

    from capture_pipeline.integration.gradients import orthographic_gradients

    h, w = normals_image.height, normals_image.width
    y0, y1 = max(top - margin, 0), min(top + rows + margin, h)
    x0, x1 = max(left - margin, 0), min(left + cols + margin, w)
    pads = ((y0 - (top - margin), (top + rows + margin) - y1),
            (x0 - (left - margin), (left + cols + margin) - x1))
    normals = normals_image.crop(x0, y0, x1 - x0, y1 - y0).numpy().astype(np.float64)
    mask = mask_image.crop(x0, y0, x1 - x0, y1 - y0).numpy()
    inside = (mask[..., 0] if mask.ndim == 3 else mask) > 127
    gradients, valid = orthographic_gradients(normals, pitch_mm)
    inside &= valid
    yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float64)
    base = ndimage.map_coordinates(coarse, [(yy + 0.5) / factor - 0.5,
                                            (xx + 0.5) / factor - 0.5], order=3,
                                   mode="nearest")
    heights = residual_poisson_dirichlet(
        np.stack([_mirrored(gradients[..., 0], pads, odd_axis=1),
                  _mirrored(gradients[..., 1], pads, odd_axis=0)], axis=2),
        _mirrored(inside, pads), _mirrored(base, pads))
    block = heights[margin:margin + rows, margin:margin + cols]
    kept = _mirrored(inside, pads)[margin:margin + rows, margin:margin + cols]
    return np.where(kept, block, np.nan).astype(np.float32)


def integrate_streaming(normal_path, mask_path, out_path, pitch_mm: float, cache_dir,
                        block_px: int = BLOCK_PX, coarse_pixels: int = COARSE_PIXELS,
                        progress=None, stop_after: int | None = None,
                        inputs_key: str | None = None) -> dict:
    """Integrate a tiled normal TIFF (float, 3 bands, camera frame) over its mask TIFF (255
    inside) into ``out_path``, a tiled pyramidal float TIFF of heights in mm (NaN outside).

    Parameters
    ----------
    pitch_mm : float
        The pixel pitch on the painting.
    cache_dir : path
        Where finished blocks are kept (a rerun with the same inputs and parameters resumes
        from them; other ones are discarded).
    block_px, coarse_pixels : int
        The fine blocks' side and the coarse level's largest size.
    progress : callable, optional
        ``progress(done, total, what)``.
    stop_after : int, optional
        Stop (``KeyboardInterrupt``) after solving this many blocks: how tests interrupt it.
    inputs_key : str, optional
        What identifies the normals and mask (by default their paths and modification times;
        a caller that rewrites the same maps gives a digest of what they are made from, so
        that the finished blocks still count).

    Returns
    -------
    dict : the coarse factor, the margin, the blocks (solved and resumed) and the heights'
    mean over the mask (mm), for the report.
    """
    import pyvips

    from lightsim.atomic import atomic_path, write_text_atomic

    normals_image = pyvips.Image.new_from_file(str(normal_path))
    mask_image = pyvips.Image.new_from_file(str(mask_path))
    h, w = normals_image.height, normals_image.width
    if (mask_image.height, mask_image.width) != (h, w):
        raise ValueError(f"{mask_path}: {mask_image.width} x {mask_image.height} px, the "
                         f"normals {normal_path} are {w} x {h}")
    factor = coarse_factor(h, w, coarse_pixels)
    margin = max(32, 4 * factor)
    cache = Path(cache_dir)
    if inputs_key is None:
        inputs_key = json.dumps([[str(p), Path(p).stat().st_mtime_ns]
                                 for p in (normal_path, mask_path)])
    key = hashlib.sha256(json.dumps({"inputs": inputs_key, "pitch_mm": pitch_mm,
                                     "block": block_px, "factor": factor, "size": [w, h]},
                                    sort_keys=True).encode()).hexdigest()[:16]
    recorded = cache / "parameters.json"
    if recorded.is_file() and json.loads(recorded.read_text()).get("key") != key:
        shutil.rmtree(cache)
    cache.mkdir(parents=True, exist_ok=True)
    write_text_atomic(recorded, json.dumps({"key": key}) + "\n")
    coarse_file = cache / "coarse.npy"
    if coarse_file.is_file():
        coarse = np.load(coarse_file)
    else:
        coarse = _coarse_heights(normals_image, mask_image, factor, pitch_mm)
        with atomic_path(coarse_file, suffix=".npy") as tmp:
            np.save(tmp, coarse)
    tops, lefts = range(0, h, block_px), range(0, w, block_px)
    total, counts, sums = len(tops) * len(lefts), {"solved": 0, "resumed": 0}, [0.0, 0]
    blocks = []
    for top in tops:
        for left in lefts:
            path = cache / f"block_{top:07d}_{left:07d}.tif"
            rows, cols = min(block_px, h - top), min(block_px, w - left)
            if path.is_file():
                counts["resumed"] += 1
                block = pyvips.Image.new_from_file(str(path)).numpy()
            else:
                block = _window(normals_image, mask_image, coarse, factor, top, left, rows,
                                cols, margin, pitch_mm)
                with atomic_path(path, suffix=".tif") as tmp:
                    pyvips.Image.new_from_array(block).tiffsave(str(tmp), tile=True,
                                                                compression="deflate")
                counts["solved"] += 1
            finite = block[np.isfinite(block)]
            sums[0] += float(finite.sum(dtype=np.float64))
            sums[1] += finite.size
            blocks.append(path)
            if progress:
                progress(len(blocks), total, "blocks integrated")
            if stop_after is not None and counts["solved"] >= stop_after:
                raise KeyboardInterrupt(f"stopped after {counts['solved']} blocks")
    # arrayjoin lays the blocks on a grid of the largest one's cells: the last row and
    # column are narrower, hence the crop
    joined = pyvips.Image.arrayjoin([pyvips.Image.new_from_file(str(p)) for p in blocks],
                                    across=len(lefts)).crop(0, 0, w, h)
    with atomic_path(Path(out_path), suffix=".tif") as tmp:
        joined.cast("float").tiffsave(str(tmp), tile=True, pyramid=True,
                                      compression="deflate", bigtiff=True)
    return {"method": "two-level: coarse least squares, fine residual by sine transform "
                      "(after Kazhdan and Hoppe 2008)",
            "coarse_factor": factor, "coarse_size": list(coarse.shape[::-1]),
            "block_px": block_px, "margin_px": margin, "blocks": total,
            "blocks_resumed": counts["resumed"], "units": "mm",
            "mean_mm": sums[0] / max(sums[1], 1)}
