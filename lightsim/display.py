"""Display images of absolute renders: exposure, a global tone curve, sRGB encoding.

This is a plain photographic rendering (Reinhard et al. 2002, the global operator with a white
point), not a model of night vision: the perceptual pipeline lives elsewhere. The exposure maps
the log-average luminance to the middle grey ``key``.

References
----------
Reinhard, E., Stark, M., Shirley, P. and Ferwerda, J. (2002). Photographic Tone Reproduction for
Digital Images. ACM Transactions on Graphics, 21(3), 267-276. doi:10.1145/566654.566575
"""

from __future__ import annotations

import json
import os

import numpy as np

from lightsim.atomic import atomic_path

__all__ = ["tonemap_reinhard2002", "srgb_decode", "srgb_encode", "write_display_png"]


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB transfer function on [0, 1] values."""
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """The inverse of :func:`srgb_encode`: IEC 61966-2-1 encoded [0, 1] values to linear."""
    encoded = np.asarray(encoded, dtype=np.float64)
    return np.where(encoded <= 0.04045, encoded / 12.92, ((encoded + 0.055) / 1.055) ** 2.4)


def tonemap_reinhard2002(rgb: np.ndarray, luminance: np.ndarray, key: float = 0.18,
                         exposure: float | None = None) -> tuple[np.ndarray, dict]:
    """Tone-map absolute linear RGB to display-referred [0, 1] linear RGB.

    Parameters
    ----------
    rgb : (H, W, 3) float, cd/m^2
    luminance : (H, W) float, cd/m^2
    key : float
        Middle grey the log-average luminance maps to.
    exposure : float, optional
        Fixed scale (1/(cd/m^2)); computed from the image when None.

    Returns
    -------
    (H, W, 3) float in [0, 1], and the parameters used.
    """
    positive = luminance[np.isfinite(luminance) & (luminance > 0)]
    if exposure is None:
        log_average = float(np.exp(np.mean(np.log(positive + 1e-9)))) if positive.size else 1.0
        exposure = key / max(log_average, 1e-12)
    scaled = luminance * exposure
    white = float(np.percentile(scaled, 99.5)) if scaled.size else 1.0
    white = max(white, 1e-6)
    mapped = scaled * (1.0 + scaled / white**2) / (1.0 + scaled)
    ratio = np.where(luminance > 0, mapped / np.maximum(luminance, 1e-30), 0.0)
    out = np.clip(rgb * ratio[..., None], 0.0, 1.0)
    return out, {"operator": "Reinhard 2002 global", "key": key, "exposure": exposure,
                 "white": white}


def write_display_png(path: str | os.PathLike, rgb: np.ndarray, luminance: np.ndarray,
                      exposure: float | None = None, metadata: dict | None = None) -> dict:
    """Write an 8-bit sRGB PNG of an absolute render atomically; returns the tone parameters."""
    from PIL import Image, PngImagePlugin

    mapped, params = tonemap_reinhard2002(rgb, luminance, exposure=exposure)
    pixels = np.round(srgb_encode(mapped) * 255.0).astype(np.uint8)
    info = PngImagePlugin.PngInfo()
    info.add_text("lightsim:tonemap", json.dumps(params, sort_keys=True))
    for key, value in (metadata or {}).items():
        info.add_text(f"lightsim:{key}", value if isinstance(value, str) else json.dumps(value))
    with atomic_path(path) as tmp:
        Image.fromarray(pixels, "RGB").save(tmp, format="PNG", pnginfo=info)
    return params
