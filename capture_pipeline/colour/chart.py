"""Sampling a ColorChecker Classic (6 x 4 patches) from the chart's four outer corners.

Corners are given clockwise from the top-left of the chart as it appears in the image (the
dark-skin patch at the top-left), in pixels of the image being sampled. Patch centres follow a
bilinear map of the corners; each patch is the trimmed mean (middle 50 % per channel) of the
central half of its cell, and flagged when any of its pixels is saturated.
"""

from __future__ import annotations

import numpy as np

__all__ = ["parse_corners", "sample_chart"]

COLUMNS, ROWS = 6, 4


def parse_corners(text: str) -> np.ndarray:
    """``"x1,y1,x2,y2,x3,y3,x4,y4"`` to a (4, 2) array (TL, TR, BR, BL)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--chart-corners {text!r} must be 8 comma-separated numbers") from None
    if len(values) != 8:
        raise ValueError(f"--chart-corners needs 8 numbers (4 corners), got {len(values)}")
    corners = np.array(values).reshape(4, 2)
    if not np.isfinite(corners).all():
        raise ValueError(f"--chart-corners {text!r}: every coordinate must be finite")
    edges = np.roll(corners, -1, axis=0) - corners
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(
        edges, -1, axis=0)[:, 0]
    if not (np.all(turns > 0) or np.all(turns < 0)):
        raise ValueError(f"--chart-corners {text!r}: the four corners must go round the chart "
                         "(top-left, top-right, bottom-right, bottom-left) and enclose it; "
                         "these cross or fold")
    return corners


def _point(corners, u, v):
    top = corners[0] + (corners[1] - corners[0]) * u
    bottom = corners[3] + (corners[2] - corners[3]) * u
    return top + (bottom - top) * v


def sample_chart(image: np.ndarray, corners: np.ndarray, saturated: np.ndarray | None = None):
    """((24, 3) patch values in ColorChecker order, (24,) bool saturated flags)."""
    corners = np.asarray(corners, dtype=np.float64)
    h, w = image.shape[:2]
    if np.any(corners < -0.5) or np.any(corners[:, 0] > w) or np.any(corners[:, 1] > h):
        raise ValueError(f"chart corners {corners.tolist()} fall outside the {w}x{h} image")
    values, flags = [], []
    for row in range(ROWS):
        for column in range(COLUMNS):
            u0, u1 = (column + 0.25) / COLUMNS, (column + 0.75) / COLUMNS
            v0, v1 = (row + 0.25) / ROWS, (row + 0.75) / ROWS
            box = np.array([_point(corners, u, v) for u in (u0, u1) for v in (v0, v1)])
            x0, y0 = np.floor(box.min(axis=0)).astype(int)
            x1, y1 = np.ceil(box.max(axis=0)).astype(int)
            cell = image[max(y0, 0):y1, max(x0, 0):x1].reshape(-1, image.shape[2])
            if cell.size == 0:
                raise ValueError("a patch has no pixels: are the corners in this image?")
            low, high = np.percentile(cell, [25, 75], axis=0)
            trimmed = np.where((cell >= low) & (cell <= high), cell, np.nan)
            values.append(np.nanmean(trimmed, axis=0))
            flags.append(bool(saturated[max(y0, 0):y1, max(x0, 0):x1].any())
                         if saturated is not None else False)
    return np.array(values), np.array(flags)
