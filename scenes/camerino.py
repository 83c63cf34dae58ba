"""A parametric model of the camerino of Villa d'Este at Tivoli, written as a USD stage.

The room is plausible rather than surveyed (the surveyed plan is future work): 4.6 m (east-west)
by 5.2 m (north-south), 4.2 m high, plastered walls, a terracotta floor of 30 cm tiles, a wooden
coffered ceiling, an east window (1.0 x 1.6 m, sill at 1.0 m) with two outward shutters, and a
door in the west wall. Titian's portrait of Alfonso I d'Este (canvas 984 x 1270 mm, in a frame of
1230 x 1540 mm) hangs on the north wall above a credenza; two placeholders hang on the west and
south walls. A visitor's camera stands 3 m from the portrait at an eye height of 1.6 m.

Conventions: metres (``metersPerUnit = 1``), +Y up, -Z is north, +X east.

Variant sets:

* ``lighting`` on ``/Camerino`` (see ``LIGHTING``): ``day`` (sun and sky of 15 June 1572,
  Julian calendar, 09:00 local mean time, through the open window), ``day_morning`` (07:30),
  ``day_noon`` (12:00), ``day_overcast`` (CIE overcast sky, 10 klx), ``night_candles`` (six
  beeswax candles), ``night_torches`` (two white wax torches), ``night_oil_lamps`` (three
  olive-oil lamps) and ``museum_led`` (two 3000 K LED spots). Each lighting variant selects the
  shutters' variant, which ``--variant shutters=...`` overrides.
* ``shutters`` on ``/Camerino/Window``: ``open`` and ``closed``.

``build_camerino()`` writes the same bytes every time (textures included), so the committed file
can be checked against a rebuild.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

__all__ = ["ROOM", "PAINTINGS", "DEFAULT_SCENE", "build_camerino"]

DEFAULT_SCENE = Path(__file__).with_name("camerino.usda")

ROOM = {"width_m": 4.6, "depth_m": 5.2, "height_m": 4.2, "eye_height_m": 1.6,
        "viewing_distance_m": 3.0}
"""Room size (x, z, y) and the visitor's eye height and distance to the portrait."""

PAINTINGS = {
    "Alfonso": {"title": "Titian, Portrait of Alfonso I d'Este", "wall": "north",
                "canvas_mm": (984, 1270), "frame_mm": (1230, 1540), "centre_height_m": 1.95,
                "along_m": 0.0, "texture": "alfonso_placeholder.png", "support": "canvas"},
    "WestPlaceholder": {"title": "placeholder (landscape)", "wall": "west",
                        "canvas_mm": (1500, 1200), "frame_mm": (1700, 1400),
                        "centre_height_m": 2.0, "along_m": -1.2,
                        "texture": "landscape_placeholder.png", "support": "canvas"},
    "SouthPlaceholder": {"title": "placeholder (devotional panel)", "wall": "south",
                         "canvas_mm": (800, 1000), "frame_mm": (960, 1160),
                         "centre_height_m": 1.9, "along_m": 0.0,
                         "texture": "madonna_placeholder.png", "support": "wood"},
}
"""Paintings: sizes (width, height) in mm, placement, placeholder texture, support."""

WALL_YAW_DEG = {"north": 0.0, "south": 180.0, "west": 90.0, "east": -90.0}
"""Rotation about +Y that turns an asset facing +z towards the room from each wall."""

IOR_BY_SUPPORT = {"wood": 1.55, "canvas": 1.45}
"""Refractive index of the varnished paint layer by support."""


def _quad(stage, path, corners, st=None, material=None):
    from pxr import UsdGeom, Vt

    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([tuple(map(float, c)) for c in corners]))
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    xs, ys, zs = zip(*corners)
    mesh.CreateExtentAttr([(min(xs), min(ys), min(zs)), (max(xs), max(ys), max(zs))])
    if st is not None:
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", _sdf().ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
        primvar.Set([tuple(map(float, uv)) for uv in st])
    if material is not None:
        _bind(mesh, material)
    return mesh


def _sdf():
    from pxr import Sdf

    return Sdf


def _box(stage, path, centre, size, material=None):
    """An axis-aligned box mesh (24 vertices, per-face st)."""
    from pxr import UsdGeom

    cx, cy, cz = centre
    hx, hy, hz = (s / 2 for s in size)
    corner = lambda sx, sy, sz: (cx + sx * hx, cy + sy * hy, cz + sz * hz)  # noqa: E731
    faces = [  # outward, counter-clockwise
        [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
        [(1, -1, -1), (-1, -1, -1), (-1, 1, -1), (1, 1, -1)],
        [(1, -1, 1), (1, -1, -1), (1, 1, -1), (1, 1, 1)],
        [(-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1)],
        [(-1, 1, 1), (1, 1, 1), (1, 1, -1), (-1, 1, -1)],
        [(-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1)],
    ]
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([corner(*v) for face in faces for v in face])
    mesh.CreateFaceVertexCountsAttr([4] * 6)
    mesh.CreateFaceVertexIndicesAttr(list(range(24)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr([corner(-1, -1, -1), corner(1, 1, 1)])
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "st", _sdf().ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
    ).Set([(0, 0), (1, 0), (1, 1), (0, 1)] * 6)
    if material is not None:
        _bind(mesh, material)
    return mesh


def _bind(gprim, material):
    from pxr import UsdShade

    UsdShade.MaterialBindingAPI.Apply(gprim.GetPrim()).Bind(material)


def _material(stage, path, diffuse=(0.5, 0.5, 0.5), texture=None, roughness=0.5, ior=1.5,
              metallic=0.0, st_scale=None):
    """A UsdPreviewSurface material, optionally with an sRGB diffuse texture."""
    from pxr import Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    surface.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(ior))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(metallic))
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    if texture is None:
        surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(tuple(diffuse))
        return material
    reader = UsdShade.Shader.Define(stage, f"{path}/StReader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    st_source = reader.ConnectableAPI()
    st_output = "result"
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    if st_scale is not None:
        transform = UsdShade.Shader.Define(stage, f"{path}/StTransform")
        transform.CreateIdAttr("UsdTransform2d")
        transform.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(st_source, "result")
        transform.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(tuple(st_scale))
        transform.CreateOutput("result", Sdf.ValueTypeNames.Float2)
        st_source = transform.ConnectableAPI()
    image = UsdShade.Shader.Define(stage, f"{path}/Albedo")
    image.CreateIdAttr("UsdUVTexture")
    image.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(f"./textures/{texture}"))
    image.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
    image.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    image.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    image.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st_source, st_output)
    image.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        image.ConnectableAPI(), "rgb")
    return material


def _wall_frame(wall, along, height, width_half, depth_offset):
    """Map (u along the wall, v up, w into the room) to world, per wall."""
    w, d = ROOM["width_m"] / 2, ROOM["depth_m"] / 2
    if wall == "north":
        return lambda u, v, n: (along + u, v, -d + depth_offset + n)
    if wall == "south":
        return lambda u, v, n: (along - u, v, d - depth_offset - n)
    if wall == "west":
        return lambda u, v, n: (-w + depth_offset + n, v, along - u)
    if wall == "east":
        return lambda u, v, n: (w - depth_offset - n, v, along + u)
    raise ValueError(wall)


FIT_TOLERANCE = 0.02
"""An asset within 2 % of the documented canvas size is hung at its own size."""


def asset_size_mm(path: Path) -> tuple[float, float]:
    """(width, height) in mm of a painting asset: its ``lightsim:size_mm``, or the extent of
    its meshes.

    Raises
    ------
    ValueError
        The file cannot be opened, or says nothing of its size.
    """
    from pxr import Usd, UsdGeom

    if not Path(path).is_file():
        raise ValueError(f"{path}: no such painting asset")
    stage = Usd.Stage.Open(str(path))
    if stage is None or not stage.GetDefaultPrim():
        raise ValueError(f"{path}: not a USD painting asset (no default prim)")
    root = stage.GetDefaultPrim()
    size = root.GetAttribute("lightsim:size_mm").Get() if root.HasAttribute(
        "lightsim:size_mm") else None
    if size is not None:
        return float(size[0]), float(size[1])
    box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeUntransformedBound(
        root).ComputeAlignedRange()
    if box.IsEmpty():
        raise ValueError(f"{path}: the asset has no lightsim:size_mm and no geometry")
    scale = UsdGeom.GetStageMetersPerUnit(stage) * 1000.0
    return float(box.GetSize()[0] * scale), float(box.GetSize()[1] * scale)


def asset_fit(name: str, size_mm, keep_size: bool = False) -> dict:
    """How an asset of ``size_mm`` hangs in painting ``name``'s frame: centred on the canvas,
    scaled uniformly to fit the documented canvas unless within ``FIT_TOLERANCE`` of it or
    ``keep_size``; with the difference, said in words."""
    cw, ch = PAINTINGS[name]["canvas_mm"]
    aw, ah = size_mm
    difference = (aw / cw - 1.0, ah / ch - 1.0)
    close = max(abs(d) for d in difference) <= FIT_TOLERANCE
    scale = 1.0 if close or keep_size else min(cw / aw, ch / ah)
    note = (f"{name}: the asset is {aw:.0f} x {ah:.0f} mm, the documented canvas {cw:.0f} x "
            f"{ch:.0f} mm ({100 * difference[0]:+.1f} % / {100 * difference[1]:+.1f} %)")
    if not close:
        note += (f"; hung at its measured size, centred" if keep_size else
                 f"; scaled {scale:.4g}x to fit the frame (--keep-size hangs it as measured)")
    return {"scale": scale, "size_mm": (aw, ah), "difference": difference, "note": note}


def _painting(stage, root, name, spec, looks, frame_material, asset=None):
    from pxr import Kind, Sdf, Usd, UsdGeom

    xform = UsdGeom.Xform.Define(stage, f"{root}/{name}")
    prim = xform.GetPrim()
    Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
    prim.CreateAttribute("lightsim:title", Sdf.ValueTypeNames.String).Set(spec["title"])
    prim.CreateAttribute("lightsim:support", Sdf.ValueTypeNames.Token).Set(spec["support"])
    cw, ch = (v / 1000.0 for v in spec["canvas_mm"])
    fw, fh = (v / 1000.0 for v in spec["frame_mm"])
    at = _wall_frame(spec["wall"], spec["along_m"], 0, 0, 0.0)
    y0 = spec["centre_height_m"]
    if asset:
        # The asset is in millimetres with its lower-left corner at the origin, facing +z:
        # scale it to metres (and to the frame, see asset_fit), centre it on the canvas, 3 cm
        # proud of the wall. The reference itself is authored on the layer once the stage is
        # closed (see build_camerino).
        canvas = UsdGeom.Xform.Define(stage, f"{root}/{name}/Canvas")
        aw, ah = (asset["scale"] * v / 1000.0 for v in asset["size_mm"])
        api = UsdGeom.XformCommonAPI(canvas)
        api.SetTranslate(tuple(float(c) for c in at(-aw / 2, y0 - ah / 2, 0.03)))
        api.SetRotate((0.0, WALL_YAW_DEG[spec["wall"]], 0.0))
        api.SetScale((0.001 * asset["scale"],) * 3)
        prim.CreateAttribute("lightsim:asset_size_mm", Sdf.ValueTypeNames.Float2).Set(
            tuple(float(v) for v in asset["size_mm"]))
        prim.CreateAttribute("lightsim:asset_scale", Sdf.ValueTypeNames.Float).Set(
            float(asset["scale"]))
    else:
        paint = _material(stage, f"{looks}/{name}Paint", texture=spec["texture"], roughness=0.35,
                          ior=IOR_BY_SUPPORT[spec["support"]])
        _quad(stage, f"{root}/{name}/Canvas",
              [at(-cw / 2, y0 - ch / 2, 0.03), at(cw / 2, y0 - ch / 2, 0.03),
               at(cw / 2, y0 + ch / 2, 0.03), at(-cw / 2, y0 + ch / 2, 0.03)],
              st=[(0, 0), (1, 0), (1, 1), (0, 1)], material=paint)
    UsdGeom.Xform.Define(stage, f"{root}/{name}/Frame")
    border_w, border_h = (fw - cw) / 2, (fh - ch) / 2
    depth = 0.06
    for part, (u, v, su, sv) in {
        "Top": (0.0, y0 + ch / 2 + border_h / 2, fw, border_h),
        "Bottom": (0.0, y0 - ch / 2 - border_h / 2, fw, border_h),
        "Left": (-cw / 2 - border_w / 2, y0, border_w, ch),
        "Right": (cw / 2 + border_w / 2, y0, border_w, ch),
    }.items():
        centre = at(u, v, depth / 2)
        size_x, size_z = (su, depth) if spec["wall"] in ("north", "south") else (depth, su)
        _box(stage, f"{root}/{name}/Frame/{part}", centre, (size_x, sv, size_z), frame_material)


def _candle(stage, path, base, looks_wax, looks_brass, stick_height=0.25):
    """Candlestick, candle and flame (the abacus entry's SphereLight above the wick)."""
    from pxr import UsdGeom

    import abacus
    from scenes.lights import author_light

    x, y, z = base
    UsdGeom.Xform.Define(stage, path)
    _box(stage, f"{path}/Stick", (x, y + stick_height / 2, z), (0.05, stick_height, 0.05),
         looks_brass)
    wax_h = 0.20
    _box(stage, f"{path}/Wax", (x, y + stick_height + wax_h / 2, z), (0.022, wax_h, 0.022),
         looks_wax)
    author_light(stage, f"{path}/Flame", abacus.get("candle/beeswax"),
                 (x, y + stick_height + wax_h, z))


def _sky(stage, source, **attributes):
    from pxr import Sdf, UsdLux

    import abacus
    from scenes.lights import author_usdlux_values

    dome = UsdLux.DomeLight.Define(stage, "/Camerino/Lights/Sky")
    prim = dome.GetPrim()
    prim.CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(source)
    from dataclasses import replace

    entry = abacus.get(source)
    if "illuminance_lx" in attributes:      # the level this prim asks for, not the entry's
        entry = replace(entry, illuminance_lx=attributes["illuminance_lx"])
    author_usdlux_values(dome, entry)
    prim.CreateAttribute("abacus:north", Sdf.ValueTypeNames.Float3).Set((0.0, 0.0, -1.0))
    for key, value in attributes.items():
        kind = Sdf.ValueTypeNames.Float if isinstance(value, float) else Sdf.ValueTypeNames.String
        prim.CreateAttribute(f"abacus:{key}", kind).Set(value)


def _sun_sky(time: str):
    def build(stage, props):
        _sky(stage, "daylight/sun-sky", date=DAY["date"], calendar=DAY["calendar"], time=time,
             turbidity=3.0)
    return build


def _overcast(stage, props):
    _sky(stage, "daylight/overcast", illuminance_lx=10000.0)


def _candles(stage, props):
    d = ROOM["depth_m"] / 2
    for i, x in enumerate((-0.75, -0.3, 0.3, 0.75)):
        _candle(stage, f"/Camerino/Lights/Candle{i}", (x, 0.9, -d + 0.3), props["wax"],
                props["brass"])
    for i, x in enumerate((-1.0, 1.0)):
        _candle(stage, f"/Camerino/Lights/Sconce{i}", (x, 1.55, -d + 0.12), props["wax"],
                props["brass"], stick_height=0.1)


def _torches(stage, props):
    """Two white wax torches held in wall brackets on the side walls, near the portrait."""
    from pxr import UsdGeom

    import abacus
    from scenes.lights import author_light

    w, d = ROOM["width_m"] / 2, ROOM["depth_m"] / 2
    for i, x in enumerate((-w + 0.15, w - 0.15)):
        base = f"/Camerino/Lights/Torch{i}"
        UsdGeom.Xform.Define(stage, base)
        _box(stage, f"{base}/Shaft", (x, 1.6, -d + 1.2), (0.05, 0.6, 0.05), props["wax"])
        author_light(stage, f"{base}/Flame", abacus.get("torch/beeswax"), (x, 1.9, -d + 1.2))


def _oil_lamps(stage, props):
    """Three olive-oil lamps on the credenza."""
    from pxr import UsdGeom

    import abacus
    from scenes.lights import author_light

    d = ROOM["depth_m"] / 2
    for i, x in enumerate((-0.6, 0.0, 0.6)):
        base = f"/Camerino/Lights/Lamp{i}"
        UsdGeom.Xform.Define(stage, base)
        _box(stage, f"{base}/Body", (x, 0.93, -d + 0.3), (0.12, 0.06, 0.07), props["brass"])
        author_light(stage, f"{base}/Flame", abacus.get("lamp/olive-oil"),
                     (x + 0.07, 0.96, -d + 0.3))


def _museum(stage, props):
    """Two ceiling spots of 3000 K LEDs aimed at the portrait (a museum installation)."""
    import abacus
    from scenes.lights import author_light
    from pxr import UsdLux

    d, h = ROOM["depth_m"] / 2, ROOM["height_m"]
    target = (0.0, PAINTINGS["Alfonso"]["centre_height_m"], -d)
    for i, x in enumerate((-0.8, 0.8)):
        position = (x, h - 0.4, -d + 1.6)
        prim = author_light(stage, f"/Camerino/Lights/Spot{i}",
                            abacus.get("led/museum-spot-3000k"), position)
        light = UsdLux.SphereLight(prim)
        light.CreateTreatAsPointAttr(True)
        UsdLux.ShapingAPI.Apply(prim).CreateShapingConeAngleAttr(18.0)
        _aim(light, position, target)


def _aim(xformable, position, target):
    """Replace the prim's transform by one at ``position`` whose -Z looks at ``target``."""
    import numpy as np
    from pxr import Gf, UsdGeom

    forward = np.subtract(target, position, dtype=float)
    forward /= np.linalg.norm(forward)
    x_axis = np.cross(forward, [0.0, 1.0, 0.0])
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(-forward, x_axis)
    rows = [[*x_axis, 0.0], [*y_axis, 0.0], [*(-forward), 0.0], [*position, 1.0]]
    xformable = UsdGeom.Xformable(xformable)
    xformable.ClearXformOpOrder()
    xformable.AddTransformOp().Set(Gf.Matrix4d(rows))


def _cameras() -> dict:
    w, d = ROOM["width_m"] / 2, ROOM["depth_m"] / 2
    eye, dist = ROOM["eye_height_m"], ROOM["viewing_distance_m"]
    centre = PAINTINGS["Alfonso"]["centre_height_m"]
    return {
        "Visitor": ((0.0, eye, -d + dist), (0.0, centre - 0.2, -d), 24.0),
        "Room": ((-w + 0.4, eye, d - 0.4), (0.9, 0.9, -1.4), 18.0),
        "PaintingDetail": ((0.0, centre, -d + 1.8), (0.0, centre, -d), 50.0),
    }


CAMERAS = _cameras()
"""Camera name -> (position, target, focal length mm; 36 x 24 mm aperture). ``Visitor`` faces
the portrait from 3 m; ``Room`` stands in the south-west corner and sees the portrait, the
east window and the sun it lets onto the floor on a June morning, the candles on the credenza
and both torches of the torch variant; ``PaintingDetail`` frames the portrait."""

DAY = {"date": "1572-06-15", "calendar": "julian"}
"""The day of the daylight hypotheses (Julian calendar, as the sources give it)."""

LIGHTING = {
    "day": (_sun_sky("09:00"), "open"),
    "day_morning": (_sun_sky("07:30"), "open"),
    "day_noon": (_sun_sky("12:00"), "open"),
    "day_overcast": (_overcast, "open"),
    "night_candles": (_candles, "closed"),
    "night_torches": (_torches, "closed"),
    "night_oil_lamps": (_oil_lamps, "closed"),
    "museum_led": (_museum, "closed"),
}
"""Lighting hypotheses: variant name -> (builder of the light prims, shutters variant)."""


def build_camerino(out: str | os.PathLike | None = None, assets: dict | None = None,
                   keep_size: bool = False, notes: list | None = None,
                   force: bool = False) -> Path:
    """Write the camerino stage (and its textures beside it); returns the .usda path.

    The .usda and ``textures/`` are one output set (:class:`lightsim.output.OutputSet`): an
    existing .usda is replaced only with ``force``.

    Parameters
    ----------
    out : path-like, optional
        Target ``.usda``; the bundled ``scenes/camerino.usda`` by default, which a build with
        ``assets`` never overwrites (it needs an ``out``).
    assets : dict, optional
        ``{painting name: asset path}`` to reference captured paintings instead of placeholders
        (paths relative to the .usda), each centred on its canvas and scaled to the documented
        size (:func:`asset_fit`) unless ``keep_size``.
    notes : list, optional
        Receives one line per asset: its size against the documented one, and what was done.
    """
    from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdLux

    from lightsim.atomic import atomic_path
    from lightsim.output import OutputSet
    from scenes.textures import write_textures

    assets = dict(assets or {})
    if assets and out is None:
        raise ValueError("--out is required with --asset: the bundled scene "
                         f"{DEFAULT_SCENE} is not overwritten")
    out = Path(out) if out is not None else DEFAULT_SCENE
    unknown = set(assets) - set(PAINTINGS)
    if unknown:
        raise ValueError(f"unknown painting(s) {sorted(unknown)}; known: {sorted(PAINTINGS)}")
    fits = {}
    for name, asset in assets.items():
        fits[name] = asset_fit(name, asset_size_mm(out.parent / asset), keep_size)
        if notes is not None:
            notes.append(fits[name]["note"])
    output = OutputSet.for_files([out], force)

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    stage.SetMetadata("comment", "The camerino of Villa d'Este, Tivoli (parametric model). "
                      "Generated by scenes/camerino.py; do not edit by hand.")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdGeom.Xform.Define(stage, "/Camerino")
    stage.SetDefaultPrim(root.GetPrim())
    Usd.ModelAPI(root.GetPrim()).SetKind(Kind.Tokens.assembly)
    looks = "/Camerino/Looks"
    UsdGeom.Scope.Define(stage, looks)
    plaster = _material(stage, f"{looks}/Plaster", diffuse=(0.70, 0.64, 0.55), roughness=0.9,
                        ior=1.0)
    # Unglazed terracotta is matte: Lambertian (ior 1) rather than a rough dielectric coat,
    # whose Mitsuba model loses a third of the energy at this roughness (lightsim selftest).
    terracotta = _material(stage, f"{looks}/Terracotta", texture="terracotta.png",
                           roughness=0.9, ior=1.0, st_scale=(1 / 1.2, 1 / 1.2))
    wood = _material(stage, f"{looks}/Wood", texture="wood.png", roughness=0.5, ior=1.5)
    gilt = _material(stage, f"{looks}/Gilt", diffuse=(0.80, 0.60, 0.25), roughness=0.4,
                     metallic=1.0)
    wax = _material(stage, f"{looks}/Beeswax", diffuse=(0.80, 0.65, 0.35), roughness=0.6, ior=1.44)
    brass = _material(stage, f"{looks}/Brass", diffuse=(0.75, 0.55, 0.25), roughness=0.3,
                      metallic=1.0)
    # The garden beyond the east window: grass and gravel, the CIE's usual ground reflectance.
    ground = _material(stage, f"{looks}/Garden", diffuse=(0.20, 0.22, 0.14), roughness=1.0,
                       ior=1.0)

    w, d, h = ROOM["width_m"] / 2, ROOM["depth_m"] / 2, ROOM["height_m"]
    arch = "/Camerino/Architecture"
    UsdGeom.Xform.Define(stage, arch)
    _quad(stage, f"{arch}/Floor", [(-w, 0, d), (w, 0, d), (w, 0, -d), (-w, 0, -d)],
          st=[(0, 0), (2 * w, 0), (2 * w, 2 * d), (0, 2 * d)], material=terracotta)
    _quad(stage, f"{arch}/Ceiling", [(-w, h, -d), (w, h, -d), (w, h, d), (-w, h, d)],
          st=[(0, 0), (1, 0), (1, 1), (0, 1)], material=wood)
    _quad(stage, f"{arch}/NorthWall", [(-w, 0, -d), (w, 0, -d), (w, h, -d), (-w, h, -d)],
          material=plaster)
    _quad(stage, f"{arch}/SouthWall", [(w, 0, d), (-w, 0, d), (-w, h, d), (w, h, d)],
          material=plaster)
    _quad(stage, f"{arch}/WestWall", [(-w, 0, d), (-w, 0, -d), (-w, h, -d), (-w, h, d)],
          material=plaster)
    # East wall around the window opening (z in [-0.5, 0.5], y in [1.0, 2.6]).
    z0, z1, y0, y1 = -0.5, 0.5, 1.0, 2.6
    for part, (za, zb, ya, yb) in {"Below": (-d, d, 0, y0), "Above": (-d, d, y1, h),
                                   "North": (-d, z0, y0, y1), "South": (z1, d, y0, y1)}.items():
        _quad(stage, f"{arch}/EastWall{part}", [(w, ya, za), (w, ya, zb), (w, yb, zb), (w, yb, za)],
              material=plaster)
    reveal = 0.45  # wall thickness at the window
    _box(stage, f"{arch}/WindowSill", (w + reveal / 2, y0 - 0.02, 0.0), (reveal, 0.04, z1 - z0),
         plaster)
    for side, zc in (("North", z0 - 0.02), ("South", z1 + 0.02)):
        _box(stage, f"{arch}/WindowReveal{side}", (w + reveal / 2, (y0 + y1) / 2, zc),
             (reveal, y1 - y0, 0.04), plaster)
    _box(stage, f"{arch}/WindowLintel", (w + reveal / 2, y1 + 0.02, 0.0), (reveal, 0.04, z1 - z0),
         plaster)
    # Coffered ceiling: beams every 1.15 m east-west, every 1.3 m north-south.
    UsdGeom.Xform.Define(stage, f"{arch}/CeilingBeams")
    for i, x in enumerate([-w + 1.15 * k for k in range(1, 4)]):
        _box(stage, f"{arch}/CeilingBeams/NorthSouth{i}", (x, h - 0.1, 0.0), (0.16, 0.2, 2 * d), wood)
    for i, z in enumerate([-d + 1.3 * k for k in range(1, 4)]):
        _box(stage, f"{arch}/CeilingBeams/EastWest{i}", (0.0, h - 0.1, z), (2 * w, 0.2, 0.16), wood)
    _box(stage, f"{arch}/Door", (-w + 0.03, 1.15, 1.1), (0.06, 2.3, 1.0), wood)
    # Outside, the ground seen through the window (and lighting the room from below).
    x0, x1, far = w + reveal, w + 1e4, 1e4  # to the horizon, near enough
    _quad(stage, f"{arch}/Garden", [(x0, 0, -far), (x0, 0, far), (x1, 0, far), (x1, 0, -far)],
          material=ground)
    _box(stage, f"{arch}/Credenza", (0.0, 0.45, -d + 0.25), (1.8, 0.9, 0.5), wood)

    # Window with shutters hinged outside the reveal.
    window = UsdGeom.Xform.Define(stage, "/Camerino/Window")
    # The opening at the reveal's outer face, for renderers that sample daylight through it;
    # light enters along its local -Z (west), so its +Z faces out (east).
    portal = UsdLux.PortalLight.Define(stage, "/Camerino/Window/Portal")
    portal.CreateWidthAttr(float(z1 - z0))
    portal.CreateHeightAttr(float(y1 - y0))
    portal_api = UsdGeom.XformCommonAPI(portal)
    portal_api.SetTranslate((w + reveal, (y0 + y1) / 2, 0.0))
    portal_api.SetRotate((0.0, 90.0, 0.0))
    hinge_x = w + reveal + 0.02
    for side, hinge_z, extent in (("North", z0 - 0.04, +1), ("South", z1 + 0.04, -1)):
        UsdGeom.Xform.Define(stage, f"/Camerino/Window/Shutter{side}")
        width = (z1 - z0) / 2 + 0.04
        _box(stage, f"/Camerino/Window/Shutter{side}/Panel",
             (0.0, (y0 + y1) / 2, extent * width / 2), (0.04, y1 - y0 + 0.1, width), wood)
    # The hinge transforms live only in the variants: a local opinion would beat them.
    shutters = window.GetPrim().GetVariantSets().AddVariantSet("shutters")
    for variant, angle in (("open", 100.0), ("closed", 0.0)):
        shutters.AddVariant(variant)
        shutters.SetVariantSelection(variant)
        with shutters.GetVariantEditContext():
            for side, sign, hinge_z in (("North", +1, z0 - 0.04), ("South", -1, z1 + 0.04)):
                hinge = UsdGeom.Xformable(stage.GetPrimAtPath(f"/Camerino/Window/Shutter{side}"))
                api = UsdGeom.XformCommonAPI(hinge)
                api.SetTranslate((hinge_x, 0.0, hinge_z))
                api.SetRotate((0.0, sign * angle, 0.0))
    # No local selection: a local opinion would beat the one each lighting variant makes.
    shutters.ClearVariantSelection()

    paintings = "/Camerino/Paintings"
    UsdGeom.Xform.Define(stage, paintings)
    for name, spec in PAINTINGS.items():
        _painting(stage, paintings, name, spec, looks, gilt, fits.get(name))

    cameras = "/Camerino/Cameras"
    UsdGeom.Scope.Define(stage, cameras)
    for name, (position, target, focal) in CAMERAS.items():
        camera = UsdGeom.Camera.Define(stage, f"{cameras}/{name}")
        camera.CreateFocalLengthAttr(focal)
        camera.CreateHorizontalApertureAttr(36.0)
        camera.CreateVerticalApertureAttr(24.0)
        camera.CreateClippingRangeAttr(Gf.Vec2f(0.05, 1.0e6))  # the garden to the horizon
        dx, dy, dz = (t - p for t, p in zip(target, position))
        # Pitch about the camera's x, then yaw about y (USD cameras look down -Z).
        pitch = math.degrees(math.atan2(dy, math.hypot(dx, dz)))
        yaw = math.degrees(math.atan2(-dx, -dz)) + 0.0  # never -0
        api = UsdGeom.XformCommonAPI(camera)
        api.SetTranslate(position)
        api.SetRotate((pitch, yaw, 0.0))

    UsdGeom.Xform.Define(stage, "/Camerino/Lights")
    # On the root, so that a lighting variant can also choose the shutters' variant.
    lighting = root.GetPrim().GetVariantSets().AddVariantSet("lighting")
    props = {"wax": wax, "brass": brass, "wood": wood}
    for name, (builder, shutters_state) in LIGHTING.items():
        lighting.AddVariant(name)
        lighting.SetVariantSelection(name)
        with lighting.GetVariantEditContext():
            builder(stage, props)
            stage.OverridePrim("/Camerino/Window").GetVariantSets().SetSelection(
                "shutters", shutters_state)
    lighting.SetVariantSelection("day")

    # Asset paths are relative to the scene file, which an anonymous layer does not have yet:
    # referencing them through a stage would try (and fail, loudly) to open them from the
    # working directory. Authored on the bare layer, they resolve when the file is opened.
    del stage
    for name, asset in assets.items():
        spec = layer.GetPrimAtPath(f"{paintings}/{name}/Canvas")
        spec.referenceList.Prepend(Sdf.Reference(asset))
    text = layer.ExportToString()
    with output as stage:
        write_textures(stage / "textures")
        with atomic_path(stage / out.name) as tmp:
            tmp.write_text(text, encoding="utf-8")
    return out
