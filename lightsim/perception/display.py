"""Encoding perceived images for a display (sRGB or Display P3) and writing them with their
model parameters (PNG text chunks and a sidecar JSON)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["DISPLAYS", "SHOULDER_WHITE", "shoulder", "displayed_xyz", "encode_display",
           "STABLE_RELATIVE_ERROR", "SMALL_HIGHLIGHT_PX", "denoised_for_display", "visitor_display", "tonemap_exr"]


def _matrix(name: str) -> np.ndarray:
    import colour

    return np.asarray(colour.RGB_COLOURSPACES[name].matrix_XYZ_to_RGB)


DISPLAYS = {"srgb": "sRGB", "p3": "Display P3"}
"""Display name -> colour-science colourspace (both use the sRGB transfer function)."""


SHOULDER_WHITE = 4.0
"""Display-relative luminance that the highlight shoulder maps to the display's peak."""


def shoulder(display_xyz: np.ndarray, white: float = SHOULDER_WHITE) -> np.ndarray:
    """Compress highlights above the display's range with the extended Reinhard (2002) curve
    on luminance, ``y (1 + y / w^2) / (1 + y)``: below 0.1 of the peak it changes values by less
    than 10 %, so dim scenes keep their absolute darkness."""
    y = np.clip(display_xyz[..., 1], 0.0, None)
    mapped = y * (1.0 + y / white**2) / (1.0 + y)
    ratio = np.where(y > 0, mapped / np.maximum(y, 1e-30), 0.0)
    return display_xyz * ratio[..., None]


def _displayed_rgb(display_xyz: np.ndarray, display: str) -> np.ndarray:
    if display not in DISPLAYS:
        raise ValueError(f"--display {display!r}: choose one of {sorted(DISPLAYS)}")
    rgb = np.clip(np.asarray(shoulder(display_xyz)) @ _matrix(DISPLAYS[display]).T, 0.0, None)
    # A colour beyond the peak is scaled down to it whole, not clipped channel by channel,
    # which would turn a candle flame white.
    peak = rgb.max(axis=-1, keepdims=True)
    return rgb / np.maximum(peak, 1.0)


def displayed_xyz(display_xyz: np.ndarray, display: str = "srgb") -> np.ndarray:
    """(..., 3) XYZ the display shows for display-relative XYZ (1 = peak white): the highlight
    shoulder, negative primaries cut, colours beyond the peak scaled down keeping their hue."""
    rgb = _displayed_rgb(display_xyz, display)
    return rgb @ np.linalg.inv(_matrix(DISPLAYS[display])).T


def encode_display(display_xyz: np.ndarray, display: str = "srgb") -> np.ndarray:
    """(H, W, 3) uint8 of display-relative XYZ (1 = display peak white)."""
    from lightsim.display import srgb_encode

    rgb = _displayed_rgb(display_xyz, display)
    return np.round(srgb_encode(rgb) * 255.0).astype(np.uint8)


STABLE_RELATIVE_ERROR = 0.3
"""A pixel above the display's peak whose relative standard error is below this is a highlight
(a flame, its reflection, the sun) and is shown as rendered; above it, a firefly."""
SMALL_HIGHLIGHT_PX = 64
"""Highlights of at most this many pixels are kept as rendered; larger ones (the sky in a
window, a sunlit patch) are denoised like the rest."""


def denoised_for_display(xyz, scotopic, display_xyz, stderr=None, guides=(None, None),
                         segments=None):
    """(xyz, scotopic, what was done) denoised for display (:mod:`lightsim.perception.denoise`).

    Small groups of pixels (``SMALL_HIGHLIGHT_PX``) that ``display_xyz`` (the same render
    through a visitor model) shows at the peak are kept as rendered when they are stable
    highlights (relative standard error of ``stderr``, the render's ``Y.stderr``, below
    ``STABLE_RELATIVE_ERROR``); fireflies are not. Each of ``segments`` (the render's
    ``painting.id``) keeps the render's mean luminance.
    """
    from scipy.ndimage import label

    from lightsim.perception.denoise import denoise_view

    saturated = np.asarray(display_xyz)[..., 1] >= SHOULDER_WHITE
    groups, _ = label(saturated)
    sizes = np.bincount(groups.ravel())
    keep = saturated & (sizes[groups] <= SMALL_HIGHLIGHT_PX)
    if stderr is not None:
        luminance = np.maximum(np.asarray(xyz)[..., 1], 1e-12)
        keep &= np.asarray(stderr) / luminance < STABLE_RELATIVE_ERROR
    return denoise_view(xyz, scotopic, *guides, keep=keep, segments=segments)


def visitor_display(xyz, scotopic, model, adaptation, cones=None, stderr=None,
                    guides=(None, None), denoise: bool = True,
                    segments=None) -> tuple[np.ndarray, dict]:
    """``perceive`` of a render for display, denoised unless ``denoise`` is False
    (:func:`denoised_for_display`; ``stderr``, ``guides`` and ``segments`` are the render's
    ``Y.stderr``, (albedo, normal) and ``painting.id``)."""
    from lightsim.perception.models import perceive

    display, parameters = perceive(xyz, scotopic, model, adaptation, cones)
    done = None
    if denoise:
        xyz, scotopic, done = denoised_for_display(xyz, scotopic, display, stderr, guides,
                                                   segments)
        display, parameters = perceive(xyz, scotopic, model, adaptation, cones)
    parameters["denoised"] = done
    return display, parameters


def _acuity(display_xyz, header, parameters, path):
    from lightsim.errors import SceneError
    from lightsim.perception.acuity import acuity_blur, resolvable_frequency_cpd

    fov = header.get("lightsim:fov_x_deg")
    if fov is None:
        raise SceneError("--acuity needs the render's field of view (lightsim:fov_x_deg); "
                         "render it again with this lightsim", file=str(path))
    adapting = parameters.get("mesopic_adaptation_cd_m2",
                              parameters["adaptation"]["photopic_cd_m2"])
    if parameters["model"] == "scotopic":
        from abacus.photometry import V_PRIME_555

        adapting = parameters["adaptation"]["scotopic_cd_m2"] * V_PRIME_555
    ppd = display_xyz.shape[1] / float(fov)
    blurred, sigma = acuity_blur(display_xyz, adapting, ppd)
    return blurred, {"resolvable_cpd": resolvable_frequency_cpd(adapting),
                     "pixels_per_degree": ppd, "sigma_px": sigma}


def tonemap_exr(exr_path, out_png, model: str = "auto", adaptation_cd_m2: float | None = None,
                region: str = "centre", display: str = "srgb", acuity: bool = False,
                denoise: bool = True, force: bool = False) -> dict:
    """Tone-map a lightsim EXR to a PNG and ``OUT.json``; returns the parameters.

    The adaptation is measured on the EXR as rendered; with ``denoise`` the image shown is
    denoised first (:mod:`lightsim.perception.denoise`). The two files are written as a set
    (:class:`lightsim.output.OutputSet`); existing ones are replaced only with ``force``, and
    never the render's own PNG and JSON (its provenance).

    Raises
    ------
    lightsim.errors.SceneError
        The EXR lacks the X, Y, Z or scotopic.Y channels (render it with lightsim), or ``out_png``
        would replace the render's own files.
    lightsim.errors.OutputExistsError
        The PNG or its JSON exists and ``force`` is False.
    """
    from PIL import Image, PngImagePlugin

    from lightsim.atomic import write_text_atomic
    from lightsim.errors import SceneError
    from lightsim.exr import cone_excitations, provenance_of, read_vision_exr
    from lightsim.output import OutputSet
    from lightsim.perception.denoise import guides_of
    from lightsim.perception.models import estimate_adaptation

    path = Path(exr_path)
    out_png = Path(out_png)
    if out_png.with_suffix("").resolve() == path.with_suffix("").resolve():
        raise SceneError(f"--out {out_png} would replace the render's own PNG and JSON (its "
                         "provenance); give another name, e.g. visitor.png", file=str(path))
    output = OutputSet(out_png.parent, [out_png.name, out_png.with_suffix(".json").name], force)
    channels, header = read_vision_exr(path)
    xyz = np.stack([channels[c] for c in "XYZ"], axis=2).astype(np.float64)
    scotopic = channels["scotopic.Y"].astype(np.float64)
    try:
        adaptation = estimate_adaptation(xyz, scotopic, region, adaptation_cd_m2,
                                         channels.get("painting.id"),
                                         white_xy=provenance_of(header).get("illuminant_xy"))
        display_xyz, parameters = visitor_display(xyz, scotopic, model, adaptation,
                                                  cone_excitations(channels),
                                                  channels.get("Y.stderr"), guides_of(channels),
                                                  denoise, channels.get("painting.id"))
        if acuity:
            display_xyz, parameters["acuity"] = _acuity(display_xyz, header, parameters, path)
        pixels = encode_display(display_xyz, display)
    except ValueError as error:
        raise SceneError(str(error), file=str(path)) from None
    parameters.update({"display": display, "input": str(path)})
    info = PngImagePlugin.PngInfo()
    info.add_text("lightsim:perception", json.dumps(parameters, sort_keys=True))
    with output as stage:
        Image.fromarray(pixels, "RGB").save(stage / out_png.name, format="PNG", pnginfo=info)
        write_text_atomic(stage / out_png.with_suffix(".json").name,
                          json.dumps(parameters, indent=2) + "\n")
    return parameters
