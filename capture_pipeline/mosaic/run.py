"""``lightsim capture mosaic TILES.yaml --out DIR``: tiles' maps to one set of mosaic maps.

The tiles file (YAML or JSON; paths relative to it) lists each tile's maps folder (a
photometric-stereo stage's output, :mod:`capture_pipeline.maps`) and where the stand put it::

    model: similarity            # or homography, auto
    blend: feather               # or poisson (the albedo, capture_pipeline.mosaic.poisson)
    out_of_core: false           # true: compose with libvips (capture_pipeline.mosaic.large)
    tiles:
      - {maps: row0_col0/ps, offset_px: [0, 0]}
      - {maps: row0_col1/ps, offset_px: [5800, 0]}

Written in ``DIR`` through the map contract: ``albedo``, ``normal``, ``mask``, ``roughness``
and ``specular`` (those every tile has) and ``depth`` (re-integrated from the mosaic's normals,
in mm when the tiles declare their pitch), with ``report.json`` (pairs, seams, exposure gains,
registration RMS), ``seams.png`` (the mosaic with each tile's outline and each seam's
CIEDE2000), ``albedo.tif`` and ``normal.tif`` (tiled pyramidal TIFF, 8-bit, for image servers)
and ``deepzoom/`` (Deep Zoom pyramids and ``viewer.html``, :mod:`.deepzoom`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["MOSAIC_PRODUCTS", "mosaic_files", "read_tiles_file"]

MOSAIC_PRODUCTS = ("report.json", "albedo.exr", "albedo.tif", "normal.exr", "normal.tif",
                   "mask.png", "depth.exr", "seams.png", "deepzoom")
"""The files of a mosaic folder that ``force`` must allow replacing (a mosaic writes more:
every file it writes replaces its namesake when the set is committed)."""


def read_tiles_file(path) -> dict:
    """The tiles file, validated, paths made absolute.

    Raises
    ------
    ValueError
        Unreadable, no tiles, a tile without maps or offset (named).
    """
    from capture_pipeline.specfile import read_spec_file

    path = Path(path)
    spec = read_spec_file(path, "tiles file")
    tiles = spec.get("tiles") if isinstance(spec, dict) else None
    if not isinstance(tiles, list) or len(tiles) < 2:
        raise ValueError(f"{path}: 'tiles' must list at least two tiles")
    for index, tile in enumerate(tiles):
        if not isinstance(tile, dict) or "maps" not in tile or "offset_px" not in tile:
            raise ValueError(f"{path}: tile {index} needs 'maps' (a folder) and 'offset_px'")
        folder = (path.parent / str(tile["maps"])).resolve()
        if not folder.is_dir():
            raise ValueError(f"{path}: tile {index}: {folder} is not a folder of maps")
        tile["maps"] = folder
    from capture_pipeline.mosaic.compose import BLENDS

    blend = spec.get("blend", "feather")
    if blend not in BLENDS:
        raise ValueError(f"{path}: blend {blend!r}: choose one of {list(BLENDS)}")
    return {"model": spec.get("model", "similarity"), "blend": blend, "tiles": tiles,
            "path": path, "out_of_core": bool(spec.get("out_of_core", False))}


def _map_shape(path: Path) -> tuple[int, int]:
    """(H, W) of a map file, from its header."""
    import pyvips

    if path.suffix.lower() == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path), separate_channels=True, header_only=True) as exr:
            window = exr.header()["dataWindow"]
        return int(window[1][1] - window[0][1] + 1), int(window[1][0] - window[0][0] + 1)
    image = pyvips.Image.new_from_file(str(path))
    return image.height, image.width


def mosaic_files(tiles_path, out_dir, force: bool = False, depth: bool = True,
                 memory="6GB", progress=None, out_of_core: bool = True) -> dict:
    """Register, compose and write the mosaic; returns the report. ``depth=False`` leaves the
    re-integration of the mosaic's normals to the caller (``capture run``'s integration). A
    mosaic the in-memory composition would need more than ``memory`` for (or a tiles file
    with ``out_of_core: true``) is composed out of core (:mod:`.large`: TIFF maps, feathered,
    no depth); ``out_of_core=False`` refuses such a mosaic instead."""
    from capture_pipeline.maps import find_map, read_map
    from capture_pipeline.mosaic.compose import compose_maps, place_on_canvas
    from capture_pipeline.mosaic.large import compose_large, estimate_bytes
    from capture_pipeline.mosaic.registration import register_tiles
    from capture_pipeline.ps.tiled import parse_memory
    from lightsim.output import OutputSet

    output = OutputSet(out_dir, MOSAIC_PRODUCTS, force)
    spec = read_tiles_file(tiles_path)
    first = find_map(spec["tiles"][0]["maps"], "albedo")
    if first is None:
        raise ValueError(f"{spec['tiles'][0]['maps']}: no albedo.exr or albedo.png")
    shape = _map_shape(first)
    needed = estimate_bytes(shape, len(spec["tiles"]))
    if spec["out_of_core"] or needed > parse_memory(memory):
        if not out_of_core:
            raise ValueError(f"{spec['path']}: composing {len(spec['tiles'])} tiles of "
                             f"{shape[1]} x {shape[0]} px in memory needs about "
                             f"{needed / 2**30:.0f} GiB, over the {memory} budget; run "
                             "`lightsim capture mosaic` on the tiles (out of core, without "
                             "depth) instead")
        if spec["blend"] != "feather":
            raise ValueError(f"{spec['path']}: blend {spec['blend']!r} is not available out of "
                             "core (a mosaic this large is feathered)")
        with output as stage:
            return compose_large([t["maps"] for t in spec["tiles"]],
                                 [t["offset_px"] for t in spec["tiles"]], stage, spec["model"],
                                 progress=progress, cache_dir=output.folder / ".tiles",
                                 final_dir=output.folder)
    maps, pitch, varnishes = [], None, []
    for tile in spec["tiles"]:
        albedo, meta = read_map(tile["maps"], "albedo", pitch_mm=pitch)
        pitch = pitch or meta.get("pixel_pitch_mm")
        varnishes.append(meta.get("varnish"))
        entry = {"albedo": albedo}
        for name in ("normal", "mask", "roughness", "specular"):
            if find_map(tile["maps"], name) is not None:
                entry[name] = read_map(tile["maps"], name, shape=albedo.shape, pitch_mm=pitch,
                                       against="the tile's albedo")[0]
        maps.append(entry)
    offsets = np.array([tile["offset_px"] for tile in spec["tiles"]], dtype=np.float64)
    registration = register_tiles([m["albedo"] for m in maps], offsets, model=spec["model"])
    h, w = maps[0]["albedo"].shape[:2]
    transforms, size = place_on_canvas(registration["transforms"], (h, w))
    mosaic = compose_maps(maps, transforms, size, blend=spec["blend"])
    with output as stage:
        return _write_mosaic(stage, output.folder, spec, mosaic, registration, transforms,
                             size, (h, w), pitch, depth, _mosaic_varnish(varnishes))


def _mosaic_varnish(varnishes: list) -> dict | None:
    """The tiles' coat transmissions (their albedos' ``varnish`` metadata,
    :mod:`capture_pipeline.ps.varnish`) as one: their means, when every tile has one for the
    same index."""
    if not varnishes or any(v is None for v in varnishes) or \
            len({v["ior"] for v in varnishes}) > 1:
        return None
    return {"ior": varnishes[0]["ior"],
            **{key: round(float(np.mean([v[key] for v in varnishes])), 4)
               for key in ("alpha", "transmission")}}


def _write_mosaic(out: Path, final: Path, spec, mosaic, registration, transforms, size,
                  tile_size, pitch, depth: bool, varnish: dict | None = None) -> dict:
    """The in-memory mosaic's maps, pictures, viewer and report, into ``out`` (a staging
    folder whose files will be in ``final``)."""
    from capture_pipeline.asset.pyramid import write_pyramidal_tiff
    from capture_pipeline.maps import write_map
    from capture_pipeline.mosaic.compose import mosaic_depth
    from capture_pipeline.mosaic.deepzoom import VIEWER, encode_layers, write_deep_zoom
    from lightsim.atomic import write_text_atomic

    write_map(out, "albedo", mosaic["albedo"], pitch_mm=pitch,
              **({} if varnish is None else {"varnish": varnish}))
    write_map(out, "mask", mosaic["mask"], pitch_mm=pitch)
    written = ["albedo", "mask"]
    if "normal" in mosaic:
        write_map(out, "normal", mosaic["normal"], pitch_mm=pitch)
        written.append("normal")
        if depth:
            relief = mosaic_depth(mosaic, pitch or 1.0)
            write_map(out, "depth", relief, units="mm" if pitch else "px", pitch_mm=pitch)
            written.append("depth")
    for name in ("roughness", "specular"):
        if name in mosaic:
            write_map(out, name, mosaic[name], pitch_mm=pitch)
            written.append(name)
    _seam_picture(out / "seams.png", mosaic, transforms, tile_size)
    layers = encode_layers(mosaic)
    for name in ("albedo", "normal"):              # gigapixel maps for image servers
        if name in layers:
            write_pyramidal_tiff(out / f"{name}.tif", layers[name])
    write_deep_zoom(out, mosaic, pitch, title=f"Mosaic of {len(spec['tiles'])} tiles")
    report = {"tiles": [str(t["maps"]) for t in spec["tiles"]], "size_px": [size[1], size[0]],
              "pixel_pitch_mm": pitch, "model": spec["model"],
              "registration_rms_px": registration["rms_px"], "pairs": registration["pairs"],
              "skipped_pairs": registration["skipped"], "exposure_gains":
              mosaic["gains"].tolist(), "seams": mosaic["seams"], "maps": written,
              "transforms": transforms.tolist(), "blend": {
                  "feather": "feathered (distance to the border)",
                  "poisson": "albedo gradient-domain (multi-spline Poisson), normals feathered"}[
                  spec["blend"]], "viewer": str(final / "deepzoom" / VIEWER)}
    write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report


def _seam_picture(path: Path, mosaic: dict, transforms, tile_size) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lightsim.atomic import atomic_path
    from lightsim.display import srgb_encode

    albedo = np.nan_to_num(mosaic["albedo"])
    white = max(float(np.percentile(albedo[mosaic["mask"]], 99)), 1e-6)
    figure, axis = plt.subplots(figsize=(10, 10 * albedo.shape[0] / albedo.shape[1] + 0.6),
                                constrained_layout=True)
    axis.imshow(srgb_encode(albedo / white))
    h, w = tile_size
    corners = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1], [0, 0, 1]], float)
    centres = []
    for index, transform in enumerate(transforms):
        outline = (corners @ transform.T)[:, :2]
        axis.plot(outline[:, 0], outline[:, 1], lw=1)
        centres.append(outline[:4].mean(axis=0))
        axis.text(*centres[-1], str(index), color="white", ha="center", va="center")
    for seam in mosaic["seams"]:
        i, j = seam["tiles"]
        middle = (centres[i] + centres[j]) / 2
        axis.text(*middle, f"{seam['delta_e2000']:.2f}", color="yellow", fontsize=8,
                  ha="center", va="center")
    axis.set_title("mosaic albedo: tile outlines, mean CIEDE2000 across each seam (yellow)")
    axis.set_axis_off()
    with atomic_path(path, suffix=".png") as tmp:
        figure.savefig(tmp, dpi=90)
    plt.close(figure)
