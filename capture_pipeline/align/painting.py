"""A painting aligned with a scan of it in its frame: out of the plane, in the plane, then fine.

1. Point-to-plane ICP (:mod:`.icp`) for a few iterations against a thinned scan whose normals
   are fitted over 48 neighbours (:mod:`.normals`), so the relief's slopes do not scatter the
   steps: height and tilt settle;
2. the relief registered in the painting's plane by phase correlation (:mod:`.relief`), which
   crosses the tens of millimetres that ICP would crawl over; kept only if it lowers the fine
   residual;
3. point-to-plane ICP against the full scan, along the painting's own normals when given,
   rigid, then with the scale if asked.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

__all__ = ["align_painting"]

COARSE_POINTS = 50000
"""Scan points of the first stage."""

COARSE_ITERATIONS = 20


def _trimmed_rms(matrix, points, tree, target, normals, overlap: float) -> float:
    from capture_pipeline.align.icp import apply_similarity

    moved = apply_similarity(matrix, points)
    _, index = tree.query(moved, workers=-1)
    residual = np.abs(np.einsum("ij,ij->i", normals[index], moved - target[index]))
    return float(np.sqrt(np.mean(np.sort(residual)[:int(overlap * len(residual))] ** 2)))


def align_painting(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray,
                   init: np.ndarray | None = None, estimate_scale: bool = False,
                   source_normals: np.ndarray | None = None, overlap: float = 0.85,
                   sample: int = 60000, seed: int = 0, progress=None) -> dict:
    """Align a painting mesh's (N, 3) vertices (mm, z along its normal) with a (M, 3) scan
    and its normals, from the (4, 4) ``init`` similarity. With ``source_normals`` (N, 3), the
    painting mesh's own, the fine stage measures residuals along them: a scan's vertex normals
    carry its noise (0.02 mm on a 0.6 mm grid tilts them by 2 deg), and residuals along noisy
    normals pull the pose sideways (0.035 mm RMS against 0.007 mm along the painting's,
    measured from the true pose).

    Returns
    -------
    dict : ``result`` (:class:`.icp.IcpResult`, iterations of all stages), ``relief_response``
    (the phase correlation's peak) and ``relief_used`` (whether its correction was kept).
    """
    from scipy.spatial import cKDTree

    from capture_pipeline.align.icp import apply_similarity, icp_point_to_plane
    from capture_pipeline.align.normals import point_normals
    from capture_pipeline.align.relief import register_relief

    source = np.asarray(source, np.float64)
    target = np.asarray(target, np.float64)
    rng = np.random.default_rng(seed)
    thinned = target if len(target) <= COARSE_POINTS else target[
        rng.choice(len(target), COARSE_POINTS, replace=False)]
    rough = icp_point_to_plane(source, thinned, point_normals(thinned, k=48), init,
                               overlap=overlap, max_iterations=COARSE_ITERATIONS,
                               sample=min(sample, 20000), seed=seed, progress=progress)
    motion, response = register_relief(source, apply_similarity(np.linalg.inv(rough.matrix), target))
    corrected = rough.matrix @ motion
    sample_points = source[rng.choice(len(source), min(len(source), 20000), replace=False)]
    tree = cKDTree(target)
    used = _trimmed_rms(corrected, sample_points, tree, target, target_normals, overlap) < \
        _trimmed_rms(rough.matrix, sample_points, tree, target, target_normals, overlap)
    start = corrected if used else rough.matrix

    def fine_progress(k, rms):
        if progress is not None:
            progress(rough.iterations + k, rms)

    fine = icp_point_to_plane(source, target, target_normals, start,
                              estimate_scale=estimate_scale, overlap=overlap, sample=sample,
                              source_normals=source_normals, seed=seed,
                              progress=fine_progress)
    result = replace(fine, iterations=rough.iterations + fine.iterations,
                     history=rough.history + fine.history)
    return {"result": result, "relief_response": response, "relief_used": bool(used)}
