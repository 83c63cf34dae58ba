"""A USD scene for the real-time viewer: its geometry as glTF, its materials as the reference
shader's parameters, its lights as point lights with the abacus's intensity and flicker, and the
rest of its light baked at the vertices.

Every gprim the renderer draws becomes one glTF mesh (world-space triangles with normals and
uvs, trimesh's GLB writer), named by its index in ``materials``: the material of that mesh as
:func:`lightsim.validate.shader.shade` reads it (linear albedo, a texture or a value; perceptual
roughness; ior, with the varnish's coat term wherever it is not 1, as the ``coat`` model; the
encoded tangent-space normal map). Each texture is a pyramid of levels (``textures``,
shared by the meshes and hypotheses that use it): the capture chain's own mip files where
they are beside the map (from the largest that fits ``TEXTURE_MAX`` pixels a side), else the
map fitted to ``TEXTURE_MAX``, then halved by area averaging in linear light, as the capture
chain's pyramids are (Williams 1983), down to ``TEXTURE_MIN``; the viewer keeps on the GPU
only the level its viewing distance needs (at least a texel a screen pixel), so a room of
captured paintings fits a laptop GPU's memory. Lights are the SphereLights of the
variant as point lights of their luminous intensity in linear Rec.709 (cd, as the validation
tool's built-in shader takes them) and of their scotopic intensity with the rod weights of
their spectrum (:mod:`lightsim.view.scotopic`), each with its abacus entry's flicker over
``FLICKER_S`` seconds at ``FLICKER_HZ`` (its seeded generator), which the viewer plays in a
loop; a flame (a SphereLight not ``treatAsPoint``) carries its radius, and the viewer draws its
sphere with the luminance that gives that intensity, ``L = I / (pi r^2)``; a light with a
luminaire file (``inputs:shaping:ies:file``) carries its intensity table in its own frame.

With the light bake (:mod:`lightsim.view.bake`) the meshes are split until no edge is longer
than ``BAKE_EDGE_M`` (at most ``MESH_FACES_MAX`` triangles a mesh) and every vertex carries
``_IRRADIANCE`` and ``_IRRADIANCEBACK`` (glTF application-specific attributes): what the path
tracer finds reaching it besides the point lights' direct light. That brings a sky
(``DomeLight``, through the window's ``PortalLight``) and its sun into the viewer; distant and
area lights other than spheres are refused, naming the prim.

References
----------
Williams, L. (1983). Pyramidal parametrics. SIGGRAPH 83, 1-11. doi:10.1145/964967.801126
"""

from __future__ import annotations

import base64
import hashlib
import io
from dataclasses import dataclass, field

import numpy as np

from lightsim.errors import SceneError

__all__ = ["TEXTURE_MAX", "TEXTURE_MIN", "texture_pyramid", "FLICKER_S", "FLICKER_HZ", "BAKE_EDGE_M", "MESH_FACES_MAX",
           "SKY_SIZE", "LUMINAIRE_GAMMA_DEG", "LUMINAIRE_C_DEG", "LightNotShown", "ViewerScene",
           "export_view"]

BAKE_EDGE_M = 0.2
"""Longest triangle edge of a mesh whose irradiance is baked at its vertices..."""

MESH_FACES_MAX = 20000
"""... unless that would give it more triangles than this (a garden plane outside the window)."""

TEXTURE_MAX = 2048
"""Longest side of a texture's largest level, pixels (a laptop GPU's budget)."""
TEXTURE_MIN = 256
"""Longest side at which a texture's pyramid stops (the capture chain's smallest mip)."""
FLICKER_S, FLICKER_HZ = 8.0, 30.0


class LightNotShown(SceneError):
    """A light the viewer cannot show (``kind``: its UsdLux type); its hypothesis is left out
    of the viewer, not the whole scene."""

    def __init__(self, message: str, kind: str, **where):
        super().__init__(message, **where)
        self.kind = kind


@dataclass
class ViewerScene:
    """One lighting hypothesis for the viewer: ``glb`` bytes, ``materials`` (one a mesh; a
    map is a key of ``textures``), ``lights`` (position m, intensity RGB cd, flicker series),
    ``camera`` (origin, forward, up, horizontal field of view in degrees, kept whatever the
    canvas's aspect, as the renderer keeps it), ``display`` (the tone mapping's parameters),
    ``baked_rod_weights`` (the rod weights of the baked light; None: not baked), ``sky`` (its
    texture, or None), ``textures`` (key -> ``{"sizes": [[w, h], ...], "levels": [PNG data
    URI, ...]}``, smallest level first)."""

    glb: bytes
    materials: list
    lights: list
    camera: dict
    display: dict = field(default_factory=dict)
    baked_rod_weights: list | None = None
    sky: dict | None = None
    textures: dict = field(default_factory=dict)


def _png_data_uri(image01: np.ndarray, colour: bool) -> str:
    """A [0, 1] image as an 8-bit PNG data URI: sRGB-encoded for a linear colour (the viewer
    decodes it in hardware), as it is for data."""
    from PIL import Image

    encoded = _srgb(image01) if colour else np.clip(image01, 0, 1)
    buffer = io.BytesIO()
    Image.fromarray((encoded * 255 + 0.5).astype(np.uint8)).save(buffer, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def _fitted(image: np.ndarray) -> np.ndarray:
    """(h, w, 3) ``image`` resized (Lanczos, each channel as float) to fit ``TEXTURE_MAX``."""
    from PIL import Image

    h, w = image.shape[:2]
    scale = TEXTURE_MAX / max(h, w)
    if scale >= 1:
        return image
    size = (max(1, int(w * scale)), max(1, int(h * scale)))
    return np.stack([np.asarray(Image.fromarray(np.ascontiguousarray(image[..., c], np.float32),
                                                "F").resize(size, Image.Resampling.LANCZOS))
                     for c in range(image.shape[2])], axis=2)


def _halved(image: np.ndarray) -> np.ndarray:
    """The next pyramid level: means of 2 x 2 blocks (an odd last row or column dropped)."""
    h, w = max(1, image.shape[0] // 2), max(1, image.shape[1] // 2)
    if image.shape[0] < 2 or image.shape[1] < 2:
        return image[::2, ::2]
    return image[:2 * h, :2 * w].reshape(h, 2, w, 2, -1).mean(axis=(1, 3))


def texture_pyramid(image: np.ndarray, colour: bool, mips: list | None = None) -> dict:
    """``{"sizes", "levels"}`` of a linear (colour) or raw (data) (h, w, 3) map in [0, 1]: the
    map fitted to ``TEXTURE_MAX``, halved down to ``TEXTURE_MIN``, smallest first. ``mips``:
    the map's own levels, largest first (the capture chain's ``NAME_mipN.png``, the map
    itself included), used from the first that fits ``TEXTURE_MAX`` on, and halved further
    only below the last of them."""
    levels = [np.asarray(m, np.float64)[..., :3] for m in mips or []
              if max(np.shape(m)[:2]) <= TEXTURE_MAX]
    if not levels:
        levels = [_fitted(np.asarray(image, np.float64)[..., :3])]
    while max(levels[-1].shape[:2]) > TEXTURE_MIN:
        levels.append(_halved(levels[-1]))
    levels.reverse()
    return {"sizes": [[int(v.shape[1]), int(v.shape[0])] for v in levels],
            "levels": [_png_data_uri(v, colour) for v in levels]}


def _texture_key(textures: dict, pyramid: dict) -> str:
    """Store ``pyramid`` in ``textures`` once, under a key of its largest level's bytes."""
    key = hashlib.sha1(pyramid["levels"][-1].encode("ascii")).hexdigest()[:16]
    textures.setdefault(key, pyramid)
    return key


def _srgb(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0, 1)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def _material(materials, stage, prim_path: str, textures: dict) -> dict:
    from lightsim.validate.gbuffer import _bound_surface, _surface, paint_under_coat

    from pxr import UsdShade

    albedo, roughness, ior, normal_map, metal_f0, coat = _surface(materials, stage, prim_path)
    material, surface = _bound_surface(stage, prim_path)
    entry = {"prim": prim_path, "roughness": float(roughness), "ior": float(ior)}
    if metal_f0 is not None:       # a layered metal: GGX with Schlick's Fresnel of its F0
        bound = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath(prim_path)).ComputeBoundMaterial()
        entry.update(metal=str(bound[0].GetPath()), metalF0=[float(c) for c in metal_f0])
    elif coat:          # a varnish: its coat term, as Mitsuba's roughplastic
        from lightsim.validate.shader_export import coat_table

        entry.update(coat=True, **coat_table(roughness, ior))
    if albedo.ndim == 3:
        mips = materials.texture_levels(surface, "diffuseColor", TEXTURE_MAX)
        kind = material.GetPrim().GetAttribute("lightsim:bsdf")
        if kind and kind.Get() == "varnished_paint":     # the paint under its coat, as _surface
            mips = [paint_under_coat(material.GetPrim(), m) for m in mips]
        entry["albedoMap"] = _texture_key(textures, texture_pyramid(albedo, True, mips))
    else:
        entry["albedo"] = [float(c) for c in albedo[:3]]
    if normal_map is not None:
        entry["normalMap"] = _texture_key(textures, texture_pyramid(
            normal_map, False, materials.texture_levels(surface, "normal", TEXTURE_MAX)))
    return entry


def _flicker(source_name: str | None, rank: int) -> list | None:
    import abacus

    if not source_name or source_name not in abacus.names():
        return None
    source = abacus.get(source_name)
    if not source.flicker_regime:
        return None
    return [round(float(v), 4) for v in source.flicker(FLICKER_S, FLICKER_HZ, seed=rank)]


LUMINAIRE_GAMMA_DEG, LUMINAIRE_C_DEG = 1.0, 5.0
"""The viewer's grid of a luminaire's intensity table (nadir angle, C plane)."""


def _luminaire_table(distribution) -> list:
    """(73, 181) rows of C (0 ... 360 by 5 deg) of I / I_peak over gamma (0 ... 180 by 1 deg),
    from :class:`abacus.luminaires.IntensityDistribution`'s own bilinear lookup."""
    gamma = np.arange(0.0, 180.0 + 1e-9, LUMINAIRE_GAMMA_DEG)
    c = np.arange(0.0, 360.0 + 1e-9, LUMINAIRE_C_DEG)
    grid_g, grid_c = np.meshgrid(gamma, c)
    table = distribution.intensity(grid_g, grid_c) / float(distribution.candela.max())
    return [[round(float(v), 5) for v in row] for row in table]


def _point_lights(mi, info) -> list:
    """The visible SphereLights as point lights: position (m), luminous intensity in linear
    Rec.709 (cd), scotopic intensity (scotopic cd) and rod weights, and the flicker of their
    abacus entry (seeded by their rank); a light with a luminaire file carries its peak
    intensity, its table relative to it (:func:`_luminaire_table`) and the rows of its
    world-to-local rotation (the type C frame: nadir along local -Z, C 0 along +X)."""
    from pxr import Usd, UsdGeom, UsdLux

    from lightsim.exr import xyz_to_rec709
    from lightsim.mitsuba import spectra
    from lightsim.usd.lights import LightTranslator
    from lightsim.usd.stage import world_matrix
    from lightsim.view.scotopic import rod_weights, scotopic_intensity

    translator = LightTranslator(mi, info, lambda prim, message: None)
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    lights = []
    for prim in info.stage.Traverse():
        if not prim.IsA(UsdLux.SphereLight) or str(UsdGeom.Imageable(prim).ComputeVisibility()) \
                == UsdGeom.Tokens.invisible:
            continue
        matrix = world_matrix(cache, prim, info)
        position, intensity = translator.point_equivalent(prim, matrix)
        luminaire = translator.luminaire_of(prim)
        table = None
        if luminaire is not None:           # intensity = the peak's; the table, relative
            _, distribution, per_cd = luminaire
            table = _luminaire_table(distribution)
            intensity = per_cd * float(distribution.candela.max())
        xyz = spectra.K_M * np.trapezoid(intensity[:, None] * spectra.cmfs_xyz(),
                                         spectra.WAVELENGTHS_NM, axis=0)
        source = prim.GetAttribute("abacus:source")
        light = {"prim": str(prim.GetPath()), "position": [float(c) for c in position],
                 "intensity": [float(c) for c in xyz_to_rec709(xyz)],
                 "scotopic": scotopic_intensity(intensity),
                 "rodWeights": [float(w) for w in rod_weights(intensity)],
                 "flicker": _flicker(source.Get() if source else None, len(lights))}
        if table is not None:
            rows = matrix[:3, :3] / np.linalg.norm(matrix[:3, :3], axis=1, keepdims=True)
            light.update(distribution=table, toLocal=[[float(v) for v in r] for r in rows])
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
            axis = -matrix[2, :3] / np.linalg.norm(matrix[2, :3])
            light.update(axis=[float(c) for c in axis],
                         cone=[float(np.radians(angle)), float(np.radians(angle * (1 - soft)))])
        lights.append(light)
    return lights


def _refined(positions, faces, normals, uvs, edge_m):
    """A mesh (trimesh, world space, with normals) and its uvs, its triangles split until no
    edge is longer than ``edge_m`` (None: as it is), the normals and uvs interpolated."""
    import trimesh
    from trimesh import remesh

    positions = np.asarray(positions, np.float64)
    normals = np.asarray(normals if normals is not None else np.zeros_like(positions),
                         np.float64)
    faces = np.asarray(faces, np.int64)
    if edge_m:
        corners = positions[faces]
        area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                             corners[:, 2] - corners[:, 0]), axis=1).sum()
        edge_m = max(edge_m, float(np.sqrt(2.0 * area / MESH_FACES_MAX)))
        # trimesh splits the long edges by their xyz and carries the other columns along
        stacked, faces = remesh.subdivide_to_size(np.hstack([positions, normals, uvs]), faces,
                                                  edge_m, max_iter=16)
        positions, normals, uvs = stacked[:, :3], stacked[:, 3:6], stacked[:, 6:8]
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(length > 0, normals / np.maximum(length, 1e-12), normals)
    mesh = trimesh.Trimesh(positions, faces, process=False,
                           vertex_normals=normals if np.any(normals) else None)
    return mesh, uvs


def _mitsuba_scene(mi, translation):
    """(Mitsuba scene, its interior integrator), as ``lightsim render`` makes them."""
    from lightsim.mitsuba.interior import assemble
    from lightsim.render import RenderSettings

    defaults = RenderSettings()
    scene_dict, integrator = assemble(translation.scene, translation.portals,
                                      defaults.max_depth, defaults.rr_depth,
                                      defaults.rr_threshold)
    if integrator is None:
        raise SceneError("the viewer's light bake needs a JIT variant of Mitsuba "
                         "(llvm_ad_spectral): this machine fell back to a scalar one")
    return mi.load_dict(scene_dict), integrator


SKY_SIZE = (128, 64)
"""Width and height of the sky's equirectangular texture (the sun's disk is not in it)."""


def _sky_texture(mi, scene, integrator) -> dict | None:
    """The sky as the viewer's background: ``{"width", "height", "rgba": base64 float16}``,
    rows from the zenith, columns ``u = atan2(x, -z) / 2 pi + 1/2`` (linear Rec.709 cd/m^2,
    scotopic cd/m^2 in alpha); None without a sky."""
    import drjit as dr

    from lightsim.exr import xyz_to_rec709
    from lightsim.view.bake import viewer_sensitivities

    sky = integrator.sky if getattr(integrator, "n_portals", 0) else scene.environment()
    if sky is None:
        return None
    width, height = SKY_SIZE
    u, v = np.meshgrid((np.arange(width) + 0.5) / width, (np.arange(height) + 0.5) / height)
    phi, theta = (u - 0.5) * 2 * np.pi, v * np.pi
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)],
                 -1).reshape(-1, 3)
    si = dr.zeros(mi.SurfaceInteraction3f, len(d))
    si.wi = mi.Vector3f(*(-d.T).astype(np.float32))
    grid = np.arange(360.0, 831.0, 5.0)
    radiance = []
    for group in np.array_split(grid, int(np.ceil(len(grid) / 4))):
        si.wavelengths = mi.Spectrum(*[float(x) for x in np.resize(group, 4)])
        radiance.append(np.array(sky.eval(si)).T[:, :len(group)])
    radiance = np.concatenate(radiance, axis=1)                         # (N, 95)
    weights = viewer_sensitivities()[(grid - 360).astype(int)]                # (95, 4)
    values = np.trapezoid(radiance[:, :, None] * weights[None], grid, axis=1)
    values[:, :3] = xyz_to_rec709(values[:, :3])
    rgba = values.reshape(height, width, 4).astype(np.float16)
    return {"width": width, "height": height,
            "rgba": base64.b64encode(rgba.tobytes()).decode("ascii")}


def _bake(scene, integrator, meshes, settings: dict, metals=()) -> list:
    """Every mesh's ``_IRRADIANCE`` (front) and ``_IRRADIANCEBACK`` vertex attributes:
    :mod:`lightsim.view.bake`'s irradiance, linear Rec.709 and scotopic lux (the back of an
    open mesh with an eighth of the rays, as it is seen from outside the room if at all; of a
    closed mesh, never seen, zero), and for the meshes in ``metals`` ``_MOMENTX``, ``_MOMENTY``
    and ``_MOMENTZ``, the first moment of the front's light (the sun's along its direction),
    from which the viewer reflects the light of the mirror direction; the triangles across a
    sunlit patch's edge are split (:func:`lightsim.view.bake.refine_sun_edges`). Returns the
    baked light's rod weights (:func:`lightsim.view.scotopic.rod_weights`)."""
    import trimesh

    from lightsim.mitsuba.interior import scene_flames
    from lightsim.progress import PassProgress
    from lightsim.view.bake import (BAKE_SPP, SMOOTH_M, inset_points, irradiance_at,
                                    refine_sun_edges, smooth_coplanar, sun_irradiance_at)
    from lightsim.view.scotopic import rod_weights

    flames = [(np.asarray(f.centre, float), float(f.radius)) for f in scene_flames(scene)]
    fronts, backs = [], []
    for index, (mesh, _) in enumerate(meshes):
        n = np.asarray(mesh.vertex_normals, np.float64)
        inset = inset_points(mesh.vertices, mesh.faces)
        fronts.append((index, 0, inset, n))
        if not trimesh.Trimesh(mesh.vertices, mesh.faces).is_watertight:
            backs.append((index, 1, inset, -n))
    spp = int(settings.get("spp", BAKE_SPP))
    seed = int(settings.get("seed", 0))
    owners, traced, sun, moments = [], [], [], []
    total = sum(len(p) for *_, p, _ in fronts + backs)
    with PassProgress(total, enabled=bool(settings.get("progress")),
                      what=f"baking {settings.get('label', 'the light')}",
                      unit="vertices") as progress:
        for group, rays in ((fronts, spp), (backs, max(8, spp // 8))):
            if not group:
                continue
            t, s, spectrum, m = irradiance_at(scene, integrator,
                                              np.concatenate([g[2] for g in group]),
                                              np.concatenate([g[3] for g in group]), rays,
                                              seed + len(owners), progress, flames,
                                              moments=True)
            if not owners:
                colour = spectrum           # the light of the room's visible side
            owners += [(index, side, len(p)) for index, side, p, _ in group]
            traced.append(t)
            sun.append(s)
            moments.append(m.reshape(len(m), 12))
    points = np.concatenate([g[2] for g in fronts + backs])
    normals = np.concatenate([g[3] for g in fronts + backs])
    traced, sun = np.concatenate(traced), np.concatenate(sun)
    # the moments are filtered with the irradiance, as one field
    smoothed = smooth_coplanar(points, normals, np.hstack([traced, np.concatenate(moments)]),
                               float(settings.get("smooth_m", SMOOTH_M)))
    per_mesh, start = {}, 0
    for index, side, count in owners:
        rows = slice(start, start + count)
        start += count
        per_mesh.setdefault(index, {})[side] = (smoothed[rows, :4], sun[rows],
                                                smoothed[rows, 4:])
    sun_direction = (np.asarray(integrator.sun_dir, np.float64)     # zero without a sun
                     if getattr(integrator, "n_portals", 0) and getattr(integrator, "sun", False)
                     else np.zeros(3))

    def sun_at(p, n):
        return sun_irradiance_at(scene, integrator, p, n)[0]

    for index, sides in per_mesh.items():
        mesh, uvs = meshes[index]
        front, front_sun, front_moment = sides[0]
        back = sides[1][0] + sides[1][1] if 1 in sides else np.zeros_like(front)
        mesh, uvs, values = refine_sun_edges(mesh, uvs, {"traced": front, "sun": front_sun,
                                                         "back": back, "moment": front_moment},
                                             sun_at)
        mesh.vertex_attributes["_IRRADIANCE"] = (values["traced"] + values["sun"]).astype(
            np.float32)
        mesh.vertex_attributes["_IRRADIANCEBACK"] = values["back"].astype(np.float32)
        if index in metals:
            moment = values["moment"].reshape(-1, 3, 4) + sun_direction[None, :, None] * \
                values["sun"][:, None, :]
            for axis, name in enumerate("XYZ"):
                mesh.vertex_attributes[f"_MOMENT{name}"] = moment[:, axis].astype(np.float32)
        meshes[index] = (mesh, uvs)
    return [float(w) for w in rod_weights(colour)]


def export_view(scene_path, variants: dict | None = None, camera: str | None = None,
                bake: dict | None = None) -> ViewerScene:
    """The viewer's scene for one variant selection (see the module's docstring).

    ``bake``: None for the point lights alone, or the settings of the light bake
    (:mod:`lightsim.view.bake`: ``spp``, ``edge_m``, ``smooth_m``, ``seed``, ``progress``),
    which also brings the sky and the sun of a daylight hypothesis into the viewer.

    Raises
    ------
    SceneError
        A light the viewer cannot show (a distant or area light; a sky without the bake), or
        a gprim it cannot export, naming the prim.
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
    shown = ("SphereLight", "PortalLight") + (("DomeLight",) if bake is not None else ())
    for prim in info.stage.Traverse():
        if prim.HasAPI(UsdLux.LightAPI) and prim.GetTypeName() not in shown and str(
                UsdGeom.Imageable(prim).ComputeVisibility()) != UsdGeom.Tokens.invisible:
            raise LightNotShown(f"the viewer shows point lights{' and a sky' if bake else ''}; "
                                f"a {prim.GetTypeName()} is not in it yet"
                                + ("" if bake else " (the sky needs the light bake)"),
                                prim_path=str(prim.GetPath()), file=str(scene_path),
                                kind=prim.GetTypeName())
    materials = MaterialTranslator(mi, info, lambda prim, message: None)
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    meshes, entries, textures = [], [], {}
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
            uvs = geometry.uvs if geometry.uvs is not None else np.zeros(
                (len(geometry.positions), 2))
            mesh, uvs = _refined(geometry.positions, geometry.faces, geometry.normals, uvs,
                                 bake and bake.get("edge_m", BAKE_EDGE_M))
        meshes.append((mesh, np.asarray(uvs, np.float64)))
        entries.append(_material(materials, info.stage, str(prim.GetPath()), textures))
    if not entries:
        raise SceneError("the scene has nothing the viewer can show", file=str(scene_path))
    baked = sky = None
    if bake is not None:
        mitsuba_scene, integrator = _mitsuba_scene(mi, translation)
        baked = _bake(mitsuba_scene, integrator, meshes, bake,
                      metals={i for i, entry in enumerate(entries) if entry.get("metal")})
        sky = _sky_texture(mi, mitsuba_scene, integrator)
    scene = trimesh.Scene()
    for index, (mesh, uv) in enumerate(meshes):
        # the reader's uv has v down (Mitsuba's, glTF's); trimesh's has v up, as USD's st,
        # and its glTF writer flips it back
        mesh.visual = trimesh.visual.TextureVisuals(uv=np.column_stack([uv[:, 0],
                                                                        1.0 - uv[:, 1]]))
        scene.add_geometry(mesh, geom_name=str(index), node_name=str(index))
    lights = _point_lights(mi, info)
    cam = translation.camera
    view = {"origin": [float(c) for c in cam.origin], "forward": [float(c) for c in cam.forward],
            "up": [float(c) for c in cam.up], "fov_x_deg": float(cam.fov_x_deg)}
    return ViewerScene(scene.export(file_type="glb", include_normals=True), entries, lights,
                       view, baked_rod_weights=baked, sky=sky, textures=textures)
