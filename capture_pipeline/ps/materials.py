"""Grouping a painting's pixels into materials for the specular fit: k-means on the albedo.

A painting is many paints under one or several varnishes; one lobe for the whole map averages
a matte ground and a glazed passage into a roughness neither has, while a lobe per pixel is
noise (a pixel sees its highlight under one or two LEDs at most). The compromise of the issue
and of the reference workflow's literature is a lobe per cluster: pixels are grouped by their
diffuse albedo (linear RGB, each channel scaled to unit variance) with Lloyd's k-means, seeded
deterministically (k-means++), and each group gets its own roughness and specular albedo.

References
----------
Lloyd, S. P. (1982). Least squares quantization in PCM. IEEE Transactions on Information
Theory, 28(2), 129-137. doi:10.1109/TIT.1982.1056489
Arthur, D. and Vassilvitskii, S. (2007). k-means++: the advantages of careful seeding. SODA
2007, 1027-1035.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cluster_materials"]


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
    scale = albedo.std(axis=0)
    features = albedo / np.where(scale > 0, scale, 1.0)
    centres, labels = kmeans2(features, count, minit="++", seed=seed, iter=50)
    order = np.argsort(centres.sum(axis=1))
    rank = np.empty(count, dtype=np.int64)
    rank[order] = np.arange(count)
    return rank[labels]
