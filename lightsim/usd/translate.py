"""A composed USD stage to a Mitsuba scene dictionary.

Traverses the stage (instance proxies included, invisible prims and guide/proxy purposes
skipped), turns gprims into meshes with their bound materials, lights into emitters and the
chosen camera into a sensor. Whatever cannot be represented is reported once per prim; invalid
data raises :class:`lightsim.errors.SceneError` naming the prim and the file.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from lightsim.errors import SceneError
from lightsim.mitsuba import spectra
from lightsim.usd.camera import CameraView, find_camera, read_camera
from lightsim.usd.geometry import AnalyticSphere, read_gprim
from lightsim.usd.lights import LIGHT_TYPES, LightTranslator
from lightsim.usd.materials import MaterialTranslator
from lightsim.usd.stage import StageInfo, world_matrix

__all__ = ["PAINTING_ATTRIBUTE", "Translation", "painting_of", "read_portal", "translate_stage",
           "scaled_emitter", "sensor_dict"]

LOGGER = logging.getLogger(__name__)

_SKIPPED_TYPES = {"Xform", "Scope", "Material", "Shader", "NodeGraph", "GeomSubset", "", "Camera"}


@dataclass
class Translation:
    """The Mitsuba scene description of a stage, with what was learnt on the way.

    Attributes
    ----------
    scene : dict
        Mitsuba ``load_dict`` input without the sensor and integrator.
    camera : CameraView
    warnings : list of (prim path, message)
    lights : list of dict
        One entry per emitter: prim, Mitsuba type, photometric quantity and unit.
    counts : dict
        Number of shapes, triangles and emitters.
    portals : list of lightsim.mitsuba.interior.Portal
        The stage's ``PortalLight`` openings, in metres (see :func:`read_portal`).
    """

    scene: dict
    camera: CameraView
    warnings: list = field(default_factory=list)
    lights: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    portals: list = field(default_factory=list)


def _mesh_object(mi, name, mesh, bsdf, emitter=None):
    props = mi.Properties()
    props["bsdf"] = bsdf
    if emitter is not None:
        props["emitter"] = emitter
    shape = mi.Mesh(name, len(mesh.positions), len(mesh.faces), props=props,
                    has_vertex_normals=mesh.normals is not None,
                    has_vertex_texcoords=mesh.uvs is not None)
    params = mi.traverse(shape)
    buffers = {"vertex_positions": mesh.positions, "faces": mesh.faces,
               "vertex_normals": mesh.normals, "vertex_texcoords": mesh.uvs}
    for key, data in buffers.items():
        if data is not None:
            # The buffer type differs between JIT (mi.Float) and scalar (dr.scalar.ArrayXf).
            params[key] = type(params[key])(np.ascontiguousarray(data).ravel())
    params.update()
    return shape


PAINTING_ATTRIBUTE = "lightsim:support"
"""A prim carrying this attribute (``wood`` or ``canvas``) is a painting; its gprims are its
surface."""


def painting_of(prim) -> str | None:
    """Path of the painting whose painted surface a gprim is, or None.

    The painted surface is every gprim below a prim carrying ``lightsim:support``, except those
    below a child named ``Frame``. A painting asset referenced into a scene's painting carries
    the attribute too: the outermost such prim (the painting in the room, with its title) wins.
    """
    below, found = [], None
    while prim and prim.GetPath() != prim.GetPath().absoluteRootPath:
        if prim.HasAttribute(PAINTING_ATTRIBUTE):
            found = None if "Frame" in below else str(prim.GetPath())
        below.append(prim.GetName())
        prim = prim.GetParent()
    return found


def read_portal(prim, matrix):
    """A ``UsdLux.PortalLight`` as a :class:`lightsim.mitsuba.interior.Portal`: the rectangle
    ``inputs:width`` x ``inputs:height`` in its local XY plane; light enters along its local -Z,
    so +Z points out of the room."""
    from lightsim.mitsuba.interior import Portal

    width = prim.GetAttribute("inputs:width").Get()
    height = prim.GetAttribute("inputs:height").Get()
    width = 1.0 if width is None else float(width)
    height = 1.0 if height is None else float(height)
    if not (np.isfinite(width) and np.isfinite(height) and width > 0 and height > 0):
        raise SceneError(f"PortalLight size {width} x {height} must be positive",
                         prim_path=str(prim.GetPath()))
    centre = matrix[3, :3]
    half_u, half_v = matrix[0, :3] * width / 2, matrix[1, :3] * height / 2
    outward = np.cross(half_u, half_v)
    if np.linalg.norm(outward) == 0:
        raise SceneError("PortalLight transform is degenerate", prim_path=str(prim.GetPath()))
    outward = outward / np.linalg.norm(outward)
    as_tuple = lambda v: tuple(float(c) for c in v)  # noqa: E731
    return Portal(as_tuple(centre), as_tuple(half_u), as_tuple(half_v), as_tuple(outward))


def translate_stage(info: StageInfo, camera_path: str | None = None,
                    white_paintings: bool = False,
                    emitter_scales: dict | None = None) -> Translation:
    """Translate the composed stage of ``info``.

    Parameters
    ----------
    info : StageInfo
        From :func:`lightsim.usd.stage.open_stage` (variants already applied).
    camera_path : str, optional
        Camera prim path; the first camera by default.
    white_paintings : bool
        Give the paintings' canvases (not their frames) a white Lambertian BSDF: the probe
        whose luminance L gives the illuminance on the painting, E = pi L.
    emitter_scales : dict, optional
        ``{light prim path: factor}``: those lights' emission multiplied by the factor (a
        flame's flicker at one instant; 0 turns a light off). A path that is no light of the
        stage is a SceneError.
    """
    from pxr import Usd, UsdGeom, UsdLux

    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    stage = info.stage
    warnings: list[tuple[str, str]] = []
    warned: set[str] = set()

    def warn(prim, message):
        path = str(prim.GetPath())
        if path not in warned:
            warned.add(path)
            warnings.append((path, message))
            LOGGER.warning("%s: %s", path, message)

    xform_cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    camera = read_camera(find_camera(stage, camera_path, info), xform_cache, info)
    materials = MaterialTranslator(mi, info, warn)
    lights = LightTranslator(mi, info, warn)
    scene: dict = {"type": "scene"}
    white = mi.load_dict({"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": 1.0}})
    n_triangles = n_shapes = n_emitters = 0
    portals = []
    scaled: set = set()
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        imageable = UsdGeom.Imageable(prim)
        if imageable and str(imageable.ComputeVisibility()) == UsdGeom.Tokens.invisible:
            continue
        if imageable and str(imageable.ComputePurpose()) in ("guide", "proxy"):
            continue
        type_name = str(prim.GetTypeName())
        key = f"{len(scene):05d}:{prim.GetPath()}"
        if type_name == "PortalLight":
            portals.append(read_portal(prim, world_matrix(xform_cache, prim, info)))
            continue
        if type_name in LIGHT_TYPES:
            matrix = world_matrix(xform_cache, prim, info)
            scene[key] = LIGHT_TYPES[type_name](lights, prim, matrix)
            if emitter_scales and str(prim.GetPath()) in emitter_scales:
                scene[key] = scaled_emitter(scene[key], emitter_scales[str(prim.GetPath())])
                scaled.add(str(prim.GetPath()))
                if scene[key] is None:
                    del scene[key]
            n_emitters += 1
            continue
        if prim.HasAPI(UsdLux.LightAPI) or prim.HasAPI(UsdLux.MeshLightAPI):
            warn(prim, f"{type_name or 'prim'} with LightAPI/MeshLightAPI is not supported; its "
                 "emission is dropped")
        if type_name in _SKIPPED_TYPES or not prim.IsA(UsdGeom.Gprim):
            if prim.IsA(UsdGeom.Gprim):
                warn(prim, f"{type_name} is not supported; it is not rendered")
            continue
        matrix = world_matrix(xform_cache, prim, info)
        bsdf, emissive = materials.bsdf_for(prim)
        if white_paintings and painting_of(prim):
            bsdf = white
            emissive = None
        geometry = read_gprim(prim, matrix, info, warn, materials.uv_primvar_for(prim))
        if geometry is None:
            if type_name not in ("Mesh",):
                warn(prim, f"{type_name} is not supported; it is not rendered")
            continue
        emitter = None
        if emissive is not None:
            radiance = spectra.rgb_emission_spectrum(emissive, 1.0)
            emitter = mi.load_dict({"type": "area", "radiance": spectra.mitsuba_spectrum(radiance)})
            n_emitters += 1
        if isinstance(geometry, AnalyticSphere):
            entry = {"type": "sphere", "center": [float(c) for c in geometry.center],
                     "radius": geometry.radius, "bsdf": bsdf}
            if emitter is not None:
                entry["emitter"] = emitter
            scene[key] = entry
        else:
            scene[key] = _mesh_object(mi, str(prim.GetPath()), geometry, bsdf, emitter)
            n_triangles += len(geometry.faces)
        n_shapes += 1
    missing = sorted(set(emitter_scales or {}) - scaled)
    if missing:
        raise SceneError(f"no light to scale at {', '.join(missing)}", prim_path=missing[0],
                         file=str(info.path))
    if n_shapes == 0 and n_emitters == 0:
        raise SceneError("the stage has nothing to render (no gprims, no lights)",
                         file=str(info.path))
    if n_emitters == 0:
        LOGGER.warning("%s: the stage has no lights; the image will be black", info.path)
    return Translation(scene=scene, camera=camera, warnings=warnings, lights=lights.report,
                       counts={"shapes": n_shapes, "triangles": n_triangles,
                               "emitters": n_emitters, "portals": len(portals)},
                       portals=portals)


def scaled_emitter(entry: dict, factor: float) -> dict | None:
    """A translated light's Mitsuba dict with its emission (``radiance``, ``intensity`` or
    ``irradiance`` spectrum, of the emitter or of its emitting shape) times ``factor``. At 0 an
    emitting shape keeps its geometry and loses its emitter, and a bare emitter is None (to be
    left out: Mitsuba refuses a spectrum of no power)."""
    if float(factor) == 0.0:
        if isinstance(entry.get("emitter"), dict):
            return {k: v for k, v in entry.items() if k != "emitter"}
        return None
    def scaled(spectrum: dict) -> dict:
        values = np.array([float(v) for v in spectrum["values"].split(",")]) * float(factor)
        return {**spectrum, "values": ", ".join(f"{v:.9g}" for v in values)}

    entry = dict(entry)
    if isinstance(entry.get("emitter"), dict):
        entry["emitter"] = scaled_emitter(entry["emitter"], factor)
        return entry
    for name in ("radiance", "intensity", "irradiance"):
        if isinstance(entry.get(name), dict) and "values" in entry[name]:
            entry[name] = scaled(entry[name])
            return entry
    raise SceneError(f"a {entry.get('type')} light's emission cannot be scaled")


def sensor_dict(camera: CameraView, width: int, height: int, spp: int, rfilter: str = "gaussian",
                film: dict | None = None):
    """The Mitsuba sensor for a camera view; its film is lightsim's XYZ ``hdrfilm``
    (:func:`lightsim.mitsuba.film.xyz_film`) unless ``film`` is given."""
    from lightsim.mitsuba.film import xyz_film
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    origin = [float(c) for c in camera.origin]
    target = [float(o + f) for o, f in zip(camera.origin, camera.forward)]
    up = [float(c) for c in camera.up]
    # Mitsuba's look_at frame has +X to the image's left; its image x runs right like USD's.
    to_world = mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up)
    film = film or xyz_film(width, height, rfilter)
    sensor = {"to_world": to_world, "near_clip": camera.near_m, "far_clip": camera.far_m,
              "film": film, "sampler": {"type": "independent", "sample_count": int(spp)}}
    if camera.ortho_width_m is not None:
        half_w = camera.ortho_width_m / 2.0
        sensor["type"] = "orthographic"
        sensor["to_world"] = to_world @ mi.ScalarTransform4f().scale(
            [half_w, half_w * height / width, 1.0])
        return sensor
    fov_x = float(camera.fov_x_deg)
    if abs(camera.aspect - width / height) > 1e-3:
        LOGGER.info("image aspect %.4f differs from the aperture's %.4f; the horizontal field of "
                    "view is kept", width / height, camera.aspect)
    sensor.update({"type": "thinlens" if camera.aperture_radius_m > 0 else "perspective",
                   "fov": fov_x, "fov_axis": "x"})
    if camera.aperture_radius_m > 0:
        sensor["aperture_radius"] = camera.aperture_radius_m
        sensor["focus_distance"] = camera.focus_distance_m
    return sensor
