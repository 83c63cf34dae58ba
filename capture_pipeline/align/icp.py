"""Point-to-plane ICP (Chen and Medioni 1992) with an optional uniform scale, trimmed and robust.

Each iteration pairs every (sampled) source point with its nearest target point (a k-d tree),
keeps the ``overlap`` fraction of pairs with the smallest point-to-plane residuals (the trimmed
ICP of Chetverikov et al. 2002, so the frame around a painting, or a part only one scan saw,
does not pull), weights the rest with Huber's function (scale from the median absolute
residual), and solves the linearised point-to-plane problem (Low 2004) for a small rotation
``w``, translation ``dt`` and, if asked, relative scale ``ds`` about the pairs' centroid ``c``::

    n . ((1 + ds) R(w) (p - c) + c + dt - q)  ~  n . (p - q) + w . ((p - c) x n) + n . dt
                                                + ds n . (p - c)

The increments are composed into the similarity ``x -> s R x + t`` exactly (Rodrigues), so
the result stays a rotation however many iterations run. On a painting's shallow relief the
in-plane motion converges slowly from afar: :func:`capture_pipeline.align.painting
.align_painting` gives it a start from the relief first.

References
----------
Chen, Y. and Medioni, G. (1992). Object modelling by registration of multiple range images.
Image and Vision Computing, 10(3), 145-155. doi:10.1016/0262-8856(92)90066-C
Chetverikov, D., Svirko, D., Stepanov, D. and Krsek, P. (2002). The trimmed iterative closest
point algorithm. ICPR 2002, vol. 3, 545-548. doi:10.1109/ICPR.2002.1047997
Low, K.-L. (2004). Linear least-squares optimization for point-to-plane ICP surface
registration. Technical report TR04-004, University of North Carolina at Chapel Hill.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["IcpResult", "apply_similarity", "icp_point_to_plane", "rotation_matrix",
           "scale_from_references", "similarity_matrix"]


@dataclass
class IcpResult:
    """A similarity ``x -> scale * rotation @ x + translation`` (source to target, mm)."""

    rotation: np.ndarray
    translation: np.ndarray
    scale: float
    rms_mm: float                 # point-to-plane RMS over the kept pairs, last iteration
    overlap: float                # fraction of source points kept
    iterations: int
    converged: bool
    history: list = field(default_factory=list)   # RMS per iteration

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix of the similarity."""
        return similarity_matrix(self.rotation, self.translation, self.scale)


def rotation_matrix(axis_angle: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a (3,) axis-angle vector (radians), Rodrigues' formula."""
    w = np.asarray(axis_angle, np.float64)
    angle = float(np.linalg.norm(w))
    if angle < 1e-15:
        return np.eye(3)
    k = w / angle
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def similarity_matrix(rotation, translation, scale: float = 1.0) -> np.ndarray:
    """(4, 4) homogeneous matrix of ``x -> scale * rotation @ x + translation``."""
    matrix = np.eye(4)
    matrix[:3, :3] = scale * np.asarray(rotation, np.float64)
    matrix[:3, 3] = translation
    return matrix


def apply_similarity(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 3) ``points`` through a (4, 4) similarity ``matrix``."""
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def scale_from_references(pairs_mm: np.ndarray, distances_mm) -> float:
    """The uniform scale that makes the model's distances match measured ones, least squares.

    Parameters
    ----------
    pairs_mm : (K, 2, 3)
        Pairs of points on the model (mm), e.g. two corners of the painting.
    distances_mm : (K,)
        Those distances measured on the object (a tape, a calliper), mm.
    """
    pairs = np.asarray(pairs_mm, np.float64).reshape(-1, 2, 3)
    model = np.linalg.norm(pairs[:, 1] - pairs[:, 0], axis=1)
    measured = np.asarray(distances_mm, np.float64).reshape(-1)
    if len(model) != len(measured) or not len(model):
        raise ValueError(f"{len(model)} pairs of points for {len(measured)} measured "
                         "distances: give one distance per pair")
    if np.any(model <= 0) or np.any(~np.isfinite(measured)) or np.any(measured <= 0):
        raise ValueError("reference distances must join two distinct points and be positive")
    return float(np.dot(model, measured) / np.dot(model, model))


def _huber_weights(residuals: np.ndarray) -> np.ndarray:
    sigma = 1.4826 * np.median(np.abs(residuals)) + 1e-12
    threshold = 1.345 * sigma
    magnitude = np.abs(residuals)
    return np.where(magnitude <= threshold, 1.0, threshold / np.maximum(magnitude, 1e-30))


def icp_point_to_plane(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray,
                       init: np.ndarray | None = None, estimate_scale: bool = False,
                       overlap: float = 0.85, max_iterations: int = 100,
                       tolerance_mm: float = 1e-4, sample: int = 60000, damping: float = 1e-6,
                       source_normals: np.ndarray | None = None, seed: int = 0,
                       progress=None) -> IcpResult:
    """Align ``source`` to ``target`` by point-to-plane ICP.

    Parameters
    ----------
    source : (N, 3)
        Points to move (mm), e.g. the painting mesh's vertices.
    target, target_normals : (M, 3)
        Fixed points and their unit normals (mm), e.g. a photogrammetry mesh of the painting in
        its frame.
    init : (4, 4), optional
        Starting similarity (source to target); identity when omitted.
    estimate_scale : bool
        Also solve for a uniform scale: a rigid phase first, then the similarity (7 unknowns)
        from the rigid pose.
    overlap : float
        Fraction of pairs kept each iteration (trimmed ICP), in (0, 1].
    max_iterations : int
        Per phase.
    sample : int
        Source points drawn (without replacement, once) for the iterations; the final RMS is
        over all of them.
    source_normals : (N, 3), optional
        Unit normals of ``source``: the residuals are measured along them (turned with the
        pose) instead of the target's, for a target noisier than the source.
    tolerance_mm : float
        Stop when the largest displacement an increment causes on the source's bounding box is
        below this or below a tenth of the RMS residual (below which the steps are the trimmed
        pairs changing, jitter of a few micrometres, measured).

    Returns
    -------
    IcpResult
    """
    from scipy.spatial import cKDTree

    source = np.asarray(source, np.float64)
    target = np.asarray(target, np.float64)
    normals = np.asarray(target_normals, np.float64)
    if source.ndim != 2 or source.shape[1] != 3 or len(source) < 10:
        raise ValueError(f"source: {source.shape} points; need (N >= 10, 3)")
    if target.shape != normals.shape or target.ndim != 2 or len(target) < 10:
        raise ValueError(f"target {target.shape} and normals {normals.shape} must be "
                         "(M >= 10, 3) both")
    if not 0.0 < overlap <= 1.0:
        raise ValueError(f"overlap {overlap}: a fraction in (0, 1]")
    init = np.eye(4) if init is None else np.asarray(init, np.float64)
    scale = float(np.cbrt(np.linalg.det(init[:3, :3])))
    rotation, translation = init[:3, :3] / scale, init[:3, 3].copy()
    rng = np.random.default_rng(seed)
    picked = slice(None) if len(source) <= sample else rng.choice(len(source), sample,
                                                                    replace=False)
    chosen = source[picked]
    chosen_normals = None if source_normals is None else np.asarray(source_normals,
                                                                     np.float64)[picked]
    extent = np.ptp(source, axis=0).max()
    tree = cKDTree(target)
    history, converged, iteration = [], False, 0
    # rigid before scale: a free scale from a start far off shrinks the model into the region
    # where the trimmed cost is smallest; once the rigid pose holds, the relief fixes the scale
    for with_scale in (False, True) if estimate_scale else (False,):
        unknowns = 7 if with_scale else 6
        for _ in range(max_iterations):
            iteration += 1
            moved = scale * chosen @ rotation.T + translation
            _, index = tree.query(moved, workers=-1)
            n = normals[index] if chosen_normals is None else chosen_normals @ rotation.T
            residual = np.einsum("ij,ij->i", n, moved - target[index])
            keep = np.argsort(np.abs(residual))[:max(unknowns * 3, int(overlap * len(moved)))]
            moved, n, residual = moved[keep], n[keep], residual[keep]
            weights = _huber_weights(residual)
            history.append(float(np.sqrt(np.average(residual ** 2, weights=weights))))
            centre = moved.mean(axis=0)
            arm = moved - centre
            columns = [np.cross(arm, n), n]
            if with_scale:
                columns.append(np.einsum("ij,ij->i", n, arm)[:, None])
            jacobian = np.hstack(columns)
            normal_matrix = jacobian.T @ (jacobian * weights[:, None])
            normal_matrix += damping * np.trace(normal_matrix) / unknowns * np.eye(unknowns)
            step = np.linalg.solve(normal_matrix, -jacobian.T @ (weights * residual))
            increment = rotation_matrix(step[:3])
            grow = 1.0 + (step[6] if with_scale else 0.0)
            rotation = increment @ rotation
            translation = grow * increment @ (translation - centre) + centre + step[3:6]
            scale *= grow
            shift = (np.linalg.norm(step[:3]) + abs(grow - 1.0)) * extent + np.linalg.norm(
                step[3:6])
            if progress is not None:
                progress(iteration, history[-1])
            # a step under a tenth of the residual's RMS is the pairs changing, not the pose
            converged = bool(shift < max(tolerance_mm, 0.1 * history[-1]))
            if converged:
                break
    # the final figures over every source point, at the solution
    moved = scale * source @ rotation.T + translation
    _, index = tree.query(moved, workers=-1)
    n = normals[index] if source_normals is None else np.asarray(
        source_normals, np.float64) @ rotation.T
    residual = np.einsum("ij,ij->i", n, moved - target[index])
    kept = np.sort(np.abs(residual))[:max(21, int(overlap * len(residual)))]
    return IcpResult(rotation=rotation, translation=translation, scale=scale,
                     rms_mm=float(np.sqrt(np.mean(kept ** 2))), overlap=overlap,
                     iterations=iteration, converged=converged, history=history)
