"""Grouping a painting's pixels into materials for the specular fit: k-means on the albedo.

A painting is many paints under one or several varnishes; one lobe for the whole map averages
a matte ground and a glazed passage into a roughness neither has, while a lobe per pixel is
noise (a pixel sees its highlight under one or two LEDs at most). The compromise of the issue
and of the reference workflow's literature is a lobe per cluster: pixels are grouped by their
diffuse albedo (linear RGB, each channel scaled to unit variance) with Lloyd's k-means, seeded
deterministically (k-means++), and each group gets its own roughness and specular albedo
(:func:`fit_lobe_per_material`). A map too large to fit whole is clustered on a sample of its
pixels and the rest take the nearest cluster centre (:func:`assign_materials`).

References
----------
Lloyd, S. P. (1982). Least squares quantization in PCM. IEEE Transactions on Information
Theory, 28(2), 129-137. doi:10.1109/TIT.1982.1056489
Arthur, D. and Vassilvitskii, S. (2007). k-means++: the advantages of careful seeding. SODA
2007, 1027-1035.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cluster_materials", "assign_materials", "fit_lobe_per_material"]


def _features(albedo, scale):
    """Albedos with each channel divided by its spread (the k-means features)."""
    return np.nan_to_num(np.asarray(albedo, np.float64)) / np.where(scale > 0, scale, 1.0)


def cluster_materials(albedo: np.ndarray, count: int, seed: int = 0) -> np.ndarray:
    """(P,) labels 0..count-1 of (P, C) albedos, ordered by increasing mean albedo.

    Raises
    ------
    ValueError
        ``count`` below 1 or above the number of pixels.
    """
    from scipy.cluster.vq import kmeans2

    albedo = np.nan_to_num(np.asarray(albedo, dtype=np.float64).reshape(len(albedo), -1))
    if not 1 <= count <= len(albedo):
        raise ValueError(f"--materials {count}: give between 1 and {len(albedo)} (pixels)")
    if count == 1:
        return np.zeros(len(albedo), dtype=np.int64)
    features = _features(albedo, albedo.std(axis=0))
    centres, labels = kmeans2(features, count, minit="++", seed=seed, iter=50)
    order = np.argsort(centres.sum(axis=1))
    rank = np.empty(count, dtype=np.int64)
    rank[order] = np.arange(count)
    return rank[labels]


def assign_materials(albedo: np.ndarray, sample_albedo: np.ndarray,
                     sample_labels: np.ndarray) -> np.ndarray:
    """Labels (...) of albedos (..., C): the nearest centre, in the scaled features of
    :func:`cluster_materials`, of the clusters that labelled a (P, C) sample."""
    sample_albedo = np.nan_to_num(np.asarray(sample_albedo, np.float64))
    scale = sample_albedo.std(axis=0)
    labels = np.asarray(sample_labels)
    centres = np.stack([_features(sample_albedo[labels == label], scale).mean(axis=0)
                        for label in range(int(labels.max()) + 1)])
    features = _features(albedo, scale)
    distances = ((features[..., None, :] - centres) ** 2).sum(axis=-1)
    return np.argmin(distances, axis=-1)


def fit_lobe_per_material(nearby: dict, images, normals, points, mask, ior: float, albedo,
                          materials: int = 1, start=None) -> dict:
    """A GGX lobe per material (k-means on the albedo), the (H, W) roughness and material maps
    and the (H, W) mean reflection map; ``alpha`` is the pixel-weighted mean roughness.

    ``images`` (k, H, W, C) are raw (the LED model carries the intensities), ``points``
    (H, W, 3) the surface in mm, ``nearby`` the manifest's LED geometry with its ``view``;
    ``start`` the clusters' roughness of a previous fit, to search around."""
    from capture_pipeline.ps.nearby import light_field
    from capture_pipeline.ps.specular import fit_ggx_lobe

    unit, factor = light_field(points, nearby["positions_mm"], nearby["directions"],
                               nearby["anisotropy"], nearby["rgb"].mean(axis=1))
    labels = np.full(mask.shape, -1)
    labels[mask] = cluster_materials(albedo[mask], materials)
    grey = images.mean(axis=3)
    alpha_map, reflection = np.zeros(mask.shape), np.zeros(mask.shape)
    highlight = np.zeros(images.shape[:3])
    clusters = []
    for label in range(materials):
        where = labels == label
        view = nearby["view"] if nearby["view"].ndim == 1 else nearby["view"][where]
        fit = fit_ggx_lobe(grey[:, where], normals[where], unit[:, where], factor[:, where],
                           view=view, ior=ior, owner=nearby["owner"],
                           start=None if start is None else start[label])
        alpha_map[where] = fit["alpha"]
        reflection[where] = fit["reflection"].mean(axis=0)
        highlight[:, where] = fit["highlight"]
        clusters.append({"pixels": int(where.sum()), "roughness": fit["alpha"],
                         "specular_albedo": fit["specular"], "rms": fit["rms"],
                         "mean_albedo": np.nanmean(albedo[where], axis=0).tolist()})
    return {"alpha": float(alpha_map[mask].mean()), "alpha_map": alpha_map, "labels": labels,
            "clusters": clusters, "reflection": reflection, "highlight": highlight}
