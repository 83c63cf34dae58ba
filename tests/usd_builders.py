"""Small authoring helpers for test stages (real USD files written with pxr)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def new_stage(path: Path, meters_per_unit: float | None = 1.0, up_axis: str = "Y"):
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    if meters_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, up_axis)
    root = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(root.GetPrim())
    return stage


def preview_material(stage, path, diffuse=(0.5, 0.5, 0.5), ior=1.0, roughness=0.5, **inputs):
    """A UsdPreviewSurface; ``ior=1`` gives a pure Lambertian surface."""
    from pxr import Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(tuple(diffuse))
    shader.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(ior))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    for name, value in inputs.items():
        kind = Sdf.ValueTypeNames.Color3f if isinstance(value, tuple) else Sdf.ValueTypeNames.Float
        shader.CreateInput(name, kind).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material, shader


def plane(stage, path, half_size, height=0.0, material=None, st=False, st_name="st"):
    """A horizontal square (y = height) facing +Y, in scene units."""
    from pxr import Sdf, UsdGeom, UsdShade

    h = half_size
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([(-h, height, -h), (h, height, -h), (h, height, h), (-h, height, h)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 3, 2, 1])
    mesh.CreateSubdivisionSchemeAttr("none")
    if st:
        UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            st_name, Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
        ).Set([(0, 1), (1, 1), (1, 0), (0, 0)])
    if material is not None:
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return mesh


def camera(stage, path, position, rotate_xyz=(0.0, 0.0, 0.0), focal=50.0, aperture=(36.0, 24.0),
           clipping=(0.01, 1000.0), orthographic=False):
    from pxr import Gf, UsdGeom

    cam = UsdGeom.Camera.Define(stage, path)
    cam.CreateFocalLengthAttr(focal)
    cam.CreateHorizontalApertureAttr(aperture[0])
    cam.CreateVerticalApertureAttr(aperture[1])
    cam.CreateClippingRangeAttr(Gf.Vec2f(*clipping))
    if orthographic:
        cam.CreateProjectionAttr("orthographic")
    api = UsdGeom.XformCommonAPI(cam)
    api.SetTranslate(tuple(float(v) for v in position))
    api.SetRotate(tuple(float(v) for v in rotate_xyz))
    return cam


def look_down_camera(stage, height, aperture_units, focal=50.0, orthographic=True):
    """A camera at (0, height, 0) looking straight down (-Y), +Z towards the image bottom."""
    return camera(stage, "/World/Camera", (0.0, height, 0.0), (-90.0, 0.0, 0.0), focal=focal,
                  aperture=(aperture_units, aperture_units), clipping=(0.001, 1e6),
                  orthographic=orthographic)


def write_png(path: Path, rgb01: np.ndarray):
    from PIL import Image

    Image.fromarray(np.round(np.clip(rgb01, 0, 1) * 255).astype(np.uint8), "RGB").save(path)


def lit_plane(stage, material=None, st=False):
    """A 4-unit plane (a matte grey one unless ``material``), a 1000-cd sphere light 1 unit
    above it and an orthographic camera looking down: the closed-form scene of many tests."""
    from pxr import UsdGeom, UsdLux

    if material is None:
        material, _ = preview_material(stage, "/World/Looks/Matte", diffuse=(0.5,) * 3, ior=1.0)
    plane(stage, "/World/Plane", 2.0, material=material, st=st)
    light = UsdLux.SphereLight.Define(stage, "/World/Light")
    light.CreateRadiusAttr(0.05)
    light.CreateIntensityAttr(1000.0)
    UsdGeom.XformCommonAPI(light).SetTranslate((0, 1, 0))
    look_down_camera(stage, 0.5, aperture_units=1.0)
    return stage
