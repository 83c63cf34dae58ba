"""Gigapixel mosaic maps for people: Deep Zoom pyramids and a page that pans, zooms and relights.

A Deep Zoom pyramid (the format OpenSeadragon and most heritage image viewers read: an XML
``.dzi`` descriptor and a folder of 256-px PNG tiles per level, each level half the size of the
next) is written through libvips (Martinez and Cupitt 2005) for each map:

* ``albedo``: sRGB-encoded reflectance, with the mask as alpha;
* ``normal``: (n + 1) / 2 in 8 bits (the camera frame: +x right, +y up, +z to the viewer);
* ``roughness``, when the mosaic has it: GGX alpha in 8 bits.

``viewer.html`` (beside them, :data:`VIEWER`) shows the pyramid on a canvas, loads only the
tiles the view needs at the level its zoom needs, and relights the painting with a light the
user moves: Lambert's diffuse term on the albedo plus the varnish's highlight, a GGX lobe
(Walter et al. 2007) of the roughness map's alpha (0.2 without one) and Schlick's Fresnel with
F0 = 0.04 (an index of 1.5), computed per pixel in the browser as OpenLIME does for RTI. Pixels
can only be read back from tiles of the page's own origin, so relighting needs the folder
served over http (``lightsim capture view DIR``); panning and zooming also work from a file.

References
----------
Martinez, K. and Cupitt, J. (2005). VIPS - a highly tuned image processing software
architecture. IEEE ICIP 2005, vol. 2, 574-577. doi:10.1109/ICIP.2005.1530120
Walter, B., Marschner, S. R., Li, H. and Torrance, K. E. (2007). Microfacet models for
refraction through rough surfaces. EGSR 2007, 195-206. doi:10.2312/EGWR/EGSR07/195-206
"""

from __future__ import annotations

import json
import shutil
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["TILE_SIZE", "VIEWER", "encode_layers", "serve", "write_deep_zoom",
           "write_image_pyramids"]

TILE_SIZE = 256
"""Deep Zoom tile side, pixels (no overlap between tiles)."""

VIEWER = "viewer.html"


def encode_layers(mosaic: dict) -> dict:
    """The mosaic's maps as 8-bit images: {name: (H, W, C) uint8}."""
    from lightsim.display import srgb_encode

    mask = np.asarray(mosaic["mask"], bool)
    albedo = np.nan_to_num(mosaic["albedo"])
    layers = {"albedo": np.dstack([np.round(srgb_encode(albedo) * 255),
                                   np.where(mask, 255, 0)]).astype(np.uint8)}
    if "normal" in mosaic:
        normal = np.where(mask[..., None], np.nan_to_num(mosaic["normal"]), [0.0, 0.0, 1.0])
        layers["normal"] = np.round((np.clip(normal, -1, 1) + 1) / 2 * 255).astype(np.uint8)
    if "roughness" in mosaic:
        alpha = np.clip(np.nan_to_num(mosaic["roughness"], nan=0.2), 0, 1)
        layers["roughness"] = np.round(alpha * 255).astype(np.uint8)[..., None]
    return layers


def write_deep_zoom(out_dir, mosaic: dict, pitch_mm: float | None = None,
                    title: str = "mosaic") -> Path:
    """Write ``out_dir/deepzoom/`` (a ``NAME.dzi`` and ``NAME_files/`` per layer of
    :func:`encode_layers`, and ``viewer.html``) atomically; returns the viewer's path."""
    import pyvips

    images = {}
    for name, pixels in encode_layers(mosaic).items():
        image = pyvips.Image.new_from_array(np.ascontiguousarray(pixels))
        images[name] = image.copy(interpretation="b-w" if pixels.shape[2] == 1 else "srgb")
    return write_image_pyramids(out_dir, images, pitch_mm, title)


def write_image_pyramids(out_dir, images: dict, pitch_mm: float | None, title: str) -> Path:
    """The Deep Zoom folder of 8-bit libvips ``images`` ({layer: image}, one size; they may be
    lazy pipelines, evaluated tile by tile as the pyramid is written): built in a temporary
    folder beside ``out_dir/deepzoom``, then swapped in."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    final = out / "deepzoom"
    staging = Path(tempfile.mkdtemp(prefix=".deepzoom.", dir=out))
    try:
        for name, image in images.items():
            image.dzsave(str(staging / name), suffix=".png", tile_size=TILE_SIZE, overlap=0,
                         depth="onepixel")
        first = next(iter(images.values()))
        w, h = first.width, first.height
        pyramid = {"width": w, "height": h, "tile_size": TILE_SIZE,
                   "max_level": int(np.ceil(np.log2(max(w, h)))), "pitch_mm": pitch_mm,
                   "layers": sorted(images), "title": title}
        template = resources.files("capture_pipeline.mosaic").joinpath(VIEWER).read_text(
            encoding="utf-8")
        (staging / VIEWER).write_text(template.replace("/*PYRAMID*/null", json.dumps(pyramid)),
                                      encoding="utf-8")
        previous = out / f".deepzoom.old.{staging.name}"
        if final.exists():
            final.rename(previous)
        staging.rename(final)
        shutil.rmtree(previous, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return final / VIEWER


def serve(folder, port: int = 8000, host: str = "127.0.0.1"):
    """An http server of ``folder`` (a ``ThreadingHTTPServer``; call ``serve_forever``)."""
    import functools
    from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

    class Quiet(SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    return ThreadingHTTPServer((host, port), functools.partial(Quiet, directory=str(folder)))
