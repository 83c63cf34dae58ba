"""Where the paintings are in a render, and the illuminance they receive.

Two extra products of ``lightsim render`` that comparison sheets need without rendering again:

* ``painting.id``: per pixel, 1-based index of the painting whose painted surface the pixel sees
  (0 elsewhere), from Mitsuba's ``shape_index`` AOV at pixel centres;
* ``painting.E``: illuminance on that surface in lux, ``E = pi L`` of a probe render in which the
  painted surfaces are white Lambertian (everything else, light and room included, unchanged).
"""

from __future__ import annotations

import logging

import numpy as np

__all__ = ["painting_ids", "painting_illuminance"]

LOGGER = logging.getLogger(__name__)


def painting_ids(info, translation, width: int, height: int) -> tuple[np.ndarray, list]:
    """((H, W) float32 painting index, [{"id", "prim", "title"}])."""
    import drjit as dr

    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.translate import painting_of, sensor_dict

    mi, choice = mitsuba()
    if not choice.variant.startswith("llvm_"):
        # shape_index is a drjit pointer registry id, which scalar variants do not expose.
        LOGGER.warning("painting.id / painting.E need an llvm variant; not written with %s",
                       choice.variant)
        return np.zeros((height, width), dtype=np.float32), []
    scene_dict = dict(translation.scene)
    scene_dict["integrator"] = {"type": "aov", "aovs": "s:shape_index"}
    scene_dict["sensor"] = sensor_dict(
        translation.camera, width, height, 1, "box",
        film={"type": "hdrfilm", "width": int(width), "height": int(height),
              "pixel_format": "luminance", "rfilter": {"type": "box"}})
    scene_dict["sensor"]["sampler"] = {"type": "stratified", "sample_count": 1, "jitter": False}
    scene = mi.load_dict(scene_dict)
    index = np.rint(np.array(mi.render(scene, spp=1))[..., 0]).astype(int)
    registry = dict(zip(np.array(dr.reinterpret_array(mi.UInt32, scene.shapes_dr())).tolist(),
                        scene.shapes()))
    paintings: dict[str, int] = {}
    ids = np.zeros(index.shape, dtype=np.float32)
    for value in np.unique(index):
        shape = registry.get(int(value))
        if shape is None:
            continue
        prim = info.stage.GetPrimAtPath(shape.id().split(":", 1)[-1])
        painting = painting_of(prim) if prim else None
        if painting is not None:
            ids[index == value] = paintings.setdefault(painting, len(paintings) + 1)
    listing = []
    for path, number in paintings.items():
        title = info.stage.GetPrimAtPath(path).GetAttribute("lightsim:title")
        listing.append({"id": number, "prim": path,
                        "title": str(title.Get()) if title and title.HasValue() else path})
    return ids, listing


def painting_illuminance(scene_path, variants, camera, settings, ids: np.ndarray,
                         spp: int = 16) -> np.ndarray:
    """((H, W) float32 lux on the painted surfaces (0 elsewhere), chromaticity xy of the light
    they receive or None), from a white probe render of ``spp`` samples per pixel: the white
    surface's colour is the colour of the light on the painting, interreflections included."""
    from lightsim.errors import SceneError
    from lightsim.mitsuba import spectra
    from lightsim.mitsuba.interior import assemble
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import sensor_dict, translate_stage

    mi, _ = mitsuba()
    info = open_stage(scene_path, variants)
    translation = translate_stage(info, camera, white_paintings=True,
                                  emitter_scales=settings.emitter_scales)
    height, width = ids.shape
    scene_dict, integrator = assemble(translation.scene, translation.portals,
                                      settings.max_depth, settings.rr_depth,
                                      settings.rr_threshold)
    scene_dict["sensor"] = sensor_dict(translation.camera, width, height, 1, "box")
    try:
        scene = mi.load_dict(scene_dict)
    except RuntimeError as error:
        raise SceneError(f"Mitsuba rejected the probe scene: {error}") from None
    image = np.array(mi.render(scene, seed=int(settings.seed) + 7919, spp=int(spp),
                               integrator=integrator))
    luminance = image[..., 1] * spectra.LUMINANCE_PER_FILM_Y
    seen = ids > 0
    white = image[seen][:, :3].sum(axis=0) if seen.any() else np.zeros(3)
    white_xy = (tuple(float(c) for c in white[:2] / white.sum()) if white.sum() > 0 else None)
    return np.where(seen, np.pi * luminance, 0.0).astype(np.float32), white_xy
