"""Fusing integrated depth with a coarse depth prior: positions from one, detail from the other.

Photometric normals carry low-frequency errors (a tilt from the light model, a bowl from
un-modelled falloff) that integration turns into a warp of the whole painting; a coarse depth
from photogrammetry, a laser scan, or simply the painting's fitted plane does not. Nehab et al.
(2005) combine the two by least squares on positions and gradients; here the gradients are those
of the integrated depth ``z_n`` and the positions those of the prior ``z_p``:

    minimise  sum over 4-neighbour edges (dz - dz_n)^2  +  lambda * sum over pixels w (z - z_p)^2

whose normal equations are the screened Poisson equation ``(L + lambda W) z = L z_n + lambda W
z_p`` (L the graph Laplacian, W the prior's validity). Over a full rectangle with a complete
prior, L is diagonalised by the DCT-II and each cosine mode of eigenvalue mu is blended as
``(mu Z_n + lambda Z_p) / (mu + lambda)`` (Bhat et al. 2008): the prior wins below the crossover
wavelength, the normals above it. ``lambda = 4 sin^2(pi / wavelength)`` puts the crossover, the
wavelength at which both weigh one half, at ``crossover_px`` pixels. Over a mask, or with holes
in the prior, the same system is solved sparsely (conjugate gradients with algebraic multigrid).

References
----------
Nehab, D., Rusinkiewicz, S., Davis, J. and Ramamoorthi, R. (2005). Efficiently combining
positions and normals for precise 3D geometry. ACM TOG (SIGGRAPH), 24(3), 536-543.
doi:10.1145/1073204.1073226
Bhat, P., Curless, B., Cohen, M. and Zitnick, C. L. (2008). Fourier analysis of the 2D screened
Poisson equation for gradient domain problems. ECCV 2008, LNCS 5303, 114-128.
doi:10.1007/978-3-540-88688-4_9
"""

from __future__ import annotations

import numpy as np

__all__ = ["crossover_weight", "fit_plane", "fuse_with_prior", "PRIORS"]


def crossover_weight(crossover_px: float) -> float:
    """The screening weight lambda whose crossover wavelength is ``crossover_px`` pixels."""
    if not crossover_px > 2.0:
        raise ValueError(f"the crossover wavelength must exceed 2 pixels, got {crossover_px}")
    return float(4.0 * np.sin(np.pi / crossover_px) ** 2)


def fit_plane(depth: np.ndarray, mask: np.ndarray | None = None,
              chunk_rows: int = 1024) -> np.ndarray:
    """(H, W) least-squares plane ``a col + b row + c`` through ``depth`` over ``mask``.

    The normal equations are accumulated from per-row moments (counts and sums of col, col^2,
    z and col z over the valid pixels) by blocks of rows, so no design matrix is formed.
    """
    depth = np.asarray(depth)
    valid = np.isfinite(depth) if mask is None else (np.asarray(mask, bool) & np.isfinite(depth))
    h, w = depth.shape
    cols = np.arange(w, dtype=np.float64)
    normal, rhs = np.zeros((3, 3)), np.zeros(3)
    for start in range(0, h, chunk_rows):
        weight = valid[start:start + chunk_rows].astype(np.float64)
        z = np.where(weight > 0, depth[start:start + chunk_rows], 0.0)
        rows = np.arange(start, start + len(weight), dtype=np.float64)
        n, sx, sxx = weight.sum(axis=1), weight @ cols, weight @ (cols * cols)
        sz, sxz = z.sum(axis=1), z @ cols
        normal += [[sxx.sum(), (rows * sx).sum(), sx.sum()],
                   [(rows * sx).sum(), (rows * rows * n).sum(), (rows * n).sum()],
                   [sx.sum(), (rows * n).sum(), n.sum()]]
        rhs += [sxz.sum(), (rows * sz).sum(), sz.sum()]
    a, b, c = np.linalg.solve(normal, rhs)
    return np.add.outer(b * np.arange(h) + c, a * cols)


def _fuse_dct(depth, prior, weight, workers=-1, chunk_rows=512):
    """Blend the two DCT spectra mode by mode; peak memory about four float64 maps."""
    from scipy import fft

    h, w = depth.shape
    spectrum = fft.dctn(np.asarray(depth, np.float64), type=2, norm="ortho", workers=workers)
    spectrum_prior = fft.dctn(np.asarray(prior, np.float64), type=2, norm="ortho",
                              workers=workers)
    mu_x = 4.0 * np.sin(np.pi * np.arange(w) / (2 * w)) ** 2
    mu_y = 4.0 * np.sin(np.pi * np.arange(h) / (2 * h)) ** 2
    for start in range(0, h, chunk_rows):
        rows = slice(start, min(start + chunk_rows, h))
        mu = mu_y[rows, None] + mu_x[None, :]
        spectrum[rows] = (mu * spectrum[rows] + weight * spectrum_prior[rows]) / (mu + weight)
    del spectrum_prior
    return fft.idctn(spectrum, type=2, norm="ortho", workers=workers, overwrite_x=True)


def _fuse_sparse(depth, prior, mask, weight, tolerance=1e-10):
    import pyamg
    from scipy import sparse

    from capture_pipeline.integration.least_squares import difference_operator

    difference, _ = difference_operator(mask)
    laplacian = (difference.T @ difference).tocsr()
    known = np.isfinite(prior[mask]).astype(np.float64)
    screen = sparse.diags(weight * known)
    system = (laplacian + screen).tocsr()
    rhs = laplacian @ depth[mask] + weight * np.where(known > 0, prior[mask], 0.0)
    solver = pyamg.smoothed_aggregation_solver(system, symmetry="symmetric")
    z = solver.solve(rhs, x0=depth[mask].copy(), tol=tolerance, accel="cg", maxiter=500)
    out = np.full(mask.shape, np.nan)
    out[mask] = z
    return out


def fuse_with_prior(depth: np.ndarray, prior: np.ndarray, mask: np.ndarray | None = None,
                    crossover_px: float = 64.0) -> np.ndarray:
    """(H, W) depth with the prior's frequencies below ``crossover_px`` and the integrated
    depth's above; same units as the inputs (NaN outside the mask).

    Parameters
    ----------
    depth : (H, W) array
        Depth integrated from normals (finite on the mask).
    prior : (H, W) array
        Coarse depth, same units and frame; NaN where unknown (its weight is zero there).
    mask : (H, W) bool array, optional
        Where to solve; the whole rectangle by default.
    crossover_px : float
        Wavelength, in pixels, at which prior and normals weigh one half each.

    Raises
    ------
    ValueError
        Shapes differ, the prior is unknown everywhere on the mask, or a bad crossover.
    """
    depth, prior = np.asarray(depth), np.asarray(prior)
    if prior.shape != depth.shape:
        raise ValueError(f"the prior is {prior.shape[1]}x{prior.shape[0]}, the depth "
                         f"{depth.shape[1]}x{depth.shape[0]}")
    mask = np.isfinite(depth) if mask is None else (np.asarray(mask, bool) & np.isfinite(depth))
    if not np.isfinite(prior[mask]).any():
        raise ValueError("the prior has no finite value on the mask")
    weight = crossover_weight(crossover_px)
    if mask.all() and np.isfinite(prior).all():
        return _fuse_dct(depth, prior, weight)
    return _fuse_sparse(depth, prior, mask, weight)


PRIORS = {"plane": fit_plane}
"""Named priors computed from the integrated depth itself: name -> ``prior(depth, mask)``."""
