"""The similarity that best maps picked point pairs onto each other (Umeyama 1991).

A rough start for ICP: three or more points picked on the painting mesh and the same points on
the frame's photogrammetry (corners of the picture, a nail hole), solved in closed form by the
SVD of their cross-covariance, with the reflection the SVD may return ruled out.

References
----------
Umeyama, S. (1991). Least-squares estimation of transformation parameters between two point
patterns. IEEE Transactions on Pattern Analysis and Machine Intelligence, 13(4), 376-380.
doi:10.1109/34.88573
"""

from __future__ import annotations

import numpy as np

__all__ = ["similarity_from_pairs"]


def similarity_from_pairs(source: np.ndarray, target: np.ndarray, with_scale: bool = True,
                          weights: np.ndarray | None = None) -> np.ndarray:
    """(4, 4) similarity taking (K, 3) ``source`` points onto (K, 3) ``target`` points (mm),
    least squares, each pair weighted by ``weights`` (K,) if given; ``with_scale=False``
    keeps the scale 1."""
    source = np.asarray(source, np.float64)
    target = np.asarray(target, np.float64)
    if source.shape != target.shape or source.ndim != 2 or source.shape[1] != 3:
        raise ValueError(f"point pairs: {source.shape} against {target.shape}; give the same "
                         "number of (x, y, z) points on both")
    if len(source) < 3:
        raise ValueError(f"{len(source)} point pairs: at least 3 fix a rigid transform")
    w = np.full(len(source), 1.0 / len(source)) if weights is None else \
        np.asarray(weights, np.float64) / np.sum(weights)
    mean_s, mean_t = w @ source, w @ target
    centred_s, centred_t = source - mean_s, target - mean_t
    covariance = (centred_t * w[:, None]).T @ centred_s
    u, singular, vt = np.linalg.svd(covariance)
    if singular[1] < 1e-9 * max(singular[0], 1e-300):
        raise ValueError("the picked points are collinear: pick three not on one line")
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(u) * np.linalg.det(vt))])
    rotation = u @ flip @ vt
    variance = w @ np.sum(centred_s ** 2, axis=1)
    scale = float(np.trace(np.diag(singular) @ flip) / variance) if with_scale else 1.0
    matrix = np.eye(4)
    matrix[:3, :3] = scale * rotation
    matrix[:3, 3] = mean_t - scale * rotation @ mean_s
    return matrix
