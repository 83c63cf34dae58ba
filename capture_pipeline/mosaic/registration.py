"""Registration of a painting's tiles: SIFT matches per overlapping pair, then one global
least-squares adjustment over the tile graph.

Each overlapping pair (by the stand's nominal offsets) is matched with SIFT keypoints (Lowe
2004) on the tiles' grey images, Lowe's ratio test, and a RANSAC fit (Fischler and Bolles 1981)
of a similarity (a fronto-parallel stand: rotation, scale, shift) or a homography. The pairs
are then adjusted together: every tile's similarity ``x' = a x - b y + t_x, y' = b x + a y +
t_y`` (linear in ``(a, b, t_x, t_y)``) is solved at once so that every inlier correspondence
lands on the same mosaic point from both tiles, one tile anchored and the nominal offsets as a
weak prior, so errors do not accumulate along chains of tiles as they would by composing
pairwise transforms.

References
----------
Lowe, D. G. (2004). Distinctive image features from scale-invariant keypoints. International
Journal of Computer Vision, 60(2), 91-110. doi:10.1023/B:VISI.0000029664.99615.94
Fischler, M. A. and Bolles, R. C. (1981). Random sample consensus. Communications of the ACM,
24(6), 381-395. doi:10.1145/358669.358692
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MODELS", "PairMatch", "adjust_tiles", "match_pair", "register_tiles"]

RATIO = 0.75
"""Lowe's ratio test: keep a match whose best distance is below this fraction of the second."""

MAX_KEYPOINTS = 8000
"""SIFT keypoints kept per tile and pair (the strongest), in the nominal overlap: a textured
3 MP tile has hundreds of thousands, and brute-force matching them took 86 s a pair."""

WEAK_INLIERS = 40
"""A pair with fewer inliers is reported as weak; in the adjustment every inlier is one
equation, so a weak pair pulls the tiles less than a strong one."""

OVERLAP_MARGIN = 0.08
"""Margin around the nominal overlap where keypoints are sought, a fraction of the tile."""


@dataclass
class PairMatch:
    """Inlier correspondences of tiles i and j: ``points_i`` (n, 2) in i's pixels match
    ``points_j`` (n, 2) in j's; ``transform`` (3, 3) maps j's pixels into i's; ``rms`` the
    inliers' reprojection error in pixels; ``model`` "similarity" or "homography"."""

    i: int
    j: int
    points_i: np.ndarray
    points_j: np.ndarray
    transform: np.ndarray
    rms: float
    model: str


def _grey8(image: np.ndarray) -> np.ndarray:
    """uint8 grey of a linear image, its 0.5 ... 99.5 % range stretched, sRGB-like gamma."""
    grey = image.mean(axis=2) if image.ndim == 3 else image
    low, high = np.percentile(grey, [0.5, 99.5])
    scaled = np.clip((grey - low) / max(high - low, 1e-12), 0, 1) ** (1 / 2.2)
    return np.round(scaled * 255).astype(np.uint8)


def _similarity(points_i, points_j):
    import cv2

    matrix, inliers = cv2.estimateAffinePartial2D(points_j, points_i, method=cv2.RANSAC,
                                                  ransacReprojThreshold=2.0, maxIters=5000,
                                                  confidence=0.999)
    return None if matrix is None else np.vstack([matrix, [0.0, 0.0, 1.0]]), inliers


def _homography(points_i, points_j):
    import cv2

    matrix, inliers = cv2.findHomography(points_j, points_i, cv2.RANSAC, 2.0, maxIters=5000,
                                         confidence=0.999)
    return matrix, inliers


MODELS = {"similarity": _similarity, "homography": _homography}
"""Model name -> RANSAC fit ``(points_i, points_j) -> ((3, 3) j-to-i, inlier mask)``."""


def _apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    homogeneous = np.column_stack([points, np.ones(len(points))]) @ transform.T
    return homogeneous[:, :2] / homogeneous[:, 2:3]


def _overlap_masks(shape, offset):
    """uint8 masks of tile i's and tile j's parts that overlap when j lies at ``offset``."""
    h, w = shape
    margin = OVERLAP_MARGIN * max(h, w)
    dx, dy = offset
    masks = []
    for sx, sy in ((dx, dy), (-dx, -dy)):          # the other tile's place in this one's frame
        mask = np.zeros((h, w), np.uint8)
        left, top = int(max(0, sx - margin)), int(max(0, sy - margin))
        right, bottom = int(min(w, sx + w + margin)), int(min(h, sy + h + margin))
        mask[top:bottom, left:right] = 255
        masks.append(mask)
    return masks


def match_pair(tile_i: np.ndarray, tile_j: np.ndarray, i: int = 0, j: int = 1,
               model: str = "auto", minimum: int = 12, offset=None) -> PairMatch:
    """SIFT, ratio test and RANSAC between two tiles (H, W[, 3] linear images).

    ``offset`` (x, y), tile j's nominal place in tile i's pixels, restricts the keypoints to
    the overlap it implies (with a margin, :data:`OVERLAP_MARGIN`); at most
    :data:`MAX_KEYPOINTS` per tile are kept.

    ``model`` "similarity", "homography" or "auto": the homography only when its inliers'
    RMS is below two thirds of the similarity's (a tilted stand), since it has four more
    parameters to fit the noise with.

    Raises
    ------
    ValueError
        Fewer than ``minimum`` inlier matches (no overlap, or too little texture).
    """
    import cv2

    sift = cv2.SIFT_create(nfeatures=MAX_KEYPOINTS)
    masks = (None, None) if offset is None else _overlap_masks(tile_i.shape[:2], offset)
    key_i, desc_i = sift.detectAndCompute(_grey8(tile_i), masks[0])
    key_j, desc_j = sift.detectAndCompute(_grey8(tile_j), masks[1])
    if desc_i is None or desc_j is None:
        raise ValueError(f"tiles {i} and {j}: no SIFT keypoints (too little texture)")
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(desc_j, desc_i, k=2)
    good = [m for m, n in (p for p in pairs if len(p) == 2) if m.distance < RATIO * n.distance]
    if len(good) < minimum:
        raise ValueError(f"tiles {i} and {j}: {len(good)} matches pass the ratio test, "
                         f"fewer than {minimum}: do they overlap?")
    points_j = np.float64([key_j[m.queryIdx].pt for m in good])
    points_i = np.float64([key_i[m.trainIdx].pt for m in good])
    fits = {}
    for name in (MODELS if model == "auto" else [model]):
        transform, inliers = MODELS[name](points_i, points_j)
        if transform is None:
            continue
        keep = inliers.ravel().astype(bool)
        error = _apply(transform, points_j[keep]) - points_i[keep]
        fits[name] = (transform, keep, float(np.sqrt(np.mean(np.sum(error**2, axis=1)))))
    if not fits:
        raise ValueError(f"tiles {i} and {j}: RANSAC found no consistent transform")
    name = "similarity" if "similarity" in fits else "homography"
    if model == "auto" and "homography" in fits and \
            fits["homography"][2] < 2 / 3 * fits["similarity"][2]:
        name = "homography"
    transform, keep, rms = fits[name]
    if keep.sum() < minimum:
        raise ValueError(f"tiles {i} and {j}: {int(keep.sum())} RANSAC inliers, fewer than "
                         f"{minimum}")
    return PairMatch(i, j, points_i[keep], points_j[keep], transform, rms, name)


def adjust_tiles(count: int, matches: list[PairMatch], nominal_offsets: np.ndarray,
                 anchor: int = 0, prior_weight: float = 1e-3) -> np.ndarray:
    """(count, 3, 3) similarities from each tile's pixels to the mosaic's (the anchor tile's
    frame shifted by its nominal offset), adjusted over all matches at once.

    Unknowns per tile: ``(a, b, t_x, t_y)``. Each inlier pair gives two linear equations
    ``S_i(p) - S_j(q) = 0``; the anchor's parameters are fixed to ``(1, 0, offset)``, and
    every other tile is drawn weakly (``prior_weight`` per pixel of offset) to its nominal
    offset and to unit scale, so that a tile with few matches stays put. Solved as one sparse
    least-squares problem (scipy ``lsqr``)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import lsqr

    offsets = np.asarray(nominal_offsets, dtype=np.float64)
    rows, cols, values, rhs = [], [], [], []

    def equation(terms, value):
        row = len(rhs)
        for column, coefficient in terms:
            rows.append(row)
            cols.append(column)
            values.append(coefficient)
        rhs.append(value)

    def terms_of(tile, x, y, axis, sign):
        """The mosaic coordinate ``axis`` of (x, y) in ``tile``, as linear terms."""
        a, b, tx, ty = (4 * tile + k for k in range(4))
        if axis == 0:
            return [(a, sign * x), (b, -sign * y), (tx, sign)]
        return [(a, sign * y), (b, sign * x), (ty, sign)]

    for match in matches:
        for (x_i, y_i), (x_j, y_j) in zip(match.points_i, match.points_j):
            for axis in (0, 1):
                equation(terms_of(match.i, x_i, y_i, axis, 1.0)
                         + terms_of(match.j, x_j, y_j, axis, -1.0), 0.0)
    heavy = 1e6
    for tile in range(count):
        weight = heavy if tile == anchor else prior_weight
        for k, target in enumerate((1.0, 0.0, offsets[tile, 0], offsets[tile, 1])):
            equation([(4 * tile + k, weight)], weight * target)
    matrix = coo_matrix((values, (rows, cols)), shape=(len(rhs), 4 * count)).tocsr()
    solution = lsqr(matrix, np.asarray(rhs), atol=1e-14, btol=1e-14, iter_lim=20000)[0]
    transforms = np.zeros((count, 3, 3))
    for tile in range(count):
        a, b, tx, ty = solution[4 * tile:4 * tile + 4]
        transforms[tile] = [[a, -b, tx], [b, a, ty], [0.0, 0.0, 1.0]]
    return transforms


def register_tiles(tiles: list, nominal_offsets, overlap_px: float | None = None,
                   model: str = "similarity") -> dict:
    """Match every overlapping pair of ``tiles`` and adjust them together.

    Parameters
    ----------
    tiles : list of (H, W[, 3]) arrays
        The tiles' albedo (or all-lights) images.
    nominal_offsets : (n, 2)
        Each tile's top-left corner in the mosaic (pixels), as the stand placed it.
    overlap_px : float, optional
        Pairs whose nominal rectangles overlap by at least this many pixels in both
        directions are matched (default: a quarter of a tile).

    Returns
    -------
    dict : ``transforms`` (n, 3, 3) tile-to-mosaic similarities, ``pairs`` (per pair: tiles,
    inliers, RMS after adjustment in pixels, model), ``skipped`` (pairs that overlap but did not
    match, with why), ``rms_px`` over all inliers.

    Raises
    ------
    ValueError
        A tile that matches none of its neighbours (the graph is not connected).
    """
    offsets = np.asarray(nominal_offsets, dtype=np.float64)
    h, w = tiles[0].shape[:2]
    needed = overlap_px if overlap_px is not None else min(h, w) / 4
    matches, skipped = [], []
    for i in range(len(tiles)):
        for j in range(i + 1, len(tiles)):
            dx, dy = np.abs(offsets[j] - offsets[i])
            if w - dx >= needed and h - dy >= needed:
                try:
                    matches.append(match_pair(tiles[i], tiles[j], i, j, model,
                                              offset=offsets[j] - offsets[i]))
                except ValueError as error:      # e.g. a small diagonal overlap
                    skipped.append(str(error))
    unreached = _unconnected(len(tiles), [(m.i, m.j) for m in matches])
    if unreached:
        why = "; ".join(skipped) or (f"at their nominal offsets none overlaps another by "
                                     f"{needed:.0f} px")
        raise ValueError(f"tiles {unreached} match no neighbour ({why}): check the nominal "
                         "offsets and the overlap")
    transforms = adjust_tiles(len(tiles), matches, offsets)
    pairs, squares, count = [], 0.0, 0
    for match in matches:
        error = (_apply(transforms[match.i], match.points_i)
                 - _apply(transforms[match.j], match.points_j))
        rms = float(np.sqrt(np.mean(np.sum(error**2, axis=1))))
        squares += float(np.sum(error**2))
        count += len(error)
        pairs.append({"tiles": [match.i, match.j], "inliers": len(match.points_i),
                      "pairwise_rms_px": match.rms, "adjusted_rms_px": rms,
                      "model": match.model, "weak": len(match.points_i) < WEAK_INLIERS})
    return {"transforms": transforms, "pairs": pairs, "skipped": skipped,
            "rms_px": float(np.sqrt(squares / count))}


def _unconnected(count: int, edges) -> list:
    """Tiles not connected to tile 0 through the matched pairs."""
    reached, frontier = {0}, [0]
    while frontier:
        tile = frontier.pop()
        for i, j in edges:
            for a, b in ((i, j), (j, i)):
                if a == tile and b not in reached:
                    reached.add(b)
                    frontier.append(b)
    return sorted(set(range(count)) - reached)
