"""The painting asset scenes reference: USD (component, UsdPreviewSurface) and glTF 2.0.

Input: a folder of maps from the photometric-stereo and integration stages, named
``albedo.{exr,png}`` (linear RGB / sRGB), ``normal.{exr,png}`` (unit normals, camera frame: x
right, y up, z towards the viewer), ``roughness.{exr,png}`` (perceptual roughness) and, optional,
``depth.exr`` (relief in mm towards the viewer) and ``mask.png``. Output in ``out``:

* ``painting.usda``: ``/Painting`` (kind component, ``lightsim:support``), metersPerUnit 0.001
  (millimetres), a grid mesh with ``primvars:st``, a UsdPreviewSurface bound to the albedo
  (sRGB), normal (raw, scale 2 / bias -1) and roughness (raw) textures, ``ior`` 1.55 on wood and
  1.45 on canvas unless given, extent, and a thumbnail recorded in ``assetInfo``;
* ``painting.glb``: glTF 2.0 with base colour, normal and metallic-roughness textures and the
  ``KHR_materials_ior`` extension;
* ``textures/``: the maps as PNG and their mip pyramids (``*_mip1.png``... halving down to
  256 px) so a renderer can pick the level a viewing distance needs; maps longer than a GPU
  texture (16384 px) are referenced at the largest level that fits and kept at full resolution
  as tiled pyramidal TIFF (``*.tif``), which can also be asked for at any size (see
  ``pyramid``).

In the maps' tangent space (s along the painting's width, t up its height), the normal map's
components are the camera-frame normal's: the same PNG serves USD, Mitsuba and glTF (+Y up).

References
----------
Khronos Group (2021). glTF 2.0 Specification; KHR_materials_ior extension.
Pixar (2023). UsdPreviewSurface Specification.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

from capture_pipeline.asset import pyramid
from capture_pipeline.imageio import write_png

__all__ = ["IOR_BY_SUPPORT", "PANEL_COLOUR", "PANEL_ROUGHNESS", "read_maps",
           "write_painting_asset"]

IOR_BY_SUPPORT = {"wood": 1.55, "canvas": 1.45}
"""Refractive index of varnished oil paint by support (the reference workflow's values)."""

PANEL_COLOUR = (0.36, 0.25, 0.15)
PANEL_ROUGHNESS = 0.7
"""Unfinished poplar seen from the back and sides (linear sRGB albedo, an estimate: the
reference workflow does not measure the panel's back)."""


class AssetInputError(ValueError):
    """Bad maps: the message names the file."""


def _read_image(path: Path, channels: int) -> np.ndarray:
    if path.suffix.lower() == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path), separate_channels=True) as exr:
            data = {k: np.array(v.pixels, dtype=np.float64) for k, v in exr.channels().items()}
        for names in (("R", "G", "B"), ("nx", "ny", "nz"), ("X", "Y", "Z"), ("Y",), ("Z",),
                      ("R",)):
            if all(n in data for n in names) and len(names) >= min(channels, 3):
                stack = np.stack([data[n] for n in names], axis=2)
                return stack[..., :channels] if channels > 1 else stack[..., :1]
        raise AssetInputError(f"{path}: no usable channels in {sorted(data)}")
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise AssetInputError(f"{path}: not a readable image")
    scale = 65535.0 if image.dtype == np.uint16 else 255.0
    image = image.astype(np.float64) / scale
    if image.ndim == 2:
        image = image[..., None]
    else:
        image = image[..., 2::-1] if image.shape[2] >= 3 else image
    return image[..., :channels]


def _find(folder: Path, stem: str, required: bool = True) -> Path | None:
    for suffix in (".exr", ".png", ".tif", ".tiff"):
        path = folder / f"{stem}{suffix}"
        if path.is_file():
            return path
    if required:
        raise AssetInputError(f"{folder}: no {stem}.exr or {stem}.png")
    return None


def read_maps(folder) -> dict:
    """Albedo (linear RGB), normals, roughness, depth (mm) and mask as arrays of one size."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AssetInputError(f"{folder}: not a folder of maps")
    albedo_path = _find(folder, "albedo")
    albedo = _read_image(albedo_path, 3)
    if albedo_path.suffix.lower() != ".exr":  # display-encoded PNG/TIFF: decode sRGB
        albedo = np.where(albedo <= 0.04045, albedo / 12.92, ((albedo + 0.055) / 1.055) ** 2.4)
    normal_path = _find(folder, "normal")
    normals = _read_image(normal_path, 3)
    if normal_path.suffix.lower() != ".exr":
        normals = normals * 2.0 - 1.0
    roughness = _read_image(_find(folder, "roughness"), 1)[..., 0]
    maps = {"albedo": albedo, "normal": normals, "roughness": roughness}
    depth_path = _find(folder, "depth", required=False)
    if depth_path is not None:
        maps["depth"] = _read_image(depth_path, 1)[..., 0]
    mask_path = _find(folder, "mask", required=False)
    if mask_path is not None:
        maps["mask"] = _read_image(mask_path, 1)[..., 0] > 0.5
    shape = albedo.shape[:2]
    for name, value in maps.items():
        if value.shape[:2] != shape:
            raise AssetInputError(f"{folder}: {name} is {value.shape[1]}x{value.shape[0]}, "
                                  f"albedo {shape[1]}x{shape[0]}; the maps must match")
    bad = ~np.isfinite(normals).all(axis=2)
    maps["normal"] = np.where(bad[..., None], [0.0, 0.0, 1.0], normals)
    length = np.linalg.norm(maps["normal"], axis=2, keepdims=True)
    maps["normal"] = maps["normal"] / np.where(length > 0, length, 1.0)
    maps["non_finite_normals"] = int(bad.sum())
    return maps


def _srgb8(linear: np.ndarray) -> np.ndarray:
    from lightsim.display import srgb_encode

    return np.round(srgb_encode(np.clip(linear, 0, 1)) * 255).astype(np.uint8)


def _usd_mesh(stage, path: str, mesh, with_st: bool):
    from pxr import Sdf, UsdGeom, Vt

    prim = UsdGeom.Mesh.Define(stage, path)
    prim.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(mesh.vertices.astype(np.float32)))
    prim.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(
        np.full(len(mesh.faces), 3, dtype=np.int32)))
    prim.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(mesh.faces.ravel().astype(np.int32)))
    prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    prim.CreateExtentAttr([tuple(mesh.vertices.min(axis=0)), tuple(mesh.vertices.max(axis=0))])
    if with_st:
        UsdGeom.PrimvarsAPI(prim).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
        ).Set(Vt.Vec2fArray.FromNumpy(mesh.st.astype(np.float32)))
    return prim


def _usd(out: Path, mesh, size_mm, support: str, ior: float, thumbnail: str, panel=None):
    from pxr import Kind, Sdf, Usd, UsdGeom, UsdShade

    from lightsim.atomic import atomic_path

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageMetersPerUnit(stage, 0.001)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdGeom.Xform.Define(stage, "/Painting")
    stage.SetDefaultPrim(root.GetPrim())
    model = Usd.ModelAPI(root.GetPrim())
    model.SetKind(Kind.Tokens.component)
    model.SetAssetName("Painting")
    root.GetPrim().SetAssetInfoByKey("thumbnail", Sdf.AssetPath(thumbnail))
    root.GetPrim().CreateAttribute("lightsim:support", Sdf.ValueTypeNames.Token).Set(support)
    root.GetPrim().CreateAttribute("lightsim:size_mm", Sdf.ValueTypeNames.Float2).Set(
        tuple(float(v) for v in size_mm))
    canvas = _usd_mesh(stage, "/Painting/Canvas", mesh, with_st=True)
    material = UsdShade.Material.Define(stage, "/Painting/Looks/Paint")
    surface = UsdShade.Shader.Define(stage, "/Painting/Looks/Paint/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(ior))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    reader = UsdShade.Shader.Define(stage, "/Painting/Looks/Paint/StReader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    for name, file, colorspace, output, target, kind in (
            ("Albedo", "albedo.png", "sRGB", "rgb", "diffuseColor", Sdf.ValueTypeNames.Color3f),
            ("Normal", "normal.png", "raw", "rgb", "normal", Sdf.ValueTypeNames.Normal3f),
            ("Roughness", "roughness.png", "raw", "r", "roughness", Sdf.ValueTypeNames.Float)):
        texture = UsdShade.Shader.Define(stage, f"/Painting/Looks/Paint/{name}")
        texture.CreateIdAttr("UsdUVTexture")
        texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(
            Sdf.AssetPath(f"./textures/{file}"))
        texture.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(colorspace)
        texture.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
            reader.ConnectableAPI(), "result")
        if name == "Normal":
            texture.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set((2.0, 2.0, 2.0, 1.0))
            texture.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set((-1.0, -1.0, -1.0, 0.0))
        texture.CreateOutput(output, Sdf.ValueTypeNames.Float3 if output == "rgb"
                             else Sdf.ValueTypeNames.Float)
        surface.CreateInput(target, kind).ConnectToSource(texture.ConnectableAPI(), output)
    UsdShade.MaterialBindingAPI.Apply(canvas.GetPrim()).Bind(material)
    if panel is not None:
        wood = UsdShade.Material.Define(stage, "/Painting/Looks/Wood")
        shader = UsdShade.Shader.Define(stage, "/Painting/Looks/Wood/PreviewSurface")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(PANEL_COLOUR)
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(PANEL_ROUGHNESS)
        wood.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        back = _usd_mesh(stage, "/Painting/Panel", panel, with_st=False)
        UsdShade.MaterialBindingAPI.Apply(back.GetPrim()).Bind(wood)
    with atomic_path(out / "painting.usda") as tmp:
        tmp.write_text(layer.ExportToString(), encoding="utf-8")


def _glb(out: Path, mesh, textures: dict, ior: float, panel=None):
    """glTF binary through trimesh, then KHR_materials_ior added to the paint's material."""
    import trimesh
    from PIL import Image

    from lightsim.atomic import atomic_path

    material = trimesh.visual.material.PBRMaterial(
        baseColorTexture=Image.fromarray(textures["albedo"]),
        normalTexture=Image.fromarray((textures["normal"] // 257).astype(np.uint8)),
        metallicRoughnessTexture=Image.fromarray(textures["metal_rough"]),
        metallicFactor=0.0, roughnessFactor=1.0, name="paint")
    uv = np.stack([mesh.st[:, 0], 1.0 - mesh.st[:, 1]], axis=1)  # glTF: v down
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.Trimesh(
        mesh.vertices / 1000.0, mesh.faces, process=False,
        visual=trimesh.visual.TextureVisuals(uv=uv, material=material)), geom_name="Canvas")
    if panel is not None:
        wood = trimesh.visual.material.PBRMaterial(
            baseColorFactor=[*(float(c) for c in PANEL_COLOUR), 1.0], metallicFactor=0.0,
            roughnessFactor=PANEL_ROUGHNESS, name="wood")
        scene.add_geometry(trimesh.Trimesh(
            panel.vertices / 1000.0, panel.faces, process=False,
            visual=trimesh.visual.TextureVisuals(material=wood)), geom_name="Panel")
    data = scene.export(file_type="glb")
    length = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + length])
    for entry in document.get("materials", []):
        if entry.get("name") == "paint":
            entry.setdefault("extensions", {})["KHR_materials_ior"] = {"ior": float(ior)}
    document["extensionsUsed"] = sorted(set(document.get("extensionsUsed", []))
                                        | {"KHR_materials_ior"})
    encoded = json.dumps(document, separators=(",", ":")).encode()
    encoded += b" " * (-len(encoded) % 4)
    rest = data[20 + length:]
    total = 12 + 8 + len(encoded) + len(rest)
    glb = (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(encoded), b"JSON")
           + encoded + rest)
    with atomic_path(out / "painting.glb") as tmp:
        tmp.write_bytes(glb)


def write_painting_asset(maps_dir, out_dir, support: str, size_mm, ior: float | None = None,
                         step: int = 1, force: bool = False, decimate: float | None = None,
                         panel_mm: float | None = None, tiff: bool = False) -> dict:
    """Write the USD and glTF painting asset; returns a report (also ``report.json``).

    ``decimate`` keeps that fraction of the grid's triangles (quadric error metrics, border
    kept); ``panel_mm`` closes the painting into a solid panel that thick (back and sides in a
    separate ``/Painting/Panel`` mesh with a wood material); ``tiff`` writes the tiled
    pyramidal TIFFs even for maps that fit a GPU texture.
    """
    from capture_pipeline.mesh import decimate_Garland1997, grid_mesh, solid_panel
    from lightsim.atomic import write_text_atomic

    if support not in IOR_BY_SUPPORT:
        raise AssetInputError(f"--support {support!r}: choose one of {sorted(IOR_BY_SUPPORT)}")
    width_mm, height_mm = (float(v) for v in size_mm)
    if width_mm <= 0 or height_mm <= 0:
        raise AssetInputError("--size-mm must be two positive lengths")
    out = Path(out_dir)
    if (out / "painting.usda").exists() and not force:
        raise FileExistsError(f"{out / 'painting.usda'} exists; pass --force to overwrite")
    maps = read_maps(maps_dir)
    h, w = maps["albedo"].shape[:2]
    pitch = width_mm / max(w - 1, 1)
    if abs(pitch * (h - 1) - height_mm) > 0.02 * height_mm:
        raise AssetInputError(f"{maps_dir}: the maps' aspect {w}x{h} does not match "
                              f"{width_mm} x {height_mm} mm")
    ior = IOR_BY_SUPPORT[support] if ior is None else float(ior)
    depth = maps.get("depth", np.zeros((h, w)))
    mesh = grid_mesh(np.nan_to_num(depth - np.nanmedian(depth)), maps.get("mask"), pitch, step)
    grid_triangles = len(mesh.faces)
    if decimate is not None:
        mesh = decimate_Garland1997(mesh, decimate)
    panel = solid_panel(mesh, panel_mm).parts()[1] if panel_mm is not None else None
    full = {
        "albedo": _srgb8(maps["albedo"]),
        "normal": np.round((maps["normal"] + 1.0) / 2.0 * 65535).astype(np.uint16),
        "roughness": np.round(np.clip(maps["roughness"], 0, 1) * 65535).astype(np.uint16),
    }
    folder = out / "textures"
    folder.mkdir(parents=True, exist_ok=True)
    pyramids, tiffs, textures = {}, [], {}
    for name, pixels in full.items():
        if tiff or max(pixels.shape[:2]) > pyramid.MAX_TEXTURE_SIZE:
            pyramid.write_pyramidal_tiff(folder / f"{name}.tif", pixels)
            tiffs.append(f"{name}.tif")
        textures[name] = pyramid.fit_texture(pixels)
        pyramids[f"{name}.png"] = pyramid.write_mip_pngs(folder / f"{name}.png", textures[name])
    rough8 = (textures["roughness"] // 257).astype(np.uint8)
    textures["metal_rough"] = np.stack([np.zeros_like(rough8), rough8, np.zeros_like(rough8)],
                                       axis=2)
    import cv2

    scale = 256 / max(h, w)
    thumbnail = cv2.resize(textures["albedo"], (max(1, int(w * scale)), max(1, int(h * scale))),
                           interpolation=cv2.INTER_AREA)
    write_png(out / "thumbnail.png", thumbnail)
    _usd(out, mesh, (width_mm, height_mm), support, ior, "./thumbnail.png", panel)
    _glb(out, mesh, textures, ior, panel)
    report = {"maps": str(maps_dir), "support": support, "ior": ior,
              "size_mm": [width_mm, height_mm], "pixel_pitch_mm": pitch,
              "vertices": int(len(mesh.vertices)), "triangles": int(len(mesh.faces)),
              "grid_triangles": grid_triangles, "decimate": decimate, "panel_mm": panel_mm,
              "panel_triangles": 0 if panel is None else int(len(panel.faces)),
              "non_finite_normals": maps["non_finite_normals"], "pyramids": pyramids,
              "texture_size": list(textures["albedo"].shape[1::-1]), "pyramidal_tiffs": tiffs,
              "relief_mm": float(np.ptp(mesh.vertices[:, 2]))}
    write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report
