"""The painting map contract: which maps the capture stages exchange, and how they are stored.

Every stage writes and reads its maps through :func:`write_map` and :func:`read_map`, so a map
always says what it is. Each file carries, in its own metadata (an EXR header string attribute
or a PNG ``tEXt`` chunk, both named ``lightsim:map``, holding JSON), the map's name, units,
pixel pitch and frame:

``{"schema": 1, "map": "depth", "units": "mm", "pixel_pitch_mm": 0.043, "frame": "...",
"size": [W, H]}``

=============  ==========================  ===================  ==================================
map            EXR channels                units                PNG companion / encoding
=============  ==========================  ===================  ==================================
``albedo``     R, G, B                     reflectance          (none; sRGB 8/16-bit when foreign)
``normal``     nx, ny, nz                  unit vector          ``normal.png``: (n + 1) / 2 * 65535
``depth``      Z (NaN: not integrated)     mm, px or relative   (none)
``mask``       (PNG only)                  boolean              ``mask.png``: 255 inside, 0 out
``roughness``  Y                           GGX alpha            (none)
``specular``   Y                           reflectance          (none)
``residual``   Y                           image units          (none)
``materials``  (PNG only)                  label                ``materials.png``: 1.. inside, 0
=============  ==========================  ===================  ==================================

Frame (:data:`FRAME`): image rows run down the painting, columns to the right; normals and
depth are in the camera frame, x to the right, y up the painting, z towards the viewer.

Depth units: ``mm`` when the pixel pitch is known, ``px`` (heights in pixel widths) when it is
not, ``relative`` for a perspective integration without a metric prior (median depth 1). A
consumer that needs millimetres converts ``px`` with the pitch it knows, and refuses
``relative`` or undeclared depth: it never reads pixels as millimetres.

Photometric stereo's albedo also says what varnish its light came through: ``"varnish":
{"ior", "alpha", "transmission"}``, the coat's transmission at the capture's lights
(:mod:`capture_pipeline.ps.varnish`), which the asset divides out for lightsim's renderer.

Files written by other tools (no ``lightsim:map`` metadata, e.g. the DiLiGenT PNGs) are read
with the map's default units and an ``"assumed": true`` entry, except depth, whose units must
be declared.
"""

from __future__ import annotations

import json
import shutil
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["FRAME", "MAPS", "MapError", "MapSpec", "SCHEMA", "find_map", "map_metadata",
           "read_map", "write_map"]

SCHEMA = 1
KEY = "lightsim:map"
FRAME = ("image rows down the painting, columns to the right; normals and depth in the camera "
         "frame: x right, y up the painting, z towards the viewer")


class MapError(ValueError):
    """A map that is missing, unreadable, or of the wrong kind, units, pitch or size; the
    message names the file."""


@dataclass(frozen=True)
class MapSpec:
    """One map of the contract: its EXR channels (empty: PNG only), what it holds, the units it
    may be in (the first is the default) and its PNG encoding (``None``: no PNG is written)."""

    channels: tuple[str, ...]
    quantity: str
    units: tuple[str, ...]
    png: str | None = None
    keeps_nan: bool = False


MAPS = {
    "albedo": MapSpec(("R", "G", "B"), "diffuse albedo, linear camera RGB", ("reflectance",)),
    "normal": MapSpec(("nx", "ny", "nz"), "unit surface normal", ("unit vector",), "normal16"),
    "depth": MapSpec(("Z",), "height towards the viewer", ("mm", "px", "relative"),
                     keeps_nan=True),
    "mask": MapSpec((), "inside the painting", ("boolean",), "mask8"),
    "roughness": MapSpec(("Y",), "GGX alpha of the varnish lobe", ("GGX alpha",)),
    "specular": MapSpec(("Y",), "observed minus Lambertian, mean over the frames",
                        ("reflectance",)),
    "residual": MapSpec(("Y",), "per-pixel RMS re-rendering error", ("image units",)),
    "materials": MapSpec((), "material label (0 outside)", ("label",), "labels8"),
}
"""The painting map set, by name."""

_FOREIGN_CHANNELS = {3: (("R", "G", "B"), ("X", "Y", "Z")), 1: (("Y",), ("Z",), ("R",))}


def map_metadata(name: str, shape, units: str | None = None, pitch_mm: float | None = None,
                 **extra) -> dict:
    """The metadata a map of ``name`` and (H, W, ...) ``shape`` carries."""
    spec = _spec(name)
    units = spec.units[0] if units is None else units
    if units not in spec.units:
        raise ValueError(f"{name} map: units {units!r} are not one of {spec.units}")
    if pitch_mm is not None and not (np.isfinite(pitch_mm) and pitch_mm > 0):
        raise ValueError(f"{name} map: pixel pitch {pitch_mm!r} mm must be positive and finite")
    return {"schema": SCHEMA, "map": name, "units": units,
            "pixel_pitch_mm": None if pitch_mm is None else float(pitch_mm), "frame": FRAME,
            "size": [int(shape[1]), int(shape[0])], **extra}


def _spec(name: str) -> MapSpec:
    if name not in MAPS:
        raise ValueError(f"unknown map {name!r}: the contract has {sorted(MAPS)}")
    return MAPS[name]


def write_map(folder, name: str, values: np.ndarray, units: str | None = None,
              pitch_mm: float | None = None, **extra) -> dict:
    """Write map ``name`` of (H, W) or (H, W, C) ``values`` into ``folder`` (its EXR, and its
    PNG where the contract has one), atomically, with its metadata; returns the metadata.
    NaN is written as 0 in the EXR (the mask says where the map is defined), except in depth,
    where NaN marks the pixels the integration did not reach."""
    spec = _spec(name)
    values = np.asarray(values)
    meta = map_metadata(name, values.shape, units, pitch_mm, **extra)
    folder = Path(folder)
    if spec.channels:
        planes = [values] if values.ndim == 2 else [values[..., c] for c in range(values.shape[2])]
        if len(planes) != len(spec.channels):
            raise ValueError(f"{name} map: {len(planes)} channels given, the contract has "
                             f"{spec.channels}")
        _write_exr(folder / f"{name}.exr", dict(zip(spec.channels, planes)), meta,
                   spec.keeps_nan)
    if spec.png is not None:
        _write_png(folder / f"{name}.png", _PNG_ENCODE[spec.png](values), meta)
    return meta


def find_map(folder, name: str) -> Path | None:
    """The file that holds map ``name`` in ``folder``: its EXR, else its PNG (or TIFF)."""
    for suffix in (".exr", ".png", ".tif", ".tiff"):
        path = Path(folder) / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def read_map(source, name: str, shape=None, units=None, pitch_mm: float | None = None,
             against: str = "the other maps", dtype=np.float64) -> tuple[np.ndarray, dict]:
    """Read map ``name`` from a file or a folder; returns (values, metadata).

    Parameters
    ----------
    source : path-like
        The map's file, or a folder holding ``NAME.exr`` or ``NAME.png``.
    name : str
        A key of :data:`MAPS`.
    shape : (H, W), optional
        Refuse a map of another size (``against`` names what it must match).
    units : str or tuple of str, optional
        Refuse a map in other units.
    pitch_mm : float, optional
        Refuse a map whose declared pitch differs from this by more than 1 %.
    dtype : numpy float type
        Of the values read from an EXR (float32 halves the memory of a 100 MP map).

    Returns
    -------
    values : (H, W) or (H, W, C) float64 or ``dtype`` (bool for masks, int for labels)
    metadata : dict
        As written by :func:`write_map`; ``"assumed": true`` for a foreign file.

    Raises
    ------
    MapError
        Missing or unreadable file, another map, wrong units, pitch or size.
    """
    spec = _spec(name)
    path = Path(source)
    if path.is_dir():
        found = find_map(path, name)
        if found is None:
            raise MapError(f"{path}: no {name}.exr or {name}.png")
        path = found
    if not path.is_file():
        raise MapError(f"{path}: no such file (the {name} map)")
    values, meta = (_read_exr(path, name, spec, dtype) if path.suffix.lower() == ".exr"
                    else _read_png(path, name, spec))
    if meta is None:
        if name == "depth":
            raise MapError(f"{path}: the depth map declares no units (written by another "
                           "tool?); write it with capture_pipeline.maps.write_map, or re-run "
                           "`lightsim capture integrate`")
        meta = {**map_metadata(name, values.shape), "assumed": True}
    elif meta.get("map") != name:
        raise MapError(f"{path}: holds the {meta.get('map')!r} map, not {name!r}")
    accepted = (units,) if isinstance(units, str) else units
    if accepted is not None and meta["units"] not in accepted:
        raise MapError(f"{path}: the {name} map is in {meta['units']!r}, expected "
                       f"{' or '.join(map(repr, accepted))}")
    if shape is not None and values.shape[:2] != tuple(shape)[:2]:
        raise MapError(f"{path}: the {name} map is {values.shape[1]}x{values.shape[0]}, "
                       f"{against} {shape[1]}x{shape[0]}")
    declared = meta.get("pixel_pitch_mm")
    if pitch_mm is not None and declared is not None and abs(declared / pitch_mm - 1) > 0.01:
        raise MapError(f"{path}: the {name} map's pixel pitch is {declared:g} mm, expected "
                       f"{pitch_mm:g} mm (another capture, or the painting's size is wrong)")
    return values, meta


def _write_exr(path: Path, channels: dict, meta: dict, keeps_nan: bool) -> None:
    import OpenEXR

    from lightsim.atomic import atomic_path
    from lightsim.exr import write_exr_file

    def float32(values):            # one copy per channel (these maps can be 100 MP)
        copy = np.array(values, dtype=np.float32, order="C")
        return copy if keeps_nan else np.nan_to_num(copy, copy=False)

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              KEY: json.dumps(meta)}
    with atomic_path(path) as tmp:
        write_exr_file(OpenEXR.File(header, {k: float32(v) for k, v in channels.items()}), tmp)


def _read_exr(path: Path, name: str, spec: MapSpec, dtype=np.float64):
    import OpenEXR

    try:
        with OpenEXR.File(str(path), separate_channels=True) as exr:
            text = exr.header().get(KEY)    # the header dict lives only while the file is open
            data = {k: v.pixels for k, v in exr.channels().items()}   # arrays own their data
    except Exception as error:  # OpenEXR raises bare exceptions for corrupt files
        raise MapError(f"{path}: not a readable EXR, damaged or cut short? (OpenEXR: {error})"
                       ) from None
    meta = json.loads(text) if text is not None else None
    if meta is not None and meta.get("map") != name:
        return None, meta                   # read_map names the map it holds
    options = (spec.channels,) if meta is not None else (
        (spec.channels,) + _FOREIGN_CHANNELS.get(max(len(spec.channels), 1), ()))
    for names in options:
        if names and all(n in data for n in names):
            if len(names) == 1:
                return data[names[0]].astype(dtype, copy=False), meta
            stacked = np.empty(data[names[0]].shape + (len(names),), dtype)
            for k, n in enumerate(names):       # plane by plane: no float64 copy of each
                stacked[..., k] = data.pop(n)
            return stacked, meta
    raise MapError(f"{path}: the {name} map needs channels {', '.join(spec.channels)}; "
                   f"has {sorted(data)}")


def _png_text(path: Path) -> dict | None:
    """The ``lightsim:map`` tEXt chunk of a PNG, parsed, or None."""
    with open(path, "rb") as handle:
        if handle.read(8) != b"\x89PNG\r\n\x1a\n":
            return None
        while True:
            head = handle.read(8)
            if len(head) < 8:
                return None
            length, kind = struct.unpack(">I4s", head)
            if kind == b"IDAT":
                return None
            body = handle.read(length)
            handle.read(4)
            if kind == b"tEXt" and body.startswith(KEY.encode() + b"\0"):
                return json.loads(body[len(KEY) + 1:].decode("latin-1"))


def _write_png(path: Path, pixels: np.ndarray, meta: dict) -> None:
    """A PNG (OpenCV keeps 16 bits) with the metadata in a tEXt chunk after IHDR, streamed to
    disk: a 100 MP map is never held encoded in memory."""
    import cv2

    from lightsim.atomic import atomic_path

    image = pixels[..., ::-1] if pixels.ndim == 3 else pixels
    body = KEY.encode() + b"\0" + json.dumps(meta).encode("latin-1")
    chunk = struct.pack(">I", len(body)) + b"tEXt" + body + struct.pack(
        ">I", zlib.crc32(b"tEXt" + body) & 0xFFFFFFFF)
    end_of_ihdr = 8 + 8 + 13 + 4
    with atomic_path(path) as tmp:
        plain = tmp.with_name(tmp.name + ".plain.png")
        try:
            if not cv2.imwrite(str(plain), np.ascontiguousarray(image)):
                raise OSError(f"{path}: cannot write PNG")
            with open(plain, "rb") as source, open(tmp, "wb") as target:
                target.write(source.read(end_of_ihdr))
                target.write(chunk)
                shutil.copyfileobj(source, target, 1 << 22)
        finally:
            plain.unlink(missing_ok=True)


def _read_png(path: Path, name: str, spec: MapSpec):
    from lightsim.display import srgb_decode

    from capture_pipeline.imageio import imread

    try:
        image = imread(path)
    except ValueError as error:
        raise MapError(str(error)) from None
    if image.ndim == 3:
        image = image[..., 2::-1] if image.shape[2] >= 3 else image[..., 0]
    meta = _png_text(path)
    encoding = spec.png
    if encoding == "normal16":
        if image.ndim != 3 or image.dtype != np.uint16:
            raise MapError(f"{path}: a normal PNG must be 16-bit RGB (found {image.dtype}, "
                           f"{image.shape[2] if image.ndim == 3 else 1} channel)")
        return image.astype(np.float64) / 65535.0 * 2.0 - 1.0, meta
    if encoding == "mask8":
        return (image if image.ndim == 2 else image[..., 0]) > 0, meta
    if encoding == "labels8":
        return (image if image.ndim == 2 else image[..., 0]).astype(np.int64), meta
    scaled = image.astype(np.float64) / (65535.0 if image.dtype == np.uint16 else 255.0)
    if name == "albedo":             # a display-encoded albedo (a hand-made or foreign PNG)
        if scaled.ndim != 3:
            raise MapError(f"{path}: an albedo PNG must be RGB")
        return srgb_decode(scaled), meta
    return (scaled if scaled.ndim == 2 else scaled[..., 0]), meta


def _normal16(normals: np.ndarray, rows: int = 512) -> np.ndarray:
    """(H, W, 3) uint16 ``(n + 1) / 2 * 65535`` of unit normals (NaN as 0), a few rows at a
    time: a 100 MP map needs no whole-size float temporaries."""
    encoded = np.empty(normals.shape, np.uint16)
    for top in range(0, len(normals), rows):
        block = np.nan_to_num(normals[top:top + rows], nan=0.0).astype(np.float64)
        encoded[top:top + rows] = np.round((block + 1) / 2 * 65535)
    return encoded


_PNG_ENCODE = {
    "normal16": _normal16,
    "mask8": lambda mask: (np.asarray(mask, bool) * 255).astype(np.uint8),
    "labels8": lambda labels: np.asarray(labels).astype(np.uint8),
}
