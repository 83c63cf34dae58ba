"""A USD scene for the real-time viewer: its geometry as glTF, its materials as the reference
shader's parameters, its lights as point lights with the abacus's intensity and flicker.

Every gprim the renderer draws becomes one glTF mesh (world-space triangles with normals and
uvs, trimesh's GLB writer), named by its index in ``materials``: the material of that mesh as
:func:`lightsim.validate.shader.shade` reads it (linear albedo, a texture or a value; perceptual
roughness; ior, with the varnish's coat term wherever it is not 1, as the ``coat`` model; the
encoded tangent-space normal map), textures capped at ``TEXTURE_MAX`` pixels a
side (a laptop GPU's budget; the viewer mip-maps them). Lights are the SphereLights of the
variant as point lights of their luminous intensity in linear Rec.709 (cd, as the validation
tool's built-in shader takes them), each with its abacus entry's flicker over ``FLICKER_S``
seconds at ``FLICKER_HZ`` (its seeded generator), which the viewer plays in a loop; a flame
(a SphereLight not ``treatAsPoint``) carries its radius, and the viewer draws its sphere with
the luminance that gives that intensity, ``L = I / (pi r^2)``.
"""

from __future__ import annotations

import base64
import io
import logging
from dataclasses import dataclass, field

import numpy as np

from lightsim.errors import SceneError

__all__ = ["TEXTURE_MAX", "FLICKER_S", "FLICKER_HZ", "ViewerScene", "export_view"]

LOGGER = logging.getLogger(__name__)

TEXTURE_MAX = 2048
FLICKER_S, FLICKER_HZ = 8.0, 30.0


@dataclass
class ViewerScene:
    """One lighting hypothesis for the viewer: ``glb`` bytes, ``materials`` (one a mesh),
    ``lights`` (position m, intensity RGB cd, flicker series), ``camera`` (origin, forward, up,
    horizontal field of view in degrees, kept whatever the canvas's aspect, as the renderer
    keeps it), ``display`` (the tone mapping's parameters)."""

    glb: bytes
    materials: list
    lights: list
    camera: dict
    display: dict = field(default_factory=dict)


def _png_data_uri(rgb01: np.ndarray) -> str:
    """A linear [0, 1] image as an 8-bit PNG data URI, sRGB-encoded for colour (the viewer
    decodes it in hardware) or raw for data."""
    from PIL import Image

    h, w = rgb01.shape[:2]
    scale = TEXTURE_MAX / max(h, w)
    image = Image.fromarray((np.clip(rgb01, 0, 1) * 255 + 0.5).astype(np.uint8))
    if scale < 1:
        image = image.resize((max(1, int(w * scale)), max(1, int(h * scale))),
                             Image.Resampling.LANCZOS)
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def _srgb(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0, 1)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def _material(materials, stage, prim_path: str) -> dict:
    from lightsim.validate.gbuffer import _surface

    albedo, roughness, ior, normal_map = _surface(materials, stage, prim_path)
    entry = {"prim": prim_path, "roughness": float(roughness), "ior": float(ior)}
    if abs(float(ior) - 1.0) > 1e-3:    # a varnish: its coat term, as Mitsuba's roughplastic
        from lightsim.validate.shader_export import coat_table

        entry.update(coat=True, **coat_table(roughness, ior))
    if albedo.ndim == 3:
        entry["albedoMap"] = _png_data_uri(_srgb(albedo[..., :3]))
    else:
        entry["albedo"] = [float(c) for c in albedo[:3]]
    if normal_map is not None:
        entry["normalMap"] = _png_data_uri(normal_map[..., :3])
    return entry


def _flicker(source_name: str | None, rank: int) -> list | None:
    import abacus

    if not source_name or source_name not in abacus.names():
        return None
    source = abacus.get(source_name)
    if not source.flicker_regime:
        return None
    return [round(float(v), 4) for v in source.flicker(FLICKER_S, FLICKER_HZ, seed=rank)]


def _point_lights(mi, info) -> list:
    """The visible SphereLights as point lights: position (m), luminous intensity in linear
    Rec.709 (cd), and the flicker of their abacus entry (seeded by their rank)."""
    from pxr import Usd, UsdGeom, UsdLux

    from lightsim.exr import xyz_to_rec709
    from lightsim.mitsuba import spectra
    from lightsim.usd.lights import LightTranslator
    from lightsim.usd.stage import world_matrix

    translator = LightTranslator(mi, info, lambda prim, message: None)
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    lights = []
    for prim in info.stage.Traverse():
        if not prim.IsA(UsdLux.SphereLight) or str(UsdGeom.Imageable(prim).ComputeVisibility()) \
                == UsdGeom.Tokens.invisible:
            continue
        position, intensity = translator.point_equivalent(prim, world_matrix(cache, prim, info))
        luminaire = prim.GetAttribute("inputs:shaping:ies:file")
        if luminaire and luminaire.HasAuthoredValue():
            LOGGER.warning("%s: the viewer shows its luminaire file's light as a uniform point "
                           "of the abacus entry's intensity", prim.GetPath())
        xyz = spectra.K_M * np.trapezoid(intensity[:, None] * spectra.cmfs_xyz(),
                                         spectra.WAVELENGTHS_NM, axis=0)
        source = prim.GetAttribute("abacus:source")
        light = {"prim": str(prim.GetPath()), "position": [float(c) for c in position],
                 "intensity": [float(c) for c in xyz_to_rec709(xyz)],
                 "flicker": _flicker(source.Get() if source else None, len(lights))}
        point = prim.GetAttribute("treatAsPoint")
        if not (point and point.Get()):     # a flame: drawn as its sphere, L = I / (pi r^2)
            scales = np.linalg.norm(world_matrix(cache, prim, info)[:3, :3], axis=1)
            radius = float(UsdLux.SphereLight(prim).GetRadiusAttr().Get() or 0.5) \
                * float(scales.max())
            light["radius"] = radius
        cone = prim.GetAttribute("inputs:shaping:cone:angle")
        angle = float(cone.Get()) if cone and cone.HasAuthoredValue() else 180.0
        if angle < 90.0:        # a spot, as the translator makes it (lightsim.usd.lights)
            softness = prim.GetAttribute("inputs:shaping:cone:softness")
            soft = float(np.clip(softness.Get() if softness and softness.HasValue() else 0, 0, 1))
            matrix = world_matrix(cache, prim, info)
            axis = -matrix[2, :3] / np.linalg.norm(matrix[2, :3])
            light.update(axis=[float(c) for c in axis],
                         cone=[float(np.radians(angle)), float(np.radians(angle * (1 - soft)))])
        lights.append(light)
    return lights


def export_view(scene_path, variants: dict | None = None, camera: str | None = None
                ) -> ViewerScene:
    """The viewer's scene for one variant selection (see the module's docstring).

    Raises
    ------
    SceneError
        A light the viewer cannot show yet (sun, sky, distant or area lights: the viewer has
        point lights only), or a gprim it cannot export, naming the prim.
    """
    import trimesh

    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.geometry import AnalyticSphere, read_gprim
    from lightsim.usd.materials import MaterialTranslator
    from lightsim.usd.stage import open_stage, world_matrix
    from lightsim.usd.translate import translate_stage
    from pxr import Usd, UsdGeom, UsdLux

    mi, _ = mitsuba()
    info = open_stage(scene_path, variants)
    translation = translate_stage(info, camera)
    for prim in info.stage.Traverse():
        if prim.HasAPI(UsdLux.LightAPI) and not prim.IsA(UsdLux.SphereLight) \
                and prim.GetTypeName() != "PortalLight":      # a window: no light of its own
            raise SceneError(f"the viewer shows point lights only; a {prim.GetTypeName()} "
                             "(sun, sky, distant or area light) is not in it yet: view a "
                             "candle, torch, lamp or LED variant", prim_path=str(prim.GetPath()),
                             file=str(scene_path))
    materials = MaterialTranslator(mi, info, lambda prim, message: None)
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    scene = trimesh.Scene()
    entries = []
    for key in translation.scene:
        if ":" not in key:
            continue
        prim = info.stage.GetPrimAtPath(key.split(":", 1)[1])
        if not prim or not prim.IsA(UsdGeom.Gprim):
            continue
        geometry = read_gprim(prim, world_matrix(cache, prim, info), info,
                              lambda p, m: None, materials.uv_primvar_for(prim))
        if isinstance(geometry, AnalyticSphere):
            sphere = trimesh.creation.icosphere(subdivisions=3, radius=geometry.radius)
            mesh = trimesh.Trimesh(sphere.vertices + geometry.center, sphere.faces,
                                   process=False)
            uvs = np.zeros((len(mesh.vertices), 2))
        elif geometry is None:
            continue
        else:
            mesh = trimesh.Trimesh(geometry.positions, geometry.faces, process=False,
                                   vertex_normals=geometry.normals)
            uvs = geometry.uvs if geometry.uvs is not None else np.zeros(
                (len(geometry.positions), 2))
        # the reader's uv has v down (Mitsuba's, glTF's); trimesh's has v up, as USD's st,
        # and its glTF writer flips it back
        uv = np.asarray(uvs, np.float64)
        mesh.visual = trimesh.visual.TextureVisuals(uv=np.column_stack([uv[:, 0],
                                                                        1.0 - uv[:, 1]]))
        scene.add_geometry(mesh, geom_name=str(len(entries)), node_name=str(len(entries)))
        entries.append(_material(materials, info.stage, str(prim.GetPath())))
    if not entries:
        raise SceneError("the scene has nothing the viewer can show", file=str(scene_path))
    lights = _point_lights(mi, info)
    cam = translation.camera
    view = {"origin": [float(c) for c in cam.origin], "forward": [float(c) for c in cam.forward],
            "up": [float(c) for c in cam.up], "fov_x_deg": float(cam.fov_x_deg)}
    return ViewerScene(scene.export(file_type="glb", include_normals=True), entries, lights,
                       view)
