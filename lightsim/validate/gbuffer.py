"""A G-buffer of a USD scene from its camera (Mitsuba's ``aov`` integrator), and the scene's
point-like lights: what a real-time shader sees, for :func:`lightsim.validate.shader.shade`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lightsim.errors import SceneError

__all__ = ["GBuffer", "paint_under_coat", "render_gbuffer", "scene_point_lights"]


@dataclass
class GBuffer:
    """Per-pixel surface data (NaN where the pixel sees nothing).

    Attributes
    ----------
    position, normal, albedo : (H, W, 3) float
        World position (m), unit shading normal, linear Rec.709 diffuse albedo.
    roughness, ior : (H, W) float
    camera_position : (3,) float, m
    metal_f0 : (H, W, 3) float
        A metal's normal-incidence reflectance where the pixel sees one, NaN elsewhere.
    """

    position: np.ndarray
    normal: np.ndarray
    albedo: np.ndarray
    roughness: np.ndarray
    ior: np.ndarray
    camera_position: np.ndarray
    metal_f0: np.ndarray | None = None


def _bound_surface(stage, prim_path: str):
    """(Material, its surface shader) bound to a prim; None for what it has not."""
    from pxr import UsdShade

    prim = stage.GetPrimAtPath(prim_path) if prim_path.startswith("/") else None
    material = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0] if prim else None
    surface = material.ComputeSurfaceSource()[0] if material else None
    return material, surface


def paint_under_coat(material_prim, albedo):
    """A ``varnished_paint`` Material's paint: the measured ``albedo`` (any shape) over its
    ``lightsim:coatTransmission``, clipped to [0, 1]."""
    transmission = float(material_prim.GetAttribute("lightsim:coatTransmission").Get())
    return np.clip(albedo / transmission, 0.0, 1.0)


def _surface(materials, stage, prim_path: str):
    """(albedo value or texture array, roughness, ior, encoded normal map or None, metal F0
    or None, coat) of the UsdPreviewSurface bound to a prim; the specification's fallbacks when
    it has none. ``coat``: whether lightsim's renderer puts a varnish over the diffuse
    (``roughplastic``: a dielectric of scalar roughness, or ``varnished_paint``; a textured
    roughness is rendered ``principled``, whose diffuse is Lambertian). A layered metal
    (``lightsim:bsdf`` on the Material, :mod:`lightsim.usd.layered`) is a metal of its
    UsdPreviewSurface colour as F0 and its ``lightsim:roughness``; a ``varnished_paint`` is
    its albedo over ``lightsim:coatTransmission`` under a coat of ``lightsim:roughness`` and
    ``lightsim:coatIor``."""
    from lightsim.usd.materials import PREVIEW_SURFACE_DEFAULTS as DEFAULTS

    material, surface = _bound_surface(stage, prim_path)
    if not surface:
        return (np.asarray(DEFAULTS["diffuseColor"]), DEFAULTS["roughness"], DEFAULTS["ior"],
                None, None, abs(DEFAULTS["ior"] - 1.0) > 1e-3)
    diffuse, _, texture = materials._input(surface, "diffuseColor", "color")
    roughness, roughness_texture, _ = materials._input(surface, "roughness", "float")
    ior, _, _ = materials._input(surface, "ior", "float")
    albedo = texture if texture is not None else np.asarray(diffuse, dtype=np.float64)
    normals = materials.normal_texture(surface)
    normal_map = None if normals is None else normals[1]
    prim = material.GetPrim()
    kind = prim.GetAttribute("lightsim:bsdf").Get() if prim.HasAttribute("lightsim:bsdf") \
        else None
    layered_roughness = prim.GetAttribute("lightsim:roughness")
    if kind == "coated_conductor" and layered_roughness and layered_roughness.HasValue():
        f0 = np.asarray(diffuse, dtype=np.float64)[:3]
        return albedo, float(layered_roughness.Get()), float(ior), normal_map, f0, False
    if kind == "varnished_paint":
        return (paint_under_coat(prim, albedo), float(layered_roughness.Get()),
                float(prim.GetAttribute("lightsim:coatIor").Get()), normal_map, None, True)
    coat = abs(float(ior) - 1.0) > 1e-3 and roughness_texture is None
    return albedo, float(roughness), float(ior), normal_map, None, coat


def _lookup(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear, repeating lookup of (h, w, 3) ``texture`` at Mitsuba uv (v down), (n, 2)."""
    h, w = texture.shape[:2]
    x = (uv[:, 0] % 1.0) * w - 0.5
    y = (uv[:, 1] % 1.0) * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    at = lambda yy, xx: texture[yy % h, xx % w]  # noqa: E731
    return ((1 - fx) * (1 - fy) * at(y0, x0) + fx * (1 - fy) * at(y0, x0 + 1)
            + (1 - fx) * fy * at(y0 + 1, x0) + fx * fy * at(y0 + 1, x0 + 1))


def _perturb(normal: np.ndarray, dp_du: np.ndarray, encoded: np.ndarray) -> np.ndarray:
    """Normal mapping in Mitsuba's shading frame: s along dp/du made orthogonal to n,
    t = n x s; the tangent-space normal ``2 e - 1`` taken to world space. Shapes (n, 3)."""
    tangent_space = 2.0 * encoded - 1.0
    s = dp_du - normal * np.sum(normal * dp_du, axis=1, keepdims=True)
    s /= np.maximum(np.linalg.norm(s, axis=1, keepdims=True), 1e-12)
    t = np.cross(normal, s)
    mapped = s * tangent_space[:, :1] + t * tangent_space[:, 1:2] + normal * tangent_space[:, 2:]
    return mapped / np.maximum(np.linalg.norm(mapped, axis=1, keepdims=True), 1e-12)


def render_gbuffer(info, translation, width: int, height: int, spp: int = 16) -> GBuffer:
    """Positions, normals, albedo and material scalars seen through the translated camera."""
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.translate import sensor_dict

    mi, _ = mitsuba()
    scene_dict = dict(translation.scene)
    scene_dict["integrator"] = {"type": "aov",
                                "aovs": "p:position,n:sh_normal,t:uv,s:shape_index,d:dp_du"}
    sensor = sensor_dict(translation.camera, width, height, spp, "box",
                         film={"type": "hdrfilm", "width": int(width), "height": int(height),
                               "pixel_format": "rgb", "rfilter": {"type": "box"}})
    sensor["sampler"] = {"type": "stratified", "sample_count": spp, "jitter": False}
    scene_dict["sensor"] = sensor
    scene = mi.load_dict(scene_dict)
    # A single centred sample per pixel keeps positions and shape indices unblended.
    image = np.array(mi.render(scene, spp=1))
    # Channels in the order of the aovs string: position 3, normal 3, uv 2, shape index 1,
    # dp/du 3.
    position, normal, uv = image[..., 0:3], image[..., 3:6], image[..., 6:8]
    shape_index = np.rint(image[..., 8]).astype(int)
    dp_du = image[..., 9:12]
    hit = np.linalg.norm(normal, axis=2) > 0.5
    normal = np.where(hit[..., None], normal / np.maximum(
        np.linalg.norm(normal, axis=2, keepdims=True), 1e-12), np.nan)
    albedo = np.full(position.shape, np.nan)
    metal_f0 = np.full(position.shape, np.nan)
    roughness = np.full(hit.shape, np.nan)
    ior = np.full(hit.shape, np.nan)
    from lightsim.usd.materials import MaterialTranslator

    materials = MaterialTranslator(mi, info, lambda prim, message: None)
    import drjit as dr

    # The shape_index AOV holds drjit's registry id of the shape pointer, not a list index.
    registry = {int(i): shape for i, shape in zip(
        np.array(dr.reinterpret_array(mi.UInt32, scene.shapes_dr())), scene.shapes())}
    for index in np.unique(shape_index[hit]):
        shape = registry.get(int(index))
        # Shape ids are the translator's keys, "NNNNN:/prim/path".
        prim_path = shape.id().split(":", 1)[-1] if shape is not None else ""
        base, r, n, normal_map, f0, _ = _surface(materials, info.stage, prim_path)
        mask = hit & (shape_index == index)
        roughness[mask], ior[mask] = r, n
        if f0 is not None:
            metal_f0[mask] = f0
        albedo[mask] = _lookup(base, uv[mask]) if base.ndim == 3 else base[:3]
        if normal_map is not None:
            normal[mask] = _perturb(normal[mask], dp_du[mask], _lookup(normal_map, uv[mask]))
    position = np.where(hit[..., None], position, np.nan)
    return GBuffer(position, normal, albedo, roughness, ior,
                   np.asarray(translation.camera.origin, dtype=np.float64), metal_f0)


def scene_point_lights(info) -> list:
    """The stage's SphereLights as point lights (position, intensity RGB).

    Raises
    ------
    SceneError
        The stage has lights other than SphereLights (the built-in shader handles point and
        sphere lights only).
    """
    from pxr import Usd, UsdGeom, UsdLux

    from lightsim.exr import xyz_to_rec709
    from lightsim.mitsuba import spectra
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.lights import LightTranslator
    from lightsim.usd.stage import world_matrix
    from lightsim.validate.shader import PointLight

    mi, _ = mitsuba()
    translator = LightTranslator(mi, info, lambda prim, message: None)
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    lights = []
    for prim in info.stage.Traverse():
        if prim.IsA(UsdLux.SphereLight):
            matrix = world_matrix(cache, prim, info)
            position, intensity = translator.point_equivalent(prim, matrix)
            xyz = spectra.K_M * np.trapezoid(intensity[:, None] * spectra.cmfs_xyz(),
                                             spectra.WAVELENGTHS_NM, axis=0)
            lights.append(PointLight(position, xyz_to_rec709(xyz)))
        elif prim.HasAPI(UsdLux.LightAPI) and prim.GetTypeName() != "PortalLight":
            raise SceneError("the built-in shader handles SphereLights only; this light is "
                             f"a {prim.GetTypeName()}", prim_path=str(prim.GetPath()),
                             file=str(info.path))
    if not lights:
        raise SceneError("the scene has no SphereLight for the built-in shader",
                         file=str(info.path))
    return lights
