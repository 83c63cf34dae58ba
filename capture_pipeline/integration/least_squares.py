"""Least-squares integration restricted to an arbitrary mask (sparse normal equations).

Each pair of 4-neighbours inside the mask contributes one equation ``z_j - z_i = g`` (the mean of
the two pixels' gradients along their edge); the sparse normal equations (a graph Laplacian) are
solved by conjugate gradients preconditioned with smoothed-aggregation algebraic multigrid
(PyAMG; Vanek, Mandel and Brezina 1996), one pixel per connected component pinned to zero.

References
----------
Vanek, P., Mandel, J. and Brezina, M. (1996). Algebraic multigrid by smoothed aggregation for
second and fourth order elliptic problems. Computing, 56, 179-196. doi:10.1007/BF02238511
Queau, Y., Durou, J.-D. and Aujol, J.-F. (2018). Normal Integration: A Survey. JMIV, 60,
576-593, section 3.3. doi:10.1007/s10851-017-0773-x
"""

from __future__ import annotations

import numpy as np

__all__ = ["difference_operator", "integrate_least_squares"]


def difference_operator(mask: np.ndarray):
    """(D sparse (edges x pixels), edge index pairs for x and y) over the mask's 4-neighbours."""
    from scipy import sparse

    h, w = mask.shape
    index = -np.ones(mask.shape, dtype=np.int64)
    index[mask] = np.arange(int(mask.sum()))
    rows, cols, vals, rhs_sources = [], [], [], []
    edge = 0
    for axis, (di, dj) in enumerate(((0, 1), (1, 0))):
        a = mask[: h - di, : w - dj] & mask[di:, dj:]
        i, j = np.nonzero(a)
        start, end = index[i, j], index[i + di, j + dj]
        n = len(i)
        rows += [np.arange(edge, edge + n)] * 2
        cols += [start, end]
        vals += [-np.ones(n), np.ones(n)]
        rhs_sources.append((axis, i, j, di, dj))
        edge += n
    matrix = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                       np.concatenate(cols))),
                               shape=(edge, int(mask.sum())))
    return matrix, rhs_sources


def integrate_least_squares(gradients: np.ndarray, mask: np.ndarray | None = None,
                            tolerance: float = 1e-8) -> np.ndarray:
    """(H, W) surface over ``mask`` (NaN outside) of (H, W, 2) gradients, mean zero per
    connected component."""
    from scipy import ndimage, sparse

    g = np.asarray(gradients, dtype=np.float64)
    mask = np.ones(g.shape[:2], bool) if mask is None else np.asarray(mask, bool)
    if not mask.any():
        raise ValueError("the mask is empty")
    matrix, sources = difference_operator(mask)
    rhs = []
    for axis, i, j, di, dj in sources:
        component = 0 if axis == 0 else 1
        rhs.append(0.5 * (g[i, j, component] + g[i + di, j + dj, component]))
    b = np.concatenate(rhs)
    normal = (matrix.T @ matrix).tocsr()
    labels, count = ndimage.label(mask)
    flat_labels = labels[mask]
    # Pin one pixel per component (regularise the Laplacian's null space).
    firsts = [int(np.argmax(flat_labels == k)) for k in range(1, count + 1)]
    normal = normal + sparse.csr_matrix((np.full(len(firsts), 1.0), (firsts, firsts)),
                                        shape=normal.shape)
    import pyamg

    # Smoothed-aggregation algebraic multigrid as the conjugate-gradient preconditioner: a
    # graph Laplacian of millions of pixels converges in tens of iterations.
    solver = pyamg.smoothed_aggregation_solver(normal.astype(np.float64), symmetry="symmetric")
    z = solver.solve(matrix.T @ b, tol=tolerance, accel="cg", maxiter=500)
    for k in range(1, count + 1):
        z[flat_labels == k] -= z[flat_labels == k].mean()
    out = np.full(mask.shape, np.nan)
    out[mask] = z
    return out
