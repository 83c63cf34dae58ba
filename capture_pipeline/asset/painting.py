"""The painting asset scenes reference: USD (component, UsdPreviewSurface) and glTF 2.0.

Input: a folder of maps of the map contract (:mod:`capture_pipeline.maps`): ``albedo``
(linear RGB; a foreign PNG is read as sRGB), ``normal`` (camera frame), ``roughness`` (GGX
alpha) and, optional, ``depth`` (in mm, or in pixels, converted with the pitch the painting's
size gives; relative depth is refused) and ``mask``. Output in ``out``:

* ``painting.usda``: ``/Painting`` (kind component, ``lightsim:support``, ``lightsim:size_mm``),
  metersPerUnit 0.001 (millimetres), a grid mesh with vertex ``normals`` and ``primvars:st``, a
  UsdPreviewSurface bound to the albedo (sRGB), normal (raw, scale 2 / bias -1) and roughness
  (raw) textures, ``ior`` as given, else the one the albedo was measured with, else 1.55 on
  wood and 1.45 on canvas, extent, and a thumbnail recorded in ``assetInfo``. When the albedo
  carries the coat's transmission at the capture's lights (its ``varnish`` metadata,
  :mod:`capture_pipeline.ps.varnish`) and the ior is above 1, the Material also says
  ``lightsim:bsdf = "varnished_paint"`` (``lightsim:coatTransmission``, ``lightsim:coatIor``,
  ``lightsim:roughness``: the maps' mean), which lightsim renders as a coat over the albedo
  divided by that transmission (:mod:`lightsim.usd.layered`); the UsdPreviewSurface keeps the
  albedo as measured, the light a surface sends back, as other clients take a base colour;
* ``painting.glb``: glTF 2.0 (:mod:`.gltf`) with the same mesh, ``NORMAL`` and ``TANGENT``,
  base colour, normal and metallic-roughness textures and ``KHR_materials_ior``;
* ``textures/``: the maps as PNG and their mip pyramids (``*_mip1.png``... halving down to
  256 px) so a renderer can pick the level a viewing distance needs; maps longer than a GPU
  texture (16384 px) are referenced at the largest level that fits and kept at full resolution
  as tiled pyramidal TIFF (``*.tif``), which can also be asked for at any size (see
  ``pyramid``).

The normal texture is tangent-space, baked against the exported mesh (:mod:`.tangent_space`):
it holds only the relief the mesh does not, so the relief is not tilted twice. The same PNG
serves USD, Mitsuba and glTF (+Y up, tangent +x, bitangent up the painting). The roughness
texture is perceptual roughness, sqrt(alpha), as both UsdPreviewSurface and glTF define it.

References
----------
Khronos Group (2021). glTF 2.0 Specification; KHR_materials_ior extension.
Pixar (2023). UsdPreviewSurface Specification.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from capture_pipeline.asset import pyramid
from capture_pipeline.imageio import write_png

LOGGER = logging.getLogger(__name__)

__all__ = ["ASSET_PRODUCTS", "IOR_BY_SUPPORT", "PANEL_COLOUR", "PANEL_ROUGHNESS", "read_maps",
           "write_painting_asset"]

ASSET_PRODUCTS = ("painting.usda", "painting.glb", "report.json", "thumbnail.png", "textures")
"""What :func:`write_painting_asset` writes into its folder."""

IOR_BY_SUPPORT = {"wood": 1.55, "canvas": 1.45}
"""Refractive index of varnished oil paint by support (the reference workflow's values)."""

PANEL_COLOUR = (0.36, 0.25, 0.15)
PANEL_ROUGHNESS = 0.7
"""Unfinished poplar seen from the back and sides (linear sRGB albedo, an estimate: the
reference workflow does not measure the panel's back)."""


class AssetInputError(ValueError):
    """Bad maps: the message names the file."""


def read_maps(folders) -> dict:
    """The painting's maps, through :mod:`capture_pipeline.maps`: albedo (linear RGB), normals
    (camera frame), roughness (GGX alpha), and, when present, depth with its units and the
    mask, all of one size. ``folders`` is a folder or a list of them (e.g. the photometric
    stereo's and the integration's), searched in order for each map."""
    from capture_pipeline.maps import MapError, find_map, read_map

    folders = [Path(f) for f in (folders if isinstance(folders, (list, tuple)) else [folders])]
    for folder in folders:
        if not folder.is_dir():
            raise AssetInputError(f"{folder}: not a folder of maps")

    def holder(name):
        return next((f for f in folders if find_map(f, name) is not None), folders[0])

    try:
        albedo, meta = read_map(holder("albedo"), "albedo")
        shape = albedo.shape[:2]
        maps = {"albedo": albedo, "pitch_mm": meta.get("pixel_pitch_mm"), "assumed": [],
                "varnish": meta.get("varnish"), "albedo_file": find_map(holder("albedo"),
                                                                          "albedo")}
        for name in ("normal", "roughness", "depth", "mask"):
            folder = holder(name)
            if name in ("depth", "mask") and find_map(folder, name) is None:
                continue
            maps[name], meta = read_map(folder, name, shape=shape, against="the albedo",
                                        pitch_mm=maps["pitch_mm"])
            if maps["pitch_mm"] is None:
                maps["pitch_mm"] = meta.get("pixel_pitch_mm")
            if meta.get("assumed"):
                maps["assumed"].append(f"{name}: {meta['units']}")
            if name == "depth":
                maps["depth_units"], maps["depth_file"] = meta["units"], find_map(folder, name)
    except MapError as error:
        raise AssetInputError(str(error)) from None
    normals = maps["normal"]
    bad = ~np.isfinite(normals).all(axis=2)
    normals = np.where(bad[..., None], [0.0, 0.0, 1.0], normals)
    length = np.linalg.norm(normals, axis=2, keepdims=True)
    maps["normal"] = normals / np.where(length > 0, length, 1.0)
    maps["non_finite_normals"] = int(bad.sum())
    return maps


def _asset_ior(maps: dict, support: str, ior: float | None) -> float:
    """The varnish's index: as given, else the one the albedo was measured with (its
    ``varnish`` metadata), else the support's. Refused: an index other than the albedo's, for
    which its coat transmission does not hold (1, no varnish, is always allowed)."""
    measured = maps.get("varnish")
    if ior is None:
        return float(measured["ior"]) if measured else IOR_BY_SUPPORT[support]
    ior = float(ior)
    if measured and ior != 1.0 and abs(ior - float(measured["ior"])) > 1e-3:
        raise AssetInputError(
            f"{maps['albedo_file']}: its albedo was measured through a varnish of index "
            f"{measured['ior']:g} (capture ps --ior), whose coat transmission "
            f"{measured['transmission']:g} lightsim divides out; --ior {ior:g} would put back "
            f"another coat. Give --ior {measured['ior']:g}, or run capture ps with --ior "
            f"{ior:g}")
    return ior


def _depth_mm(maps: dict, pitch: float) -> tuple[np.ndarray, str]:
    """The relief in mm and how it was obtained; refuses depth that is not metric."""
    shape = maps["albedo"].shape[:2]
    if "depth" not in maps:
        return np.zeros(shape), "flat (no depth map)"
    units, depth = maps["depth_units"], maps["depth"]
    if units == "mm":
        return depth, "mm, as written"
    if units == "px":
        return depth * pitch, f"pixels x {pitch:.6g} mm (the painting's size over the maps')"
    raise AssetInputError(f"{maps['depth_file']}: depth in {units!r} units (a perspective "
                          "integration without a metric prior); integrate with --prior, or "
                          "orthographically")


def _relief(depth: np.ndarray, mask) -> dict:
    """Relief figures, robust to outliers: the 0.1 ... 99.9 % range, and the pixels beyond it
    by more than that range (a spike from a bad normal)."""
    inside = depth[mask] if mask is not None else depth.ravel()
    inside = inside[np.isfinite(inside)]
    low, high = np.percentile(inside, [0.1, 99.9])
    spread = max(high - low, 1e-9)
    outliers = int(np.count_nonzero((inside < low - spread) | (inside > high + spread)))
    return {"relief_p99_mm": float(high - low), "relief_outliers": outliers}


def _srgb8(linear: np.ndarray) -> np.ndarray:
    from lightsim.display import srgb_encode

    return np.round(srgb_encode(np.clip(linear, 0, 1)) * 255).astype(np.uint8)


def _usd_mesh(stage, path: str, mesh, with_st: bool, normals=None):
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
    if normals is not None:
        prim.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(normals.astype(np.float32)))
        prim.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    return prim


def _usd(out: Path, mesh, normals, size_mm, support: str, ior: float, thumbnail: str,
         panel=None, title: str | None = None, varnish: dict | None = None):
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
    if title:
        root.GetPrim().CreateAttribute("lightsim:title", Sdf.ValueTypeNames.String).Set(title)
    canvas = _usd_mesh(stage, "/Painting/Canvas", mesh, with_st=True, normals=normals)
    material = UsdShade.Material.Define(stage, "/Painting/Looks/Paint")
    surface = UsdShade.Shader.Define(stage, "/Painting/Looks/Paint/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(ior))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    if varnish is not None:            # lightsim's coat over the paint (lightsim.usd.layered)
        prim = material.GetPrim()
        prim.CreateAttribute("lightsim:bsdf", Sdf.ValueTypeNames.Token).Set("varnished_paint")
        for name, value in (("coatIor", ior), ("roughness", varnish["roughness"]),
                            ("coatTransmission", varnish["transmission"])):
            prim.CreateAttribute(f"lightsim:{name}", Sdf.ValueTypeNames.Float).Set(float(value))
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


def _glb(out: Path, mesh, normals, textures: dict, ior: float, panel=None):
    from capture_pipeline.asset.gltf import glb_bytes
    from capture_pipeline.asset.tangent_space import vertex_tangents
    from lightsim.atomic import atomic_path

    data = glb_bytes(mesh.vertices, mesh.faces, mesh.st, normals, vertex_tangents(normals),
                     {"albedo": textures["albedo"],
                      "normal": (textures["normal"] // 257).astype(np.uint8),
                      "metal_rough": textures["metal_rough"]}, ior,
                     None if panel is None else (panel.vertices, panel.faces),
                     PANEL_COLOUR, PANEL_ROUGHNESS)
    with atomic_path(out / "painting.glb") as tmp:
        tmp.write_bytes(data)


def write_painting_asset(maps_dir, out_dir, support: str, size_mm, ior: float | None = None,
                         step: int = 1, force: bool = False, decimate: float | None = None,
                         panel_mm: float | None = None, tiff: bool = False,
                         title: str | None = None) -> dict:
    """Write the USD and glTF painting asset; returns a report (also ``report.json``).

    ``decimate`` keeps that fraction of the grid's triangles (quadric error metrics, border
    kept); ``panel_mm`` closes the painting into a solid panel that thick (back and sides in a
    separate ``/Painting/Panel`` mesh with a wood material); ``tiff`` writes the tiled
    pyramidal TIFFs even for maps that fit a GPU texture; ``title`` goes on the root prim as
    ``lightsim:title``. The files are written as one set (:class:`lightsim.output.OutputSet`):
    existing ones are replaced only with ``force``, and a failure leaves none.
    """
    from capture_pipeline.asset.tangent_space import bake_tangent_space, vertex_normals
    from capture_pipeline.mesh import decimate_Garland1997, grid_mesh, solid_panel
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    if support not in IOR_BY_SUPPORT:
        raise AssetInputError(f"--support {support!r}: choose one of {sorted(IOR_BY_SUPPORT)}")
    width_mm, height_mm = (float(v) for v in size_mm)
    if not all(np.isfinite(v) and v > 0 for v in (width_mm, height_mm)):
        raise AssetInputError(f"--size-mm {width_mm:g} {height_mm:g}: give two positive, "
                              "finite lengths in mm")
    if ior is not None and not (np.isfinite(ior) and ior >= 1.0):
        raise AssetInputError(f"--ior {ior:g}: a varnish's refractive index is finite and at "
                              "least 1 (1.55 oil on wood, 1.45 oil on canvas)")
    for name, value in (("--step", step), ("--panel-mm", panel_mm), ("--decimate", decimate)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise AssetInputError(f"{name} {value:g}: must be positive")
    output = OutputSet(out_dir, ASSET_PRODUCTS, force)
    maps = read_maps(maps_dir)
    folders = maps_dir if isinstance(maps_dir, (list, tuple)) else [maps_dir]
    maps_dir = " + ".join(str(f) for f in folders)       # for the messages
    h, w = maps["albedo"].shape[:2]
    pitch = width_mm / max(w - 1, 1)
    if abs(pitch * (h - 1) - height_mm) > 0.02 * height_mm:
        raise AssetInputError(f"{maps_dir}: the maps' aspect {w}x{h} does not match "
                              f"{width_mm} x {height_mm} mm")
    if maps["pitch_mm"] is not None and abs(maps["pitch_mm"] / pitch - 1) > 0.02:
        declared = maps["pitch_mm"]
        raise AssetInputError(
            f"{maps_dir}: the maps declare {declared:g} mm per pixel, a painting of "
            f"{declared * (w - 1):.1f} x {declared * (h - 1):.1f} mm; --size-mm says "
            f"{width_mm:g} x {height_mm:g} mm ({100 * (pitch / declared - 1):+.1f} %)")
    ior = _asset_ior(maps, support, ior)
    depth, depth_source = _depth_mm(maps, pitch)
    relief = _relief(depth, maps.get("mask"))
    if relief["relief_outliers"]:
        LOGGER.warning("%s: %d pixels of the depth lie far outside its 0.1-99.9 %% range "
                       "(%.3g mm): spikes from bad normals? They are kept in the mesh",
                       maps_dir, relief["relief_outliers"], relief["relief_p99_mm"])
    inside = maps["mask"] if "mask" in maps else np.ones((h, w), bool)
    for name in ("albedo", "roughness"):      # non-finite normals are counted and made flat
        values = maps[name][inside]
        bad = int(np.count_nonzero(~np.isfinite(values.reshape(len(values), -1)).all(axis=1)))
        if bad:
            raise AssetInputError(f"{maps_dir}: {bad} pixels of the {name} map are NaN or "
                                  "infinite inside the mask; mask them out or fill them")
    above_1 = float(np.mean(maps["albedo"][inside] > 1.0))
    if above_1 > 0.01:
        LOGGER.warning("%s: %.0f %% of the albedo is above 1 (a reflectance cannot be): the "
                       "rig's LED intensities are not calibrated to a white target; the texture "
                       "is clipped", maps_dir, 100 * above_1)
    varnish = None
    if ior > 1.0 and maps["varnish"]:
        if not 0.0 < float(maps["varnish"]["transmission"]) <= 1.0:     # NaN fails too
            raise AssetInputError(
                f"{maps['albedo_file']}: its varnish metadata gives a coat transmission of "
                f"{maps['varnish']['transmission']} (it must lie in (0, 1]); rerun capture ps "
                "on these frames, or give --ior 1 for a matte asset")
        # roughplastic takes one roughness: the paint's mean (perceptual, sqrt(alpha))
        varnish = {"bsdf": "varnished_paint", "transmission": float(maps["varnish"]["transmission"]),
                   "roughness": float(np.sqrt(np.clip(np.mean(maps["roughness"][inside]), 0, 1)))}
    mesh = grid_mesh(np.nan_to_num(depth - np.nanmedian(depth)), maps.get("mask"), pitch, step)
    grid_triangles = len(mesh.faces)
    if decimate is not None:
        mesh = decimate_Garland1997(mesh, decimate)
    panel = solid_panel(mesh, panel_mm).parts()[1] if panel_mm is not None else None
    normals = vertex_normals(mesh.vertices, mesh.faces)
    baked = bake_tangent_space(maps["normal"], mesh.vertices, mesh.faces, pitch)
    full = {
        "albedo": _srgb8(maps["albedo"]),
        "normal": np.round((baked + 1.0) / 2.0 * 65535).astype(np.uint16),
        # the maps hold GGX alpha; UsdPreviewSurface and glTF take roughness = sqrt(alpha)
        "roughness": np.round(np.sqrt(np.clip(maps["roughness"], 0, 1)) * 65535
                              ).astype(np.uint16),
    }
    with output as out:
        folder = out / "textures"
        folder.mkdir(parents=True, exist_ok=True)
        pyramids, tiffs, textures = {}, [], {}
        for name, pixels in full.items():
            if tiff or max(pixels.shape[:2]) > pyramid.MAX_TEXTURE_SIZE:
                pyramid.write_pyramidal_tiff(folder / f"{name}.tif", pixels)
                tiffs.append(f"{name}.tif")
            colour = name == "albedo"                   # sRGB; the others are data
            textures[name] = pyramid.fit_texture(pixels, colour)
            pyramids[f"{name}.png"] = pyramid.write_mip_pngs(folder / f"{name}.png",
                                                             textures[name], colour)
        rough8 = (textures["roughness"] // 257).astype(np.uint8)
        textures["metal_rough"] = np.stack([np.zeros_like(rough8), rough8, np.zeros_like(rough8)],
                                           axis=2)
        import cv2

        scale = 256 / max(h, w)
        thumbnail = cv2.resize(textures["albedo"],
                               (max(1, int(w * scale)), max(1, int(h * scale))),
                               interpolation=cv2.INTER_AREA)
        write_png(out / "thumbnail.png", thumbnail)
        _usd(out, mesh, normals, (width_mm, height_mm), support, ior, "./thumbnail.png", panel,
             title, varnish)
        _glb(out, mesh, normals, textures, ior, panel)
        report = {"maps": [str(f) for f in folders], "support": support, "ior": ior,
                  "size_mm": [width_mm, height_mm], "pixel_pitch_mm": pitch,
                  "vertices": int(len(mesh.vertices)), "triangles": int(len(mesh.faces)),
                  "grid_triangles": grid_triangles, "decimate": decimate, "panel_mm": panel_mm,
                  "panel_triangles": 0 if panel is None else int(len(panel.faces)),
                  "non_finite_normals": maps["non_finite_normals"], "pyramids": pyramids,
                  "texture_size": list(textures["albedo"].shape[1::-1]), "pyramidal_tiffs": tiffs,
                  "relief_mm": float(np.ptp(mesh.vertices[:, 2])), **relief,
                  "albedo_above_1": above_1, "varnish": varnish,
                  "depth": depth_source, "assumed_units": maps["assumed"],
                  "normal_map": "tangent space, baked against the exported mesh's vertex normals",
                  "roughness_map": "perceptual roughness = sqrt(GGX alpha of the roughness map)"}
        write_text_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report
