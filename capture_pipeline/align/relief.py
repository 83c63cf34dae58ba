"""In-plane start for ICP: the painting's relief registered against the scan's by phase
correlation (Kuglin and Hines 1975) over a search of in-plane turns.

Point-to-plane ICP on a painting is well posed out of the plane (the surface fixes its height
and tilt in a few iterations) but crawls in it: a panel's warp is nearly a quadric, and a
quadric moved sideways is the same quadric tilted, so only the relief (brush strokes a few mm
across) says where the painting lies in its plane, and from further than a stroke's breadth
the nearest-point pairs cannot see it (a 500 x 375 mm panel 20 mm off: 300 iterations to
converge, measured). Here both surfaces are rasterised as height maps over the painting's
plane (its z axis is its normal, as in a painting asset), high-passed (a Gaussian of
``sigma_mm`` removed, so warp and tilt vanish and the relief remains), and correlated in phase
for each turn of a grid of in-plane rotations; from the best turn, the shifts of blocks of the
relief (phase correlation again) fix the rigid motion by least squares. The result corrects
the pose to a fraction of a millimetre, from where ICP converges in tens of iterations.

References
----------
Kuglin, C. D. and Hines, D. C. (1975). The phase correlation image alignment method.
Proceedings of the IEEE International Conference on Cybernetics and Society, 163-165.
"""

from __future__ import annotations

import numpy as np

__all__ = ["height_map", "register_relief"]


def height_map(points: np.ndarray, origin, pitch_mm: float, shape) -> np.ndarray:
    """(H, W) z of (N, 3) ``points`` on cells of ``pitch_mm`` whose centres lie at ``origin``
    + (index + 1/2) pitch (rows along y), each point splatted onto its four nearest centres
    with bilinear weights and the weights normalised (so a cell's value stands at its centre
    whatever the points' grid, where a plain mean per cell would stand at the mean of its
    points); NaN where no point reaches."""
    h, w = shape
    u = (points[:, 0] - origin[0]) / pitch_mm - 0.5
    v = (points[:, 1] - origin[1]) / pitch_mm - 0.5
    col, row = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - col, v - row
    sums = np.zeros(h * w)
    weights = np.zeros(h * w)
    for dr, dc, weight in ((0, 0, (1 - fu) * (1 - fv)), (0, 1, fu * (1 - fv)),
                           (1, 0, (1 - fu) * fv), (1, 1, fu * fv)):
        r, c = row + dr, col + dc
        inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        cell = r[inside] * w + c[inside]
        sums += np.bincount(cell, weights=weight[inside] * points[inside, 2], minlength=h * w)
        weights += np.bincount(cell, weights=weight[inside], minlength=h * w)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(weights > 1e-6, sums / weights, np.nan).reshape(h, w)


def _relief(height: np.ndarray, sigma_px: float) -> np.ndarray:
    """High-passed and robustly clipped relief; 0 where undefined."""
    import cv2

    valid = np.isfinite(height).astype(np.float32)
    filled = np.nan_to_num(height).astype(np.float32)
    smooth = cv2.GaussianBlur(filled, (0, 0), sigma_px) / np.maximum(
        cv2.GaussianBlur(valid, (0, 0), sigma_px), 1e-6)
    relief = np.where(valid > 0, filled - smooth, 0.0)
    spread = 1.4826 * np.median(np.abs(relief[valid > 0])) + 1e-12
    return np.clip(relief, -4 * spread, 4 * spread).astype(np.float32)   # a frame's lip


def _correlate(moving: np.ndarray, fixed: np.ndarray) -> tuple[np.ndarray, float]:
    import cv2

    window = cv2.createHanningWindow(moving.shape[::-1], cv2.CV_32F)
    shift, response = cv2.phaseCorrelate(moving, fixed, window)
    return np.array(shift), float(response)


def _turned(image: np.ndarray, turn_deg: float, centre: np.ndarray):
    import cv2

    c, s = np.cos(np.radians(turn_deg)), np.sin(np.radians(turn_deg))
    rotation = np.array([[c, -s], [s, c]])
    forward = np.hstack([rotation, (centre - rotation @ centre)[:, None]])
    return cv2.warpAffine(image, forward, image.shape[::-1], flags=cv2.INTER_LINEAR), forward


def register_relief(source: np.ndarray, target: np.ndarray, pitch_mm: float | None = None,
                    sigma_mm: float = 5.0, max_turn_deg: float = 8.0,
                    turn_step_deg: float = 0.5, blocks: int = 4) -> tuple[np.ndarray, float]:
    """The in-plane rigid motion that moves ``source``'s relief onto ``target``'s.

    The turn is searched on a grid (``turn_step_deg``) for the strongest phase correlation of
    the whole relief; then the relief is cut into ``blocks`` x ``blocks`` blocks, each block's
    shift found by phase correlation, and the rigid motion fitted to the blocks' shifts
    (weighted by their correlation peaks), which fixes the turn to a few hundredths of a
    degree where the whole-image peak, flat over a degree, cannot.

    Parameters
    ----------
    source, target : (N, 3), (M, 3)
        Points in the painting's frame (mm; z along its normal), the target already brought
        there by the current pose.
    pitch_mm : float, optional
        Raster cell; by default 1 mm, or the painting's longer side / 2048 if larger.

    Returns
    -------
    (4, 4) matrix acting on the source's coordinates, and the whole-image phase correlation's
    peak at the best turn (near 1 for a clear match, near 0 for none).
    """
    import cv2

    low, high = source[:, :2].min(axis=0), source[:, :2].max(axis=0)
    pitch = pitch_mm or max(1.0, float(np.max(high - low)) / 2048)
    shape = tuple(int(v) for v in np.ceil((high - low) / pitch)[::-1] + 1)
    sigma = sigma_mm / pitch
    moving = _relief(height_map(source, low, pitch, shape), sigma)
    fixed = _relief(height_map(target, low, pitch, shape), sigma)
    centre = np.array([shape[1], shape[0]], np.float64) / 2
    turns = np.arange(-max_turn_deg, max_turn_deg + 1e-9, turn_step_deg)
    responses = [_correlate(_turned(moving, t, centre)[0], fixed)[1] for t in turns]
    turn = float(turns[int(np.argmax(responses))])
    turned, forward = _turned(moving, turn, centre)
    shift, response = _correlate(turned, fixed)
    forward[:, 2] += shift                         # the whole image's shift first, then blocks
    turned = cv2.warpAffine(moving, forward, moving.shape[::-1], flags=cv2.INTER_LINEAR)
    # the blocks' shifts: points (block centres, in the turned image) and where they go
    rows = np.linspace(0, shape[0], blocks + 1).astype(int)
    cols = np.linspace(0, shape[1], blocks + 1).astype(int)
    points, moved, weights = [], [], []
    for top, bottom in zip(rows[:-1], rows[1:]):
        for left, right in zip(cols[:-1], cols[1:]):
            block = (slice(top, bottom), slice(left, right))
            if np.count_nonzero(fixed[block]) < 0.5 * fixed[block].size:
                continue
            shift, peak = _correlate(turned[block], fixed[block])
            middle = np.array([(left + right - 1) / 2, (top + bottom - 1) / 2])
            points.append(middle)
            moved.append(middle + shift)
            weights.append(peak)
    weights = np.array(weights)
    good = weights > 0.3 * max(weights.max(initial=0.0), 1e-12)
    if good.sum() >= 3:
        from capture_pipeline.align.pairs import similarity_from_pairs

        def flat(xy):
            return np.column_stack([xy, np.zeros(len(xy))])

        rigid = similarity_from_pairs(flat(np.array(points)[good]), flat(np.array(moved)[good]),
                                      with_scale=False, weights=weights[good])
        refine = rigid[:2, [0, 1, 3]]
    else:       # too few blocks match: the whole image's shift alone
        refine = np.hstack([np.eye(2), np.zeros((2, 1))])
    in_cells = np.vstack([refine, [0, 0, 1]]) @ np.vstack([forward, [0, 0, 1]])
    # cells to mm: x_mm = low + (cell + 0.5) pitch (pixel indices are cell centres)
    to_mm = np.array([[pitch, 0, low[0] + 0.5 * pitch], [0, pitch, low[1] + 0.5 * pitch],
                      [0, 0, 1]])
    planar = to_mm @ in_cells @ np.linalg.inv(to_mm)
    motion = np.eye(4)
    motion[:2, :2] = planar[:2, :2]
    motion[:2, 3] = planar[:2, 2]
    return motion, response
