"""``lightsim validate``: a real-time shader's image against the ground truth of the same scene.

The ground truth is rendered twice with the scene's camera and lights: direct light only
(``max_depth = 2``, what a real-time shader computes) and full global illumination (what the
room really does). The candidate is an image file (EXR in linear Rec.709 on the cd/m^2 scale,
or a PNG/TIFF/JPEG, linear or sRGB-encoded) or ``builtin``, the numpy reference shader
(:mod:`lightsim.validate.shader`) on the scene's own G-buffer. Against each ground truth the tool
writes a CIEDE2000 map, an HDR-FLIP map and a luminance-ratio map (EXR and PNG) and
``report.json`` with their statistics.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lightsim.errors import SceneError

__all__ = ["GROUND_TRUTHS", "ValidationSettings", "builtin_candidate", "load_candidate",
           "validate_scene"]

GROUND_TRUTHS = {"direct": 2, "full": 8}
"""Ground truths: name -> Mitsuba max_depth (2: emitter + one bounce = direct light)."""


@dataclass
class ValidationSettings:
    """Rendering settings of the ground truth and options of the comparison."""

    spp: int = 256
    resolution: tuple[int, int] | None = None
    seed: int = 0
    candidate_space: str = "linear"
    exposure_match: bool = False
    diffuse_model: str = "reference"


SUPERSAMPLING = 4
"""The built-in shader shades SUPERSAMPLING^2 G-buffer samples per pixel and box-filters them,
as the ground truth's box filter does (pixels on edges and highlights then agree)."""


def builtin_candidate(info, translation, width, height, diffuse_model="reference",
                      fresnel=True) -> np.ndarray:
    """The numpy reference shader's image of the scene, (H, W, 3) linear Rec.709, cd/m^2."""
    from lightsim.validate.gbuffer import render_gbuffer, scene_point_lights
    from lightsim.validate.shader import shade

    k = SUPERSAMPLING
    gbuffer = render_gbuffer(info, translation, width * k, height * k)
    lights = scene_point_lights(info)
    image = shade(gbuffer.position, gbuffer.normal, gbuffer.albedo, gbuffer.roughness,
                  gbuffer.ior, gbuffer.camera_position, lights, diffuse_model, fresnel,
                  gbuffer.metal_f0)
    image = np.where(np.isfinite(image), image, 0.0)
    return image.reshape(height, k, width, k, 3).mean(axis=(1, 3))


def load_candidate(path: Path, space: str) -> np.ndarray:
    """(H, W, 3) linear Rec.709 image from an EXR (R, G, B) or an 8/16-bit image file."""
    path = Path(path)
    if not path.is_file():
        raise SceneError("candidate image not found", file=str(path))
    if path.suffix.lower() == ".exr":
        from lightsim.exr import read_render_exr

        try:
            channels, _ = read_render_exr(path)
        except Exception as error:  # the OpenEXR bindings raise bare exceptions
            raise SceneError(f"candidate EXR cannot be read: {error}", file=str(path)) from None
        if not {"R", "G", "B"} <= set(channels):
            raise SceneError(f"candidate EXR needs R, G, B channels, has {sorted(channels)}",
                             file=str(path))
        image = np.stack([channels[c] for c in "RGB"], axis=2).astype(np.float64)
        if space == "srgb":
            raise SceneError("an EXR is linear; drop --candidate-space srgb", file=str(path))
        return image
    from PIL import Image

    try:
        with Image.open(path) as img:
            data = np.asarray(img.convert("RGB") if img.mode not in ("I;16", "RGB") else img)
    except Exception as error:
        raise SceneError(f"candidate image cannot be read: {error}", file=str(path)) from None
    scale = 65535.0 if data.dtype == np.uint16 else 255.0
    image = data.astype(np.float64) / scale
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    if space == "srgb":
        from lightsim.display import srgb_decode

        image = srgb_decode(image)
    return image[..., :3]


def _write_map(out: Path, name: str, values: np.ndarray, label: str, vmax: float | None):
    """A metric map as a one-channel EXR and a false-colour PNG with a colour bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import OpenEXR

    from lightsim.atomic import atomic_path
    from lightsim.exr import write_exr_file

    data = np.nan_to_num(values.astype(np.float32), nan=0.0)
    with atomic_path(out / f"{name}.exr") as tmp:
        write_exr_file(OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION,
                                     "type": OpenEXR.scanlineimage}, {"Y": data}), tmp)
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    shown = ax.imshow(values, cmap="magma", vmin=0, vmax=vmax)
    ax.set_axis_off()
    ax.set_title(label)
    fig.colorbar(shown, ax=ax, fraction=0.046)
    fig.tight_layout()
    with atomic_path(out / f"{name}.png", suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def _earlier_truth(folder, name: str, provenance: dict):
    """XYZ (H, W, 3) of ``folder/truth_NAME.exr`` if it was rendered with exactly
    ``provenance`` (scene and its inputs' digest, variants, camera, depth, spp, size, seed)."""
    from lightsim.exr import provenance_of, read_render_exr

    path = Path(folder) / f"truth_{name}.exr" if folder else None
    if path is None or not path.is_file():
        return None
    try:
        channels, header = read_render_exr(path)
    except Exception:               # damaged: render again
        return None
    if provenance_of(header) != provenance:
        return None
    return np.stack([channels[c] for c in "XYZ"], axis=-1).astype(np.float64)


def validate_scene(scene, candidate: str, out_dir, variants=None, camera=None,
                   settings: ValidationSettings | None = None, force: bool = False,
                   progress: bool = False, truths_from=None) -> dict:
    """Compare a candidate image with the direct-only and the full ground truth.

    Returns the report (also written to ``out_dir/report.json``). ``truths_from``: an earlier
    validation's folder whose ground truths are reused where they were rendered from the same
    inputs with the same settings (another candidate of the same view).

    Raises
    ------
    SceneError
        Unreadable candidate, a candidate of another size, or no pixel that both images cover.
    OutputExistsError
        ``report.json`` or a ground truth exists and ``force`` is False (the outputs are
        written as one set, :class:`lightsim.output.OutputSet`).
    """
    from lightsim.exr import write_render_exr, xyz_to_rec709
    from lightsim.render import RenderSettings, input_digest, render_xyz
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from lightsim.validate import metrics

    from lightsim.output import OutputSet

    settings = settings or ValidationSettings()
    output = OutputSet(out_dir, ["report.json"] + [f"truth_{n}.exr" for n in GROUND_TRUTHS],
                       force)
    info = open_stage(scene, variants)
    translation = translate_stage(info, camera)
    width, height = settings.resolution or translation.camera.default_resolution()
    if candidate == "builtin":
        image = builtin_candidate(info, translation, width, height, settings.diffuse_model)
    else:
        image = load_candidate(Path(candidate), settings.candidate_space)
        if image.shape[:2] != (height, width):
            raise SceneError(f"candidate is {image.shape[1]}x{image.shape[0]} but the ground "
                             f"truth is {width}x{height}; render the candidate at that size or "
                             "pass --resolution", file=str(candidate))
    with output as out:
        report = {"scene": str(scene), "variants": dict(variants or {}),
                  "camera": translation.camera.prim_path, "candidate": str(candidate),
                  "candidate_space": settings.candidate_space, "resolution": [width, height],
                  "spp": settings.spp, "white_percentile": metrics.WHITE_PERCENTILE,
                  "ground_truths": {}}
        if candidate == "builtin":
            report["builtin_diffuse_model"] = settings.diffuse_model
        for name, depth in GROUND_TRUTHS.items():
            provenance = {"scene": str(scene), "inputs": input_digest(scene, info),
                          "variants": dict(variants or {}),
                          "camera": translation.camera.prim_path, "max_depth": depth,
                          "spp": settings.spp, "resolution": [width, height],
                          "seed": settings.seed}
            xyz = _earlier_truth(truths_from, name, provenance)
            if xyz is None:
                xyz, _ = render_xyz(scene, variants, camera, RenderSettings(
                    spp=settings.spp, resolution=(width, height), seed=settings.seed,
                    max_depth=depth, rfilter="box"), progress=progress)
            truth = xyz_to_rec709(xyz)
            write_render_exr(out / f"truth_{name}.exr", xyz, provenance)
            valid = np.isfinite(image).all(axis=2) & (metrics.luminance(truth) > 0)
            covered = valid & (metrics.luminance(image) > 0)
            if not covered.any():
                raise SceneError("the candidate and the ground truth share no lit pixel (an empty "
                                 "or misaligned candidate?)", file=str(candidate))
            scale = metrics.exposure_match(image, truth, valid) if settings.exposure_match else 1.0
            test = image * scale
            white = float(np.percentile(xyz[..., 1][valid], metrics.WHITE_PERCENTILE))
            de = metrics.delta_e2000_map(test, truth, white)
            flip, flip_mean = metrics.flip_map(np.where(valid[..., None], test, 0.0),
                                               np.where(valid[..., None], truth, 0.0))
            ratio = metrics.luminance_ratio_map(test, truth)
            _write_map(out, f"{name}_de2000", np.where(valid, de, np.nan),
                       f"CIEDE2000 vs {name} ground truth", vmax=10.0)
            _write_map(out, f"{name}_flip", flip, f"HDR-FLIP vs {name} ground truth", vmax=1.0)
            _write_map(out, f"{name}_luminance_ratio", ratio, f"luminance ratio vs {name}",
                       vmax=2.0)
            report["ground_truths"][name] = {
                "max_depth": depth, "exposure_scale": scale, "white_luminance_cd_m2": white,
                "delta_e2000": metrics.summarise(de, valid), "hdr_flip_mean": flip_mean,
                "luminance_ratio": metrics.summarise(ratio, valid),
                "mean_luminance_cd_m2": {
                    "truth": float(metrics.luminance(truth)[valid].mean()),
                    "candidate": float(metrics.luminance(test)[valid].mean())},
            }
        if candidate == "builtin":
            from lightsim.exr import XYZ_TO_REC709

            write_render_exr(out / "candidate_builtin.exr", image @ np.linalg.inv(XYZ_TO_REC709).T,
                             {"shader": "lightsim numpy reference", "diffuse_model":
                              settings.diffuse_model})
        from lightsim.atomic import write_text_atomic

        write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report
