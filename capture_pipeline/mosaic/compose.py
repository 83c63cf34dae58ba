"""Composing registered tiles into mosaic maps, each map by its meaning.

* albedo: resampled (bicubic) into the mosaic; before blending, each
  tile's albedo is scaled per channel by the exposure gain that matches it to the mosaic in
  their overlaps (gains solved jointly by least squares in log, tile 0 fixed), so a lamp that
  dimmed between frames leaves no step;
* normals: resampled, then rotated by the tile's own turn in the image plane (a similarity's
  rotation about the viewing axis; image rows run down, so an image-plane turn of +theta turns
  a camera-frame normal by -theta about z) and renormalised;
* roughness and specular: resampled and feathered, without gains;
* masks: nearest neighbour.

Tiles are blended with feathering weights (the distance to the tile's border, Burt and Adelson
1983 without the pyramid), or the albedo in the gradient domain (:mod:`.poisson`). A seam
report gives, for each pair of overlapping tiles, the CIEDE2000 between their albedos and the
angle between their normals over the overlap, after equalisation.

References
----------
Burt, P. J. and Adelson, E. H. (1983). A multiresolution spline with application to image
mosaics. ACM Transactions on Graphics, 2(4), 217-236. doi:10.1145/245.247
"""

from __future__ import annotations

import numpy as np

__all__ = ["BLENDS", "compose_maps", "exposure_gains", "mosaic_depth", "place_on_canvas",
           "rotate_normals", "warp_tile"]


def warp_tile(values: np.ndarray, transform: np.ndarray, size, nearest: bool = False):
    """(H, W[, C]) ``values`` of a tile resampled into a mosaic of ``size`` (H, W) through its
    (3, 3) tile-to-mosaic ``transform``; NaN outside the tile."""
    import cv2

    h, w = size
    flags = (cv2.INTER_NEAREST if nearest else cv2.INTER_CUBIC)
    forward = np.asarray(transform, np.float64)[:2]       # OpenCV inverts it to sample
    source = np.asarray(values, np.float32)
    warped = cv2.warpAffine(source, forward, (w, h), flags=flags,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    inside = cv2.warpAffine(np.ones(source.shape[:2], np.float32), forward, (w, h),
                            flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                            borderValue=0.0) > 0.5
    if warped.ndim == 3:
        warped[~inside] = np.nan
    else:
        warped = np.where(inside, warped, np.nan)
    return warped


def rotate_normals(normals: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """(..., 3) camera-frame normals of a tile turned into the mosaic's frame by the rotation
    part of its similarity ``transform`` (image rows down: a turn of +theta in the image is
    -theta about the camera's z)."""
    theta = np.arctan2(transform[1, 0], transform[0, 0])
    c, s = np.cos(-theta), np.sin(-theta)
    x, y, z = normals[..., 0], normals[..., 1], normals[..., 2]
    turned = np.stack([c * x - s * y, s * x + c * y, z], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):     # NaN stays NaN outside a tile
        return turned / np.linalg.norm(turned, axis=-1, keepdims=True)


def place_on_canvas(transforms, tile_shape) -> tuple[np.ndarray, tuple[int, int]]:
    """Tile-to-mosaic (3, 3) ``transforms`` moved so that the mosaic starts at (0, 0), and the
    mosaic's (H, W), both to the nearest pixel: registration's fractions of a pixel at the
    border are cut rather than adding a row of mostly empty pixels (192 x 98 px for a
    192 x 96 panel)."""
    h, w = tile_shape
    corners = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float)
    placed = np.concatenate([corners @ np.asarray(t).T for t in transforms])[:, :2]
    low = np.round(placed.min(axis=0))
    shift = np.array([[1, 0, -low[0]], [0, 1, -low[1]], [0, 0, 1]])
    size = tuple(int(v) for v in np.round(placed.max(axis=0) - low)[::-1])
    return np.array([shift @ t for t in transforms]), size


def _feather(shape) -> np.ndarray:
    h, w = shape
    y = np.minimum(np.arange(h), np.arange(h)[::-1]) + 1.0
    x = np.minimum(np.arange(w), np.arange(w)[::-1]) + 1.0
    return np.minimum.outer(y, x).astype(np.float32)


def exposure_gains(warped_albedo: list) -> np.ndarray:
    """(n, C) per-channel gains that make the tiles agree in their overlaps: least squares on
    ``log g_i - log g_j = log(median ratio of tile j to tile i over their overlap)``, tile 0's
    gain 1."""
    n, channels = len(warped_albedo), warped_albedo[0].shape[2]
    rows, rhs = [], []
    for i in range(n):
        for j in range(i + 1, n):
            both = np.isfinite(warped_albedo[i][..., 0]) & np.isfinite(warped_albedo[j][..., 0])
            if both.sum() < 100:
                continue
            ratio = np.log(np.maximum(warped_albedo[j][both], 1e-6)) - np.log(
                np.maximum(warped_albedo[i][both], 1e-6))
            row = np.zeros(n)
            row[i], row[j] = 1.0, -1.0
            rows.append(row)
            rhs.append(np.median(ratio, axis=0))
    anchor = np.zeros(n)
    anchor[0] = 1.0
    rows.append(anchor)
    rhs.append(np.zeros(channels))
    log_gains, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    return np.exp(log_gains)


BLENDS = ("feather", "poisson")
"""How the albedo is blended: feathered (the overlapping tiles averaged with weights falling to
the borders: noise averaged, but detail doubled where registration is off) or gradient-domain
(:mod:`.poisson`: one tile per pixel, seams mid-overlap, smooth offsets that remove the step
at each seam: no ghosting, one tile's noise)."""


def compose_maps(tiles: list[dict], transforms: np.ndarray, size, blend: str = "feather",
                 spacing: int = 32) -> dict:
    """Mosaic maps from registered tiles.

    Parameters
    ----------
    tiles : list of dict
        Each tile's maps: ``albedo`` (H, W, 3) required, ``normal`` (H, W, 3), ``mask``,
        ``roughness`` and ``specular`` (H, W) optional (contract names,
        :mod:`capture_pipeline.maps`).
    transforms : (n, 3, 3)
        Tile-to-mosaic similarities (:func:`.registration.register_tiles`).
    size : (H, W)
        The mosaic's size in pixels.
    blend : {"feather", "poisson"}
        The albedo's blending (:data:`BLENDS`); normals are always feathered, masks taken
        from every tile.
    spacing : int
        Node spacing of the Poisson offsets, pixels.

    Returns
    -------
    dict : the mosaic ``albedo``, ``normal``, ``roughness``, ``specular`` (those the tiles
    all have), ``mask`` (covered pixels), ``gains`` (n, 3) and
    ``seams`` (per overlapping pair: tiles, pixels, mean CIEDE2000, mean normal angle in deg).
    """
    from capture_pipeline.colour.ciede2000 import delta_E_CIE2000
    from capture_pipeline.mosaic.poisson import labels_from_weights, poisson_blend

    if blend not in BLENDS:
        raise ValueError(f"blend {blend!r}: choose one of {list(BLENDS)}")
    albedo = [warp_tile(tile["albedo"], t, size) for tile, t in zip(tiles, transforms)]
    gains = exposure_gains(albedo)
    albedo = [a * g for a, g in zip(albedo, gains)]
    weights = [np.nan_to_num(warp_tile(_feather(tile["albedo"].shape[:2]), t, size))
               for tile, t in zip(tiles, transforms)]
    if any("mask" in tile for tile in tiles):
        weights = [w * (np.nan_to_num(warp_tile(tile["mask"].astype(np.float32), t, size,
                                                nearest=True)) > 0.5)
                   if "mask" in tile else w for w, tile, t in zip(weights, tiles, transforms)]
    normals = [np.nan_to_num(rotate_normals(warp_tile(tile["normal"], t, size), t))
               if "normal" in tile else None for tile, t in zip(tiles, transforms)]
    total = np.sum(weights, axis=0)
    covered = total > 0
    safe = np.where(covered, total, 1.0)
    mosaic = {"albedo": np.where(covered[..., None], sum(
        np.nan_to_num(a) * w[..., None] for a, w in zip(albedo, weights)) / safe[..., None],
        np.nan), "mask": covered, "gains": gains}
    if blend == "poisson":
        mosaic["albedo"] = poisson_blend(albedo, labels_from_weights(weights), spacing)
    for name in ("roughness", "specular"):          # scalar maps: feathered, no gain
        if all(name in tile for tile in tiles):
            warped = [np.nan_to_num(warp_tile(tile[name], t, size))
                      for tile, t in zip(tiles, transforms)]
            mosaic[name] = np.where(covered, sum(v * w for v, w in zip(warped, weights)) / safe,
                                    np.nan)
    if all(n is not None for n in normals):
        summed = sum(n * w[..., None] for n, w in zip(normals, weights))
        length = np.linalg.norm(summed, axis=2, keepdims=True)
        mosaic["normal"] = np.where(covered[..., None], summed / np.maximum(length, 1e-12),
                                    np.nan)
    seams = []
    for i in range(len(tiles)):
        for j in range(i + 1, len(tiles)):
            both = (weights[i] > 0) & (weights[j] > 0)
            if both.sum() < 100:
                continue
            entry = {"tiles": [i, j], "pixels": int(both.sum()),
                     "delta_e2000": float(delta_E_CIE2000(_lab(albedo[i][both]),
                                                          _lab(albedo[j][both])).mean())}
            if normals[i] is not None and normals[j] is not None:
                cosine = np.clip(np.sum(normals[i][both] * normals[j][both], axis=1), -1, 1)
                entry["normal_angle_deg"] = float(np.degrees(np.arccos(cosine)).mean())
            seams.append(entry)
    mosaic["seams"] = seams
    return mosaic


def mosaic_depth(mosaic: dict, pitch_mm: float, method: str = "lsq") -> np.ndarray:
    """(H, W) relief in mm re-integrated from the mosaic's normals over its mask (heights are
    never mosaicked: each tile's integration has its own free constant and tilt)."""
    from capture_pipeline.integration import integrate_normals

    normals = np.where(mosaic["mask"][..., None], mosaic["normal"], np.nan)
    return integrate_normals(normals, mosaic["mask"], method, pixel_size=pitch_mm)


def _lab(rgb: np.ndarray) -> np.ndarray:
    import colour

    srgb = colour.RGB_COLOURSPACES["sRGB"]
    return colour.XYZ_to_Lab(colour.RGB_to_XYZ(np.clip(rgb, 0, None), srgb,
                                               apply_cctf_decoding=False), srgb.whitepoint)
