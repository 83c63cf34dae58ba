"""Gradient-domain (Poisson) blending of mosaic tiles by multi-splines (Szeliski et al. 2011).

Each mosaic pixel takes its value from one tile (the label: the tile whose feathering weight
is largest there, so seams run mid-overlap), and each tile ``i`` gets a smooth offset field
``c_i`` added to it, a bilinear spline on a grid of ``spacing`` pixels. The offsets minimise
the Poisson energy of the result: across every seam (neighbouring pixels ``p``, ``q`` of tiles
``a`` and ``b``), ``(f_a(p) + c_a(p)) - (f_b(q) + c_b(q))`` should equal the gradient both
tiles agree on (their mean ``f(p) - f(q)``); inside a tile the result's gradient is the tile's
own plus the offset's, whose energy is the spline's squared differences between neighbouring
nodes. Per-pixel Poisson blending solves one unknown per pixel; the multi-spline solves one
per node and tile, which is what lets a mosaic of forty 100 MP tiles be blended at all, and the
offset between overlapping tiles (vignetting, a lamp that drifted) is smooth, so the splines
lose nothing a per-pixel solve would keep. A weak pull of every offset towards 0 fixes the
free constant.

References
----------
Szeliski, R., Uyttendaele, M. and Steedly, D. (2011). Fast Poisson blending using
multi-splines. IEEE International Conference on Computational Photography (ICCP).
doi:10.1109/ICCPHOT.2011.5753119
Perez, P., Gangnet, M. and Blake, A. (2003). Poisson image editing. ACM Transactions on
Graphics, 22(3), 313-318. doi:10.1145/882262.882269
"""

from __future__ import annotations

import numpy as np

__all__ = ["labels_from_weights", "poisson_blend"]


def labels_from_weights(weights: list) -> np.ndarray:
    """(H, W) index of the tile of largest weight at each pixel, -1 where no tile covers it."""
    stack = np.stack(weights)
    labels = np.argmax(stack, axis=0)
    return np.where(stack.max(axis=0) > 0, labels, -1)


def _spline(points_yx: np.ndarray, spacing: float, grid_shape):
    """Bilinear weights: (N, 4) node indices on the grid and (N, 4) weights."""
    gy, gx = grid_shape
    y, x = points_yx[:, 0] / spacing, points_yx[:, 1] / spacing
    y0 = np.clip(np.floor(y).astype(np.int64), 0, gy - 2)
    x0 = np.clip(np.floor(x).astype(np.int64), 0, gx - 2)
    fy, fx = y - y0, x - x0
    nodes = np.stack([y0 * gx + x0, y0 * gx + x0 + 1, (y0 + 1) * gx + x0,
                      (y0 + 1) * gx + x0 + 1], axis=1)
    weights = np.stack([(1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx], axis=1)
    return nodes, weights


def poisson_blend(tiles: list, labels: np.ndarray, spacing: int = 32,
                  anchor: float = 1e-4) -> np.ndarray:
    """Blend (H, W, C) warped tiles (NaN outside each) with seams at ``labels``.

    Parameters
    ----------
    tiles : list of (H, W, C) arrays
        The tiles resampled into the mosaic (exposure already equalised).
    labels : (H, W) int
        The tile each pixel takes its value from (:func:`labels_from_weights`), -1 outside.
    spacing : int
        The offset splines' node spacing, pixels.
    anchor : float
        Weight of the pull of every node towards 0, against a seam term's 1.

    Returns
    -------
    (H, W, C) mosaic, NaN where ``labels`` is -1.
    """
    from scipy.sparse import coo_matrix, identity
    from scipy.sparse.linalg import splu

    h, w = labels.shape
    channels = tiles[0].shape[2]
    grid = (int(np.ceil((h - 1) / spacing)) + 2, int(np.ceil((w - 1) / spacing)) + 2)
    per_tile = grid[0] * grid[1]
    rows, cols, values, rhs = [], [], [], []
    count = 0
    # seam terms: right and down neighbours with different labels
    for dy, dx in ((0, 1), (1, 0)):
        here, there = labels[:h - dy, :w - dx], labels[dy:, dx:]
        seam = (here >= 0) & (there >= 0) & (here != there)
        py, px = np.nonzero(seam)
        if not len(py):
            continue
        a, b = here[seam], there[seam]
        stack = np.stack(tiles)
        fa_p, fa_q = stack[a, py, px], stack[a, py + dy, px + dx]
        fb_p, fb_q = stack[b, py, px], stack[b, py + dy, px + dx]
        along_a, along_b = fa_p - fa_q, fb_p - fb_q
        gradients = np.where(np.isfinite(along_a) & np.isfinite(along_b),
                             (along_a + along_b) / 2, np.where(np.isfinite(along_a), along_a,
                                                               along_b))
        ok = np.isfinite(gradients).all(axis=1) & np.isfinite(fa_p).all(axis=1) & \
            np.isfinite(fb_q).all(axis=1)
        py, px, a, b = py[ok], px[ok], a[ok], b[ok]
        # c_a(p) - c_b(q) = gradient - f_a(p) + f_b(q)
        target = gradients[ok] - fa_p[ok] + fb_q[ok]
        nodes_p, weights_p = _spline(np.stack([py, px], 1).astype(float), spacing, grid)
        nodes_q, weights_q = _spline(np.stack([py + dy, px + dx], 1).astype(float), spacing,
                                     grid)
        term = count + np.arange(len(py))
        rows += [np.repeat(term, 4), np.repeat(term, 4)]
        cols += [(a[:, None] * per_tile + nodes_p).ravel(),
                 (b[:, None] * per_tile + nodes_q).ravel()]
        values += [weights_p.ravel(), -weights_q.ravel()]
        rhs.append(target)
        count += len(py)
    # smoothness of each tile's spline over the nodes its pixels use
    for tile in range(len(tiles)):
        used = np.zeros(grid, bool)
        ys, xs = np.nonzero(labels == tile)
        if not len(ys):
            continue
        for oy in (0, 1):
            for ox in (0, 1):
                used[np.clip(ys // spacing + oy, 0, grid[0] - 1),
                     np.clip(xs // spacing + ox, 0, grid[1] - 1)] = True
        for dy, dx in ((0, 1), (1, 0)):
            both = used[:grid[0] - dy, :grid[1] - dx] & used[dy:, dx:]
            ny, nx = np.nonzero(both)
            first = tile * per_tile + ny * grid[1] + nx
            second = tile * per_tile + (ny + dy) * grid[1] + nx + dx
            term = count + np.arange(len(ny))
            rows += [term, term]
            cols += [first, second]
            values += [np.ones(len(ny)), -np.ones(len(ny))]
            rhs.append(np.zeros((len(ny), channels)))
            count += len(ny)
    unknowns = len(tiles) * per_tile
    matrix = coo_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(count, unknowns)).tocsr()
    normal = (matrix.T @ matrix + anchor * identity(unknowns)).tocsc()
    offsets = splu(normal).solve(np.asarray(matrix.T @ np.concatenate(rhs)))
    # the result: each pixel's tile plus that tile's offset there
    result = np.full((h, w, channels), np.nan, np.float64)
    ys, xs = np.nonzero(labels >= 0)
    chosen = labels[ys, xs]
    nodes, weights = _spline(np.stack([ys, xs], 1).astype(float), spacing, grid)
    offset = np.einsum("nk,nkc->nc", weights, offsets[chosen[:, None] * per_tile + nodes])
    result[ys, xs] = np.stack(tiles)[chosen, ys, xs] + offset
    return result
