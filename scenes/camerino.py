"""A parametric model of the camerino of Villa d'Este at Tivoli, written as a USD stage.

The room is plausible rather than surveyed (the surveyed plan is future work): 4.6 m (east-west)
by 5.2 m (north-south), 4.2 m high, its walls hung with corami (embossed leather, silver leaf
under a yellow varnish: :mod:`scenes.materials`), a terracotta floor of 30 cm tiles, a wooden
coffered ceiling, an east window (1.0 x 1.6 m, sill at 1.0 m) with two outward shutters, and a
door in the west wall. The seven paintings the sources place in the camerino hang on the north,
west and south walls (:mod:`scenes.paintings`: Titian's Alfonso I d'Este above a credenza on
the north wall, Mazzolino's two panels beside it), each a placeholder that says so until a
captured asset replaces it. A visitor's camera stands 3 m from the portrait at an eye height
of 1.6 m, and one before each painting (``View<name>``).

Every element (geometry, material, light, painting) carries its evidence level and source
(:mod:`scenes.evidence`): documented, analogous (from elsewhere in Villa d'Este) or
hypothetical.

Conventions: metres (``metersPerUnit = 1``), +Y up, -Z is north, +X east.

Variant sets:

* ``lighting`` on ``/Camerino`` (see ``LIGHTING``): ``day`` (sun and sky of 15 June 1572,
  Julian calendar, 09:00 local mean time, through the open window), ``day_morning`` (07:30),
  ``day_noon`` (12:00), ``day_overcast`` (CIE overcast sky, 10 klx), ``night_candles`` (six
  beeswax candles), ``night_torches`` (two white wax torches), ``night_oil_lamps`` (three
  olive-oil lamps) and ``museum_led`` (two 3000 K LED spots). Each lighting variant selects the
  shutters' variant, which ``--variant shutters=...`` overrides.
* ``shutters`` on ``/Camerino/Window``: ``open`` and ``closed``.
* ``walls`` on ``/Camerino/Looks/Walls`` (see ``WALLS``): ``corami`` (the sources' gilded
  leather, selected) and ``plaster`` (the room without it), a hypothetical element a study can
  swap.

``build_camerino()`` writes the same bytes every time (textures included), so the committed file
can be checked against a rebuild.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from scenes.evidence import mark
from scenes.materials import layered_metal, preview_material as _material
from scenes.paintings import IOR_BY_SUPPORT, PAINTINGS, PLACEMENT_SOURCE, viewing_distance_m

__all__ = ["ROOM", "PAINTINGS", "DEFAULT_SCENE", "CAMERAS", "LIGHTING", "WALLS",
           "build_camerino"]

DEFAULT_SCENE = Path(__file__).with_name("camerino.usda")

ROOM = {"width_m": 4.6, "depth_m": 5.2, "height_m": 4.2, "eye_height_m": 1.6,
        "viewing_distance_m": 3.0}
"""Room size (x, z, y) and the visitor's eye height and distance to the portrait."""

WALL_YAW_DEG = {"north": 0.0, "south": 180.0, "west": 90.0, "east": -90.0}
"""Rotation about +Y that turns an asset facing +z towards the room from each wall."""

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
        note += ("; hung at its measured size, centred" if keep_size else
                 f"; scaled {scale:.4g}x to fit the frame (--keep-size hangs it as measured)")
    return {"scale": scale, "size_mm": (aw, ah), "difference": difference, "note": note}


FRAME_SOURCES = {
    "mordant_gilt": ("documented", "frames 'gilded with mordant' (1572 inventory, Borgia 2008)"),
    "gilt": ("hypothetical", "no source describes this frame: a gilt moulding is assumed"),
}
"""Evidence of each kind of frame."""


def _painting(stage, root, name, spec, looks, frames, asset=None):
    from pxr import Kind, Sdf, Usd, UsdGeom

    xform = UsdGeom.Xform.Define(stage, f"{root}/{name}")
    prim = xform.GetPrim()
    Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
    prim.CreateAttribute("lightsim:title", Sdf.ValueTypeNames.String).Set(spec["title"])
    prim.CreateAttribute("lightsim:support", Sdf.ValueTypeNames.Token).Set(spec["support"])
    prim.CreateAttribute("lightsim:size_mm", Sdf.ValueTypeNames.Float2).Set(
        tuple(float(v) for v in spec["canvas_mm"]))
    prim.CreateAttribute("lightsim:sizeEvidence", Sdf.ValueTypeNames.Token).Set(spec["size"])
    prim.CreateAttribute("lightsim:sizeSource", Sdf.ValueTypeNames.String).Set(
        spec["size_source"])
    mark(prim, "documented", "in the camerino in 1572 (inventory, Borgia 2008); "
         + PLACEMENT_SOURCE)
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
        mark(canvas, "documented", "measured: a captured painting asset")
    else:
        paint = _material(stage, f"{looks}/{name}Paint", texture=spec["texture"], roughness=0.35,
                          ior=IOR_BY_SUPPORT[spec["support"]])
        mark(paint, "hypothetical", "a placeholder image under a varnish of the support's "
             "index (1.55 oil on wood, 1.45 oil on canvas)")
        canvas = _quad(stage, f"{root}/{name}/Canvas",
                       [at(-cw / 2, y0 - ch / 2, 0.03), at(cw / 2, y0 - ch / 2, 0.03),
                        at(cw / 2, y0 + ch / 2, 0.03), at(-cw / 2, y0 + ch / 2, 0.03)],
                       st=[(0, 0), (1, 0), (1, 1), (0, 1)], material=paint)
        canvas.GetPrim().CreateAttribute("lightsim:placeholder", Sdf.ValueTypeNames.Bool).Set(True)
        mark(canvas, spec["size"], f"a placeholder until a captured asset replaces it; size: "
             f"{spec['size_source']}")
    frame = UsdGeom.Xform.Define(stage, f"{root}/{name}/Frame")
    mark(frame, *FRAME_SOURCES[spec["frame"]])
    border_w, border_h = (fw - cw) / 2, (fh - ch) / 2
    depth = min(0.06, border_w)
    for part, (u, v, su, sv) in {
        "Top": (0.0, y0 + ch / 2 + border_h / 2, fw, border_h),
        "Bottom": (0.0, y0 - ch / 2 - border_h / 2, fw, border_h),
        "Left": (-cw / 2 - border_w / 2, y0, border_w, ch),
        "Right": (cw / 2 + border_w / 2, y0, border_w, ch),
    }.items():
        centre = at(u, v, depth / 2)
        size_x, size_z = (su, depth) if spec["wall"] in ("north", "south") else (depth, su)
        _box(stage, f"{root}/{name}/Frame/{part}", centre, (size_x, sv, size_z),
             frames[spec["frame"]])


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
    mark(prim, *LIGHT_SOURCES[source])
    for key, value in attributes.items():
        kind = Sdf.ValueTypeNames.Float if isinstance(value, float) else Sdf.ValueTypeNames.String
        prim.CreateAttribute(f"abacus:{key}", kind).Set(value)


def _sun_sky(time: str):
    def build(stage, props):
        _sky(stage, "daylight/sun-sky", date=DAY["date"], calendar=DAY["calendar"], time=time,
             turbidity=3.0)
        _sky_texture(stage, props, time)
    return build


def _sky_texture(stage, props, time):
    """The sun and sky as a DomeLight texture for USD clients other than lightsim (which
    renders the prim's ``abacus:source`` and ignores it): :func:`abacus.clear_sky.clear_sky_map`
    for the sun's place at ``time``, written by :func:`build_camerino` with the textures."""
    from pxr import Sdf, UsdLux

    from abacus.clear_sky import clear_sky_map
    from abacus.daylight import SKY_DEFAULTS, sun_for

    _, elevation, azimuth = sun_for({**SKY_DEFAULTS, **DAY, "time": time})
    name = f"sky_{time.replace(':', '')}.exr"
    props["skies"][name] = clear_sky_map(elevation, azimuth, SKY_TEXTURE_HEIGHT)
    dome = UsdLux.DomeLight(stage.GetPrimAtPath("/Camerino/Lights/Sky"))
    dome.CreateTextureFileAttr(Sdf.AssetPath(f"./textures/{name}"))
    dome.CreateTextureFormatAttr(UsdLux.Tokens.latlong)
    dome.CreateIntensityAttr(1.0)             # the texture is in nits
    dome.CreateColorAttr((1.0, 1.0, 1.0))


def _overcast(stage, props):
    _sky(stage, "daylight/overcast", illuminance_lx=10000.0)


LIGHT_SOURCES = {
    "daylight/sun-sky": ("documented", "the sun's place over Tivoli on the date (Meeus 1998) "
                         "and a clear sky (Hosek-Wilkie, turbidity 3); the date is a choice"),
    "daylight/overcast": ("hypothetical", "a CIE overcast sky of 10 klx: the weather is a "
                          "choice"),
    "candle/beeswax": ("hypothetical", "the paintings were shown at night by candlelight "
                       "(reference reconstruction); the candles' number, places and holders "
                       "are assumed"),
    "torch/beeswax": ("hypothetical", "white (wax) torches showed the paintings at night "
                      "(reference reconstruction); their brackets' places are assumed"),
    "lamp/olive-oil": ("hypothetical", "olive-oil lamps of the period; their use in the "
                       "camerino is assumed"),
    "led/museum-spot-3000k": ("hypothetical", "a present-day museum installation, for "
                              "comparison: not the room's"),
}
"""Evidence of each light group, by abacus entry."""


def _candles(stage, props):
    from pxr import UsdGeom

    d = ROOM["depth_m"] / 2
    for i, x in enumerate((-0.75, -0.3, 0.3, 0.75)):
        _candle(stage, f"/Camerino/Lights/Candle{i}", (x, 0.9, -d + 0.3), props["wax"],
                props["brass"])
    for i, x in enumerate((-1.0, 1.0)):
        path = f"/Camerino/Lights/Sconce{i}"
        _candle(stage, path, (x, 1.55, -d + 0.12), props["wax"], props["brass"],
                stick_height=0.1)
        # the sconce's arm, from the wall to the candlestick
        _box(stage, f"{path}/Arm", (x, 1.54, -d + 0.06), (0.03, 0.03, 0.12), props["brass"])
    for prim in stage.GetPrimAtPath("/Camerino/Lights").GetChildren():
        if prim.IsA(UsdGeom.Xform):
            mark(prim, *LIGHT_SOURCES["candle/beeswax"])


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
        wall_x = -w if x < 0 else w              # the bracket: a ring on an arm from the wall
        _box(stage, f"{base}/Bracket", ((x + wall_x) / 2, 1.5, -d + 1.2),
             (abs(x - wall_x) + 0.03, 0.03, 0.03), props["brass"])
        author_light(stage, f"{base}/Flame", abacus.get("torch/beeswax"), (x, 1.9, -d + 1.2))
        mark(stage.GetPrimAtPath(base), *LIGHT_SOURCES["torch/beeswax"])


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
        mark(stage.GetPrimAtPath(base), *LIGHT_SOURCES["lamp/olive-oil"])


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
        mark(prim, *LIGHT_SOURCES["led/museum-spot-3000k"])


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
        **{f"View{name}": _painting_view(name) for name in PAINTINGS},
    }


def _painting_view(name: str) -> tuple:
    """A visitor at eye height in front of painting ``name``, at its viewing distance
    (:func:`scenes.paintings.viewing_distance_m`), the frame filling 60 % of the picture's
    height (or width)."""
    spec = PAINTINGS[name]
    at = _wall_frame(spec["wall"], spec["along_m"], 0, 0, 0.0)
    distance = viewing_distance_m(name)
    fw, fh = (v / 1000.0 for v in spec["frame_mm"])
    focal = 0.6 * distance / max(fh / 24.0, fw / 36.0)
    return (at(0.0, ROOM["eye_height_m"], distance), at(0.0, spec["centre_height_m"], 0.0),
            round(focal, 1))


CAMERAS = _cameras()
"""Camera name -> (position, target, focal length mm; 36 x 24 mm aperture). ``Visitor`` faces
the portrait from 3 m; ``Room`` stands in the south-west corner and sees the portrait, the
east window and the sun it lets onto the floor on a June morning, the candles on the credenza
and both torches of the torch variant; ``PaintingDetail`` frames the portrait; ``View<name>``
stands before each painting at its viewing distance."""

SKY_TEXTURE_HEIGHT = 128
"""Rows of the sun-sky DomeLights' textures for other USD clients (1.4 degree pixels)."""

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


PLASTER_ALBEDO = (0.70, 0.64, 0.55)
"""Linear Rec.709 albedo of the lime plaster (assumed)."""

WALLS = {
    "corami": ("documented", "the walls were hung with strips of gilded leather (corami): "
               "silver leaf under a yellow varnish, embossed (reference reconstruction); the "
               "varnish's colour and roughness, the pattern and the 0.6 m panels are assumed"),
    "plaster": ("hypothetical", "bare lime plaster, the room without its leather (for "
                "comparison)"),
}
"""The ``walls`` variant set on ``/Camerino/Looks/Walls``: variant -> evidence, source."""


def _walls_material(stage, path):
    """The walls' material, a variant set ``walls`` (see :data:`WALLS`), corami selected."""
    from pxr import UsdShade

    from scenes.textures import CORAMI_PANEL_M

    material = UsdShade.Material.Define(stage, path)
    variants = material.GetPrim().GetVariantSets().AddVariantSet("walls")
    for name, (level, source) in WALLS.items():
        variants.AddVariant(name)
        variants.SetVariantSelection(name)
        with variants.GetVariantEditContext():
            if name == "corami":
                layered_metal(stage, path, "corami", normal_texture="corami_normal.png",
                              st_scale=(1 / CORAMI_PANEL_M, 1 / CORAMI_PANEL_M))
            else:
                _material(stage, path, diffuse=PLASTER_ALBEDO, roughness=0.9, ior=1.0)
            mark(material, level, source)
    variants.SetVariantSelection("corami")
    return material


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
    from scenes.textures import write_sky_texture, write_textures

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
    plaster = _material(stage, f"{looks}/Plaster", diffuse=PLASTER_ALBEDO, roughness=0.9,
                        ior=1.0)
    mark(plaster, "hypothetical", "lime plaster of an assumed colour (window reveals)")
    walls = _walls_material(stage, f"{looks}/Walls")
    # Unglazed terracotta is matte: Lambertian (ior 1) rather than a rough dielectric coat,
    # whose Mitsuba model loses a third of the energy at this roughness (lightsim selftest).
    terracotta = _material(stage, f"{looks}/Terracotta", texture="terracotta.png",
                           roughness=0.9, ior=1.0, st_scale=(1 / 1.2, 1 / 1.2))
    mark(terracotta, "analogous", "terracotta tiles, as the floors elsewhere in the villa; "
         "colour assumed")
    wood = _material(stage, f"{looks}/Wood", texture="wood.png", roughness=0.5, ior=1.5)
    mark(wood, "analogous", "varnished wood, as the villa's coffered ceilings and doors")
    frames = {name: layered_metal(stage, f"{looks}/{name.title().replace('_', '')}", name)
              for name in ("gilt", "mordant_gilt")}
    mark(frames["gilt"], "hypothetical", "burnished water gilding: gold leaf (Au), GGX "
         "roughness 0.3 assumed")
    mark(frames["mordant_gilt"], "documented", "gilding 'with mordant' (1572 inventory): gold "
         "leaf (Au) on an oil mordant, unburnished (GGX roughness 0.45 assumed)")
    wax = _material(stage, f"{looks}/Beeswax", diffuse=(0.80, 0.65, 0.35), roughness=0.6, ior=1.44)
    mark(wax, "hypothetical", "beeswax of an assumed colour")
    brass = _material(stage, f"{looks}/Brass", diffuse=(0.75, 0.55, 0.25), roughness=0.3,
                      metallic=1.0)
    mark(brass, "hypothetical", "brass holders, an assumed alloy colour")
    # The garden beyond the east window: grass and gravel, the CIE's usual ground reflectance.
    ground = _material(stage, f"{looks}/Garden", diffuse=(0.20, 0.22, 0.14), roughness=1.0,
                       ior=1.0)
    mark(ground, "hypothetical", "grass and gravel of the CIE's usual ground reflectance")

    w, d, h = ROOM["width_m"] / 2, ROOM["depth_m"] / 2, ROOM["height_m"]
    arch = "/Camerino/Architecture"
    mark(UsdGeom.Xform.Define(stage, arch), "hypothetical",
         "a parametric room of plausible size; the surveyed plan is future work")
    _quad(stage, f"{arch}/Floor", [(-w, 0, d), (w, 0, d), (w, 0, -d), (-w, 0, -d)],
          st=[(0, 0), (2 * w, 0), (2 * w, 2 * d), (0, 2 * d)], material=terracotta)
    _quad(stage, f"{arch}/Ceiling", [(-w, h, -d), (w, h, -d), (w, h, d), (-w, h, d)],
          st=[(0, 0), (1, 0), (1, 1), (0, 1)], material=wood)
    # The walls' st is metres along the wall (left to right, seen from the room) and up.
    _quad(stage, f"{arch}/NorthWall", [(-w, 0, -d), (w, 0, -d), (w, h, -d), (-w, h, -d)],
          st=[(0, 0), (2 * w, 0), (2 * w, h), (0, h)], material=walls)
    _quad(stage, f"{arch}/SouthWall", [(w, 0, d), (-w, 0, d), (-w, h, d), (w, h, d)],
          st=[(0, 0), (2 * w, 0), (2 * w, h), (0, h)], material=walls)
    _quad(stage, f"{arch}/WestWall", [(-w, 0, d), (-w, 0, -d), (-w, h, -d), (-w, h, d)],
          st=[(0, 0), (2 * d, 0), (2 * d, h), (0, h)], material=walls)
    # East wall around the window opening (z in [-0.5, 0.5], y in [1.0, 2.6]).
    z0, z1, y0, y1 = -0.5, 0.5, 1.0, 2.6
    for part, (za, zb, ya, yb) in {"Below": (-d, d, 0, y0), "Above": (-d, d, y1, h),
                                   "North": (-d, z0, y0, y1), "South": (z1, d, y0, y1)}.items():
        _quad(stage, f"{arch}/EastWall{part}", [(w, ya, za), (w, ya, zb), (w, yb, zb), (w, yb, za)],
              st=[(za + d, ya), (zb + d, ya), (zb + d, yb), (za + d, yb)], material=walls)
    reveal = 0.45  # wall thickness at the window
    _box(stage, f"{arch}/WindowSill", (w + reveal / 2, y0 - 0.02, 0.0), (reveal, 0.04, z1 - z0),
         plaster)
    for side, zc in (("North", z0 - 0.02), ("South", z1 + 0.02)):
        _box(stage, f"{arch}/WindowReveal{side}", (w + reveal / 2, (y0 + y1) / 2, zc),
             (reveal, y1 - y0, 0.04), plaster)
    _box(stage, f"{arch}/WindowLintel", (w + reveal / 2, y1 + 0.02, 0.0), (reveal, 0.04, z1 - z0),
         plaster)
    # Coffered ceiling: beams every 1.15 m east-west, every 1.3 m north-south.
    beams = UsdGeom.Xform.Define(stage, f"{arch}/CeilingBeams")
    for i, x in enumerate([-w + 1.15 * k for k in range(1, 4)]):
        _box(stage, f"{arch}/CeilingBeams/NorthSouth{i}", (x, h - 0.1, 0.0), (0.16, 0.2, 2 * d),
             wood)
    for i, z in enumerate([-d + 1.3 * k for k in range(1, 4)]):
        _box(stage, f"{arch}/CeilingBeams/EastWest{i}", (0.0, h - 0.1, z), (2 * w, 0.2, 0.16), wood)
    for prim in (beams, stage.GetPrimAtPath(f"{arch}/Ceiling")):
        mark(prim, "analogous", "a coffered wooden ceiling, as elsewhere in the villa; its "
             "spacing assumed")
    door = _box(stage, f"{arch}/Door", (-w + 0.03, 1.15, 1.1), (0.06, 2.3, 1.0), wood)
    mark(door, "analogous", "a wooden door of the villa's apartments; size and place assumed")
    mark(stage.GetPrimAtPath(f"{arch}/Floor"), "analogous", "a floor of 30 cm terracotta tiles, "
         "as elsewhere in the villa")
    # Outside, the ground seen through the window (and lighting the room from below).
    x0, x1, far = w + reveal, w + 1e4, 1e4  # to the horizon, near enough
    _quad(stage, f"{arch}/Garden", [(x0, 0, -far), (x0, 0, far), (x1, 0, far), (x1, 0, -far)],
          material=ground)
    _box(stage, f"{arch}/Credenza", (0.0, 0.45, -d + 0.25), (1.8, 0.9, 0.5), wood)

    # Window with shutters hinged outside the reveal.
    window = UsdGeom.Xform.Define(stage, "/Camerino/Window")
    mark(window, "analogous", "a window with two outward shutters, after those elsewhere in "
         "the villa; its size and place are assumed")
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
        _painting(stage, paintings, name, spec, looks, frames, fits.get(name))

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
    props = {"wax": wax, "brass": brass, "wood": wood, "skies": {}}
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
        for name, luminance in props["skies"].items():
            write_sky_texture(stage / "textures" / name, luminance)
        with atomic_path(stage / out.name) as tmp:
            tmp.write_text(text, encoding="utf-8")
    return out
