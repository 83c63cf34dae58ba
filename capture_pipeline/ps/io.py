"""``lightsim capture ps``: a DiLiGenT-layout folder or a rig manifest to the painting's maps.

One route for every solver (:data:`SOLVERS`): :mod:`.tiled` streams the frames by bands of rows
(one band when they fit the memory budget) and writes the maps through the map contract
(:func:`write_ps_maps`) with one report schema. The in-memory route it replaced had the nearby
solver refine the surface by integration and re-fit the lobe three times over the whole map:
on a 512 x 384 synthetic panel it took 355 s and 2.4 GiB for 2.4 deg mean normal error, the
bands take 12 s and 0.42 GiB for 0.96 deg (the README's photometric-stereo section).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["DEFAULT_ALPHA", "SOLVERS", "layout_pitch_mm", "run_photometric_stereo",
           "write_ps_maps"]


FLAT_FIELD_MODES = ("radiometric", "bias")
SOLVERS = {"ls": "least squares, distant lights (Woodham 1980)",
           "robust": "trimmed least squares (shadows and highlights rejected), distant lights",
           "near": "nearby LEDs (Queau et al. 2018) with a GGX varnish lobe"}
"""The photometric-stereo solvers, each run by :mod:`.tiled` with a numpy or fused backend."""
LOBE_ALTERNATIONS = 3
"""Lobe fit / highlight removal / nearby re-estimation rounds of ``--method near``."""
DEFAULT_ALPHA = 0.2
"""GGX alpha written as the roughness map where no lobe is fitted (distant-light methods): an
assumed satin varnish, said so in the report, so that every method's maps make an asset."""


def layout_pitch_mm(layout: dict) -> float | None:
    """The pixel pitch on the painting (mm) of a rig manifest's camera; None for a DiLiGenT
    folder, which does not say."""
    if "camera" not in layout:
        return None
    from capture_pipeline.ps.manifest import pixel_size_mm

    return pixel_size_mm(layout)


def write_ps_maps(out: Path, maps: dict, mask, pitch_mm, cluster_alpha=None,
                  labels=None, varnish: dict | None = None) -> dict:
    """Write the stage's maps through the map contract; returns the report's ``maps`` entry.

    ``maps`` holds the (H, W[, 3]) float32 ``albedo``, ``normals``, ``residual`` and, with a
    fitted lobe, ``reflection`` (observed minus Lambertian, mean over the frames); each is
    taken out of the dict as it is written, the small ones first, so that a 100 MP run holds
    only what is still to be written (the albedo's EXR, written while every map was held,
    made the 6.26 GiB peak of ``near`` at 100 MP). ``cluster_alpha`` (materials,) and
    ``labels`` (H, W, 0-based) give the fitted GGX roughness per pixel (``DEFAULT_ALPHA``
    without them). ``varnish`` (the coat's transmission at the capture's lights,
    :mod:`.varnish`) goes into the albedo's metadata, so that the asset can take the base
    under the varnish from it wherever the albedo goes.
    """
    from capture_pipeline.maps import write_map

    zero = np.float32(0.0)          # float32 temporaries: these maps can be 100 MP
    fitted = cluster_alpha is not None
    written = [write_map(out, "mask", mask, pitch_mm=pitch_mm),
               write_map(out, "residual", np.where(mask, maps.pop("residual"), zero),
                         pitch_mm=pitch_mm)]
    written.append(write_map(out, "roughness", np.where(
        mask, cluster_alpha[labels] if fitted else np.float32(DEFAULT_ALPHA), zero),
        pitch_mm=pitch_mm, fitted=fitted))
    if fitted:
        written.append(write_map(out, "materials", np.where(mask, labels + 1, 0),
                                 pitch_mm=pitch_mm))
    if "reflection" in maps:
        written.append(write_map(out, "specular", maps.pop("reflection"), pitch_mm=pitch_mm))
    under = {} if varnish is None else {"varnish": {key: varnish[key] for key in
                                                    ("ior", "alpha", "transmission")}}
    written.append(write_map(out, "albedo", maps.pop("albedo"), pitch_mm=pitch_mm, **under))
    written.append(write_map(out, "normal", maps.pop("normals"), pitch_mm=pitch_mm))
    order = ["albedo", "normal", "mask", "residual", "roughness", "materials", "specular"]
    names = sorted((meta["map"] for meta in written), key=order.index)
    return {"written": names, "pixel_pitch_mm": pitch_mm,
            "roughness": "fitted GGX lobe" if fitted else
            f"assumed: GGX alpha {DEFAULT_ALPHA} everywhere (no lobe fitted by this method)"}


def run_photometric_stereo(dataset, out_dir, method: str = "ls", force: bool = False,
                           flat=None, flat_mode: str = "radiometric", ior: float = 1.55,
                           memory="6GB", progress: bool = False, materials: int = 1) -> dict:
    """Estimate and write the stage's maps (:func:`write_ps_maps`: albedo, normal, mask,
    residual, roughness [, specular, materials]) and ``report.json``; returns the report.

    ``dataset`` is a DiLiGenT-layout folder or a rig manifest (:mod:`.manifest`); ``method``
    is one of :data:`capture_pipeline.ps.METHODS` or "near" (nearby LEDs, manifest only).
    ``flat`` is a folder of flat-target frames, one per light (see
    :mod:`capture_pipeline.ps.flatfield`): ``flat_mode`` "radiometric" divides the images by
    them (with "near": corrects what the LED model leaves out), "bias" removes the normal-bias
    field measured on them. With "near", a GGX lobe of a varnish of index ``ior`` is fitted
    too (:mod:`.specular`), one lobe per material when ``materials`` > 1 (:mod:`.materials`).

    There is one route: the frames are streamed and solved by bands of rows as tall as
    ``memory`` (bytes, or "6GB") allows, one band when they fit, with resume
    (:mod:`.tiled`)."""
    from capture_pipeline.ps import tiled
    from capture_pipeline.ps.dataset import diligent_layout
    from capture_pipeline.ps.manifest import MANIFEST_SUFFIXES, manifest_layout

    if flat_mode not in FLAT_FIELD_MODES:
        raise ValueError(f"flat-field mode {flat_mode!r}: choose one of {FLAT_FIELD_MODES}")
    if method not in SOLVERS:
        raise ValueError(f"unknown photometric-stereo method {method!r}: choose one of "
                         f"{sorted(SOLVERS)}")
    out = Path(out_dir)
    is_manifest = Path(dataset).suffix.lower() in MANIFEST_SUFFIXES
    if method == "near" and not is_manifest:
        raise ValueError(f"{dataset}: --method near needs a rig manifest (.json/.yaml) with LED "
                         "positions; a DiLiGenT folder has distant lights only")
    budget = tiled.parse_memory(memory)
    layout = manifest_layout(dataset) if is_manifest else diligent_layout(dataset)
    return tiled.run_tiled({**layout, "layout": layout}, out, method, budget, flat, flat_mode,
                           force, progress, ior=ior, materials=materials)
