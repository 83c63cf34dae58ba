"""The render output format: one OpenEXR file of absolute photometric channels.

Channels (float32, scanline, ZIP):

=======  ========================================================================
``X``    CIE 1931 2-degree X, cd/m^2 scale (683 * integral of xbar L)
``Y``    luminance, cd/m^2 (683 * integral of V L)
``Z``    CIE 1931 2-degree Z, same scale
``R``    linear Rec.709 / sRGB primaries, D65 white, same absolute scale (Y = luminance)
``G``
``B``
=======  ========================================================================

Renders also carry ``scotopic.Y`` (scotopic luminance, scotopic cd/m^2, 1700 lm/W with CIE 1951
V') and ``cone.L``, ``cone.M``, ``cone.S`` (Stockman-Sharpe 2-degree cone excitations, 683 lm/W
scale), computed from the spectra during rendering (:mod:`lightsim.mitsuba.film`), and, when the
scene has paintings, ``painting.id`` (1-based painting index per pixel, listed in the JSON) and
``painting.E`` (illuminance on the painted surface, lx) (:mod:`lightsim.paintings`).

The ``chromaticities`` attribute describes R, G, B (Rec.709 primaries, D65); ``whiteLuminance``
is 1.0 because RGB (1, 1, 1) is 1 cd/m^2. Provenance is stored as ``lightsim:*`` string
attributes, ``lightsim:provenance`` holding the whole record as JSON.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from lightsim.atomic import atomic_path

__all__ = ["REC709_CHROMATICITIES", "XYZ_TO_REC709", "VISION_EXTRA_CHANNELS", "xyz_to_rec709",
           "write_render_exr", "read_render_exr", "read_vision_exr", "provenance_of",
           "cone_excitations"]

REC709_CHROMATICITIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
"""Red, green, blue and white (x, y) of ITU-R BT.709 with D65."""

XYZ_TO_REC709 = np.array([
    [3.2409699419045226, -1.5373831775700939, -0.4986107602930034],
    [-0.9692436362808796, 1.8759675015077204, 0.0415550574071756],
    [0.0556300796969936, -0.2039769588889765, 1.0569715142428784],
])
"""XYZ to linear Rec.709 RGB (IEC 61966-2-1 primaries, D65 white from x, y = 0.3127, 0.3290)."""


def xyz_to_rec709(xyz: np.ndarray) -> np.ndarray:
    """(..., 3) XYZ to (..., 3) linear Rec.709 RGB, same scale."""
    return np.asarray(xyz) @ XYZ_TO_REC709.T


VISION_EXTRA_CHANNELS = ("scotopic.Y", "cone.L", "cone.M", "cone.S")
"""Optional channels after X, Y, Z (see :mod:`lightsim.mitsuba.film`)."""


def write_exr_file(exr, path) -> None:
    """``exr.write(path)``, its failures (a full disk, a file-size limit) as the OSError they
    are: the OpenEXR bindings raise them as RuntimeError."""
    import errno

    try:
        exr.write(str(path))
    except RuntimeError as error:
        raise OSError(errno.EIO, " ".join(str(error).split()), str(path)) from None


def write_render_exr(path: str | os.PathLike, xyz: np.ndarray, provenance: dict,
                     vision: np.ndarray | None = None, extra: dict | None = None) -> Path:
    """Write an absolute render atomically.

    Parameters
    ----------
    path : path-like
        Target ``.exr``; written through a temporary file and renamed.
    xyz : (H, W, 3) float
        CIE XYZ, cd/m^2.
    provenance : dict
        JSON-serialisable record (scene, variants, camera, spp, seed, variant, versions...).
    vision : (H, W, 4) float, optional
        Scotopic luminance (scotopic cd/m^2) and cone L, M, S excitations.
    extra : dict, optional
        More (H, W) channels by name (``painting.id``, ``painting.E``).
    """
    import OpenEXR

    xyz = np.asarray(xyz, dtype=np.float32)
    if xyz.ndim != 3 or xyz.shape[2] != 3:
        raise ValueError(f"xyz must be (H, W, 3), got {xyz.shape}")
    rgb = xyz_to_rec709(xyz).astype(np.float32)
    channels = {name: np.ascontiguousarray(data) for name, data in
                zip("XYZ", np.moveaxis(xyz, 2, 0))}
    channels.update({name: np.ascontiguousarray(data) for name, data in
                     zip("RGB", np.moveaxis(rgb, 2, 0))})
    if vision is not None:
        vision = np.asarray(vision, dtype=np.float32)
        channels.update({name: np.ascontiguousarray(vision[..., k])
                         for k, name in enumerate(VISION_EXTRA_CHANNELS)})
    for name, data in (extra or {}).items():
        channels[name] = np.ascontiguousarray(np.asarray(data, dtype=np.float32))
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "chromaticities": REC709_CHROMATICITIES, "whiteLuminance": 1.0,
              "lightsim:units": "cd/m^2",
              "lightsim:provenance": json.dumps(provenance, sort_keys=True)}
    for key, value in provenance.items():
        header[f"lightsim:{key}"] = value if isinstance(value, str) else json.dumps(value)
    with atomic_path(path) as tmp:
        write_exr_file(OpenEXR.File(header, channels), tmp)
    return Path(path)


def read_render_exr(path: str | os.PathLike) -> tuple[dict, dict]:
    """(channels ``{name: (H, W) float32}``, header) of a lightsim EXR."""
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as exr:
        channels = {name: np.array(channel.pixels) for name, channel in exr.channels().items()}
        header = dict(exr.header())
    return channels, header


def read_vision_exr(path: str | os.PathLike, required=("X", "Y", "Z", "scotopic.Y")):
    """(channels, header) of a lightsim render, checked for the vision channels.

    Raises
    ------
    lightsim.errors.SceneError
        Missing or unreadable file, or a missing required channel (names the file).
    """
    from lightsim.errors import SceneError

    path = Path(path)
    if not path.is_file():
        raise SceneError("no such file", file=str(path))
    try:
        channels, header = read_render_exr(path)
    except Exception as error:  # the OpenEXR bindings raise bare exceptions
        raise SceneError(f"not a readable EXR, damaged or cut short? (OpenEXR: {error})",
                         file=str(path)) from None
    missing = [c for c in required if c not in channels]
    if missing:
        raise SceneError(f"missing channel(s) {missing}; render the scene with lightsim render "
                         "(which writes the scotopic channel)", file=str(path))
    bad = int(sum(np.count_nonzero(~np.isfinite(channels[c])) for c in required))
    if bad:
        raise SceneError(f"{bad} values of {', '.join(required)} are NaN or infinite: the "
                         "render is corrupt; render it again", file=str(path))
    return channels, header


def provenance_of(header: dict) -> dict:
    """The provenance record a lightsim EXR carries (``lightsim:provenance``); {} if none."""
    return json.loads(header.get("lightsim:provenance", "{}") or "{}")


def cone_excitations(channels: dict) -> np.ndarray | None:
    """(H, W, 3) float64 of a render's ``cone.L``, ``cone.M``, ``cone.S``; None if absent."""
    if not all(f"cone.{c}" in channels for c in "LMS"):
        return None
    return np.stack([channels[f"cone.{c}"] for c in "LMS"], axis=2).astype(np.float64)
