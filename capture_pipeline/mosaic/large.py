"""Mosaics larger than memory: the tiles registered on reduced copies, composed at full size as
a libvips pipeline (Martinez and Cupitt 2005) that streams to tiled TIFF and Deep Zoom.

A painting of 40 tiles of 100 MP is a 2-gigapixel mosaic: 24 GB as float RGB, more than the
machine has. Here no full-size map is ever held:

1. each tile's albedo, normal and mask are converted once (one tile in memory at a time) to a
   tiled float TIFF in ``DIR/.tiles/`` (kept: a rerun resumes from the converted tiles);
2. reduced copies (the longer side of a tile at most ``registration_px``) are registered
   (:mod:`.registration`), the transforms scaled back to full size; copies reduced further
   (:data:`SEAMS_PX`) are composed in memory (:mod:`.compose`) for the exposure gains and the
   seam report;
3. at full size, each tile is warped by its transform (bicubic, libvips ``affine``), its
   albedo scaled by its gain, its normals turned with it (``recomb``), weighted by its
   feathering and mask, summed and normalised: a lazy pipeline libvips evaluates region by
   region while it writes ``albedo.tif``, ``normal.tif`` and ``mask.tif`` (float, tiled,
   pyramidal BigTIFF) and the Deep Zoom folder (:mod:`.deepzoom`).

4. the mosaic's normals are integrated out of core into ``depth.tif``
   (:mod:`capture_pipeline.integration.streaming`: a coarse least squares of the whole, then
   the fine residual block by block).

What is not done at this size: Poisson blending (feathering only) and EXR maps of the contract
(the mosaic's maps are TIFFs; their metadata is in ``report.json``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["compose_large", "estimate_bytes"]

REGISTRATION_PX = 3072
"""Longer side of the reduced tiles that are registered."""

SEAMS_PX = 1024
"""Longer side of the copies the exposure gains and the seam report come from."""


def estimate_bytes(tile_shape, tiles: int, overlap: float = 0.5) -> float:
    """Bytes the in-memory composition would need: every tile's warped albedo, normal and
    weight over the mosaic (float64), about 7 maps of the mosaic's size per tile."""
    h, w = tile_shape
    mosaic = tiles * h * w * (1 - overlap) + h * w * overlap
    return 8.0 * 7 * mosaic * tiles


def _convert(folder: Path, cache: Path, index: int, pitch) -> dict:
    """The tile's maps as tiled float TIFFs in ``cache`` (kept if there already)."""
    import pyvips

    from capture_pipeline.maps import find_map, read_map
    from lightsim.atomic import write_text_atomic

    paths, pitch_found = {}, pitch
    # the pitch read with the albedo, kept beside the converted tiles for a rerun that does
    # not read the maps again
    recorded = cache / f"tile_{index:03d}.json"
    if recorded.is_file():
        pitch_found = pitch_found or json.loads(recorded.read_text()).get("pixel_pitch_mm")
    for name in ("albedo", "normal", "mask"):
        target = cache / f"tile_{index:03d}_{name}.tif"
        paths[name] = target
        if target.is_file() or (name != "albedo" and find_map(folder, name) is None):
            continue
        values, meta = read_map(folder, name, pitch_mm=pitch_found, dtype=np.float32)
        pitch_found = pitch_found or meta.get("pixel_pitch_mm")
        if name == "albedo":
            write_text_atomic(recorded, json.dumps({"pixel_pitch_mm": pitch_found}) + "\n")
        pixels = np.ascontiguousarray(values if name != "mask" else
                                      values.astype(np.uint8) * np.uint8(255))
        del values
        bands = 1 if pixels.ndim == 2 else pixels.shape[2]
        image = pyvips.Image.new_from_memory(pixels.data, pixels.shape[1], pixels.shape[0],
                                             bands, "uchar" if name == "mask" else "float")
        temporary = target.with_name(f".{target.name}.partial.tif")
        image.tiffsave(str(temporary), tile=True, compression="deflate", bigtiff=True)
        temporary.rename(target)
        del pixels, image
    paths = {k: v for k, v in paths.items() if v.is_file()}
    return {"paths": paths, "pitch": pitch_found}


def _reduced(path: Path, factor: float) -> np.ndarray:
    import pyvips

    image = pyvips.Image.new_from_file(str(path), access="sequential")
    return image.resize(1.0 / factor, kernel="linear").numpy()


def _level(factor: float) -> np.ndarray:
    """(3, 3) from the pixels of a copy reduced by ``factor`` to full-size pixels."""
    return np.array([[factor, 0, (factor - 1) / 2], [0, factor, (factor - 1) / 2], [0, 0, 1]])


def _feather(width: int, height: int):
    """Distance to the tile's border plus one, as a lazy image."""
    import pyvips

    xyz = pyvips.Image.xyz(width, height)
    x, y = xyz[0], xyz[1]
    return ((x + 1).minpair(width - x)).minpair((y + 1).minpair(height - y)).cast("float")


def compose_large(folders: list, offsets, out_dir, model: str = "similarity",
                  registration_px: int = REGISTRATION_PX, progress=None, cache_dir=None,
                  final_dir=None, depth: bool = True) -> dict:
    """Register and compose tiles' maps folders into ``out_dir`` without holding the mosaic.

    Parameters
    ----------
    folders : list of paths
        The tiles' maps folders (:mod:`capture_pipeline.maps`: albedo, and normal and mask).
    offsets : (n, 2)
        The stand's nominal offsets, full-size pixels.
    progress : callable, optional
        ``progress(step, total, what)``.
    cache_dir : path, optional
        Where the converted tiles are kept for a rerun (default ``out_dir/.tiles``).
    final_dir : path, optional
        Where ``out_dir``'s files will be once committed (a staging folder's target), for
        the paths the report gives.
    depth : bool
        Integrate the mosaic's normals into ``depth.tif`` (heights in mm, or pixels without a
        pitch), out of core (:mod:`capture_pipeline.integration.streaming`), its finished
        blocks kept in ``cache_dir/depth`` for a rerun.

    Returns
    -------
    dict : the report (also ``report.json``).
    """
    import cv2
    import pyvips

    from capture_pipeline.mosaic.compose import compose_maps, place_on_canvas
    from capture_pipeline.mosaic.deepzoom import VIEWER
    from capture_pipeline.mosaic.registration import register_tiles
    from lightsim.atomic import atomic_path, write_text_atomic

    out = Path(out_dir)
    cache = Path(cache_dir) if cache_dir is not None else out / ".tiles"
    cache.mkdir(parents=True, exist_ok=True)
    total = 2 * len(folders) + 5
    pitch, tiles = None, []
    for index, folder in enumerate(folders):
        tiles.append(_convert(Path(folder), cache, index, pitch))
        pitch = pitch or tiles[-1]["pitch"]
        if progress:
            progress(index + 1, total, f"tile {index} converted")
    first = pyvips.Image.new_from_file(str(tiles[0]["paths"]["albedo"]))
    h, w = first.height, first.width
    factor = max(1.0, max(h, w) / registration_px)
    small = []
    for index, tile in enumerate(tiles):
        entry = {"albedo": _reduced(tile["paths"]["albedo"], factor)}
        if "normal" in tile["paths"]:
            normal = _reduced(tile["paths"]["normal"], factor)
            with np.errstate(invalid="ignore", divide="ignore"):     # unmeasured: 0 -> NaN
                entry["normal"] = normal / np.linalg.norm(normal, axis=2, keepdims=True)
        small.append(entry)
        if progress:
            progress(len(folders) + index + 1, total, f"tile {index} reduced")
    offsets = np.asarray(offsets, np.float64)
    registration = register_tiles([s["albedo"] for s in small], offsets / factor, model=model)
    # to full size: the reduced copies' pixel p covers full pixels factor (p + 1/2) - 1/2
    to_full = _level(factor)
    transforms, (height, width) = place_on_canvas(
        [to_full @ t @ np.linalg.inv(to_full) for t in registration["transforms"]], (h, w))
    # gains and seams from copies reduced further: composing the registration's 1/3.8 copies
    # of four 100 MP tiles in memory raised the peak from 1.0 to 6.6 GiB (measured)
    coarse = max(1.0, max(h, w) / SEAMS_PX)
    shrink = np.linalg.inv(_level(coarse))
    coarse_tiles = [{key: cv2.resize(value, None, fx=factor / coarse, fy=factor / coarse,
                                     interpolation=cv2.INTER_AREA)
                     for key, value in entry.items()} for entry in small]
    del small
    coarse_transforms, coarse_size = place_on_canvas(
        [shrink @ t @ _level(coarse) for t in transforms], coarse_tiles[0]["albedo"].shape[:2])
    reduced = compose_maps(coarse_tiles, coarse_transforms, coarse_size)
    if progress:
        progress(2 * len(folders) + 1, total, "registered")

    cubic = pyvips.Interpolate.new("bicubic")

    def warp(image, transform, interpolate=cubic):
        return image.affine([transform[0, 0], transform[0, 1], transform[1, 0],
                             transform[1, 1]], odx=transform[0, 2], ody=transform[1, 2],
                            oarea=[0, 0, width, height], interpolate=interpolate,
                            extend="background", background=[0])

    nearest = pyvips.Interpolate.new("nearest")
    weights, albedo, normals = [], [], []
    for tile, transform, gain in zip(tiles, transforms, reduced["gains"]):
        weight = _feather(w, h)
        if "mask" in tile["paths"]:
            mask = pyvips.Image.new_from_file(str(tile["paths"]["mask"]))
            weight = weight * (mask > 127)
        weight = warp(weight, transform, nearest)
        weights.append(weight)
        colour = pyvips.Image.new_from_file(str(tile["paths"]["albedo"]))
        albedo.append(warp(colour * [float(g) for g in gain], transform) * weight)
        if "normal" in tile["paths"]:
            theta = np.arctan2(transform[1, 0], transform[0, 0])
            c, s = np.cos(-theta), np.sin(-theta)
            turned = pyvips.Image.new_from_file(str(tile["paths"]["normal"])).recomb(
                [[c, -s, 0], [s, c, 0], [0, 0, 1]])
            normals.append(warp(turned, transform) * weight)
    total_weight = pyvips.Image.sum(weights)
    covered = total_weight > 0
    mosaic_albedo = pyvips.Image.sum(albedo) / total_weight
    written = {}
    with atomic_path(out / "albedo.tif", suffix=".tif") as tmp:
        covered.ifthenelse(mosaic_albedo, 0).cast("float").tiffsave(
            str(tmp), tile=True, pyramid=True, compression="deflate", bigtiff=True)
    written["albedo"] = "albedo.tif"
    if progress:
        progress(2 * len(folders) + 2, total, "albedo written")
    if len(normals) == len(tiles):
        summed = pyvips.Image.sum(normals)
        length = ((summed * summed).bandmean() * 3) ** 0.5
        mosaic_normal = covered.ifthenelse(summed / length, [0, 0, 1]).cast("float")
        with atomic_path(out / "normal.tif", suffix=".tif") as tmp:
            mosaic_normal.tiffsave(str(tmp), tile=True, pyramid=True, compression="deflate",
                                   bigtiff=True)
        written["normal"] = "normal.tif"
    with atomic_path(out / "mask.tif", suffix=".tif") as tmp:
        covered.tiffsave(str(tmp), tile=True, compression="deflate", bigtiff=True)
    written["mask"] = "mask.tif"
    if progress:
        progress(2 * len(folders) + 3, total, "normals written")
    relief = None
    if depth and "normal" in written:
        from capture_pipeline.integration.streaming import integrate_streaming

        # the blocks of an interrupted run count again: the mosaic is written anew from the
        # same converted tiles, transforms and gains
        made_of = json.dumps([[str(p), p.stat().st_mtime_ns] for tile in tiles
                              for p in tile["paths"].values()] + [
            np.round(transforms, 4).tolist(), np.round(reduced["gains"], 5).tolist()])
        relief = integrate_streaming(out / "normal.tif", out / "mask.tif", out / "depth.tif",
                                     pitch or 1.0, cache / "depth", inputs_key=made_of)
        relief["units"] = "mm" if pitch else "px"
        written["depth"] = "depth.tif"
        if progress:
            progress(2 * len(folders) + 4, total, "depth integrated")
    # Deep Zoom from the written TIFFs (8 bits), as the in-memory mosaic's viewer has it
    _deep_zoom(out, written, pitch, len(tiles))
    report = {"tiles": [str(f) for f in folders], "size_px": [width, height],
              "pixel_pitch_mm": pitch, "model": model, "out_of_core": True,
              "registration_scale": factor,
              "registration_rms_px": registration["rms_px"] * factor,
              "pairs": registration["pairs"], "skipped_pairs": registration["skipped"],
              "exposure_gains": reduced["gains"].tolist(), "seams": reduced["seams"],
              "seams_at_scale": coarse, "maps": written, "transforms": transforms.tolist(),
              "depth": relief,
              "blend": "feathered (distance to the border), out of core",
              "viewer": str(Path(final_dir or out) / "deepzoom" / VIEWER)}
    write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    if progress:
        progress(total, total, "done")
    return report


def _deep_zoom(out: Path, written: dict, pitch, count: int) -> None:
    """The Deep Zoom folder from the written TIFFs, encoded as :func:`.deepzoom.encode_layers`
    encodes the in-memory mosaic's maps."""
    import pyvips

    from capture_pipeline.mosaic.deepzoom import write_image_pyramids

    mask = pyvips.Image.new_from_file(str(out / written["mask"]))
    linear = pyvips.Image.new_from_file(str(out / written["albedo"])).maxpair(0).minpair(1)
    encoded = (linear <= 0.0031308).ifthenelse(linear * 12.92,
                                               linear ** (1 / 2.4) * 1.055 - 0.055)
    images = {"albedo": (encoded * 255 + 0.5).cast("uchar").bandjoin(mask).copy(
        interpretation="srgb")}
    if "normal" in written:
        normal = pyvips.Image.new_from_file(str(out / written["normal"]))
        images["normal"] = ((normal + 1) * 127.5 + 0.5).cast("uchar").copy(
            interpretation="srgb")
    write_image_pyramids(out, images, pitch, f"Mosaic of {count} tiles")
