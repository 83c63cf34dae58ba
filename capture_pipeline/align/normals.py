"""Normals of a point cloud from the plane of each point's neighbours (Hoppe et al. 1992).

Photogrammetry often exports a dense point cloud rather than a mesh; point-to-plane ICP needs
a normal at each target point. Each normal is the eigenvector of the smallest eigenvalue of the
covariance of the point's ``k`` nearest neighbours. Its sign is left as it falls: the
point-to-plane cost and its Jacobian do not depend on it.

References
----------
Hoppe, H., DeRose, T., Duchamp, T., McDonald, J. and Stuetzle, W. (1992). Surface
reconstruction from unorganized points. SIGGRAPH 92, 71-78. doi:10.1145/133994.134011
"""

from __future__ import annotations

import numpy as np

__all__ = ["point_normals"]


def point_normals(points: np.ndarray, k: int = 12, chunk: int = 200000) -> np.ndarray:
    """(N, 3) unit normals of (N, 3) ``points`` from their ``k`` nearest neighbours."""
    from scipy.spatial import cKDTree

    points = np.asarray(points, np.float64)
    if len(points) <= k:
        raise ValueError(f"{len(points)} points: a normal needs more than {k} neighbours")
    tree = cKDTree(points)
    normals = np.empty_like(points)
    for start in range(0, len(points), chunk):
        _, index = tree.query(points[start:start + chunk], k=k, workers=-1)
        neighbours = points[index]
        centred = neighbours - neighbours.mean(axis=1, keepdims=True)
        covariance = np.einsum("nki,nkj->nij", centred, centred)
        _, vectors = np.linalg.eigh(covariance)
        normals[start:start + chunk] = vectors[:, :, 0]
    return normals
