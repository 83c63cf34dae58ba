"""UsdLux prims for abacus entries: the light's kind and size from the entry, its photometry
left to the renderer through ``abacus:source``."""

from __future__ import annotations

__all__ = ["author_light"]


def author_light(stage, path: str, source, position=(0.0, 0.0, 0.0)):
    """Author a UsdLux prim carrying ``abacus:source`` for the abacus entry ``source``.

    Flames and lamps: a SphereLight of the flame's equivalent radius, centred the flame's
    height above ``position`` (the wick, in stage units). Distant sources (the Moon, an
    illuminance): a DistantLight pointing down. Daylight: a DomeLight. Returns the prim.
    """
    from pxr import Sdf, UsdGeom, UsdLux

    from abacus.source import equivalent_sphere_radius_m

    metres = UsdGeom.GetStageMetersPerUnit(stage) if UsdGeom.StageHasAuthoredMetersPerUnit(
        stage) else 0.01
    if source.kind == "daylight":
        light = UsdLux.DomeLight.Define(stage, path)
    elif source.sky_model is not None or source.photometric()[0] == "illuminance_lx":
        light = UsdLux.DistantLight.Define(stage, path)
        light.CreateAngleAttr(0.53)
        UsdGeom.XformCommonAPI(light).SetRotate((-90.0, 0.0, 0.0) if
                                                str(UsdGeom.GetStageUpAxis(stage)) == "Y"
                                                else (0.0, 0.0, 0.0))
    else:
        light = UsdLux.SphereLight.Define(stage, path)
        light.CreateRadiusAttr(equivalent_sphere_radius_m(source.geometry) / metres)
        up = 1 if str(UsdGeom.GetStageUpAxis(stage)) == "Y" else 2
        centre = [float(c) for c in position]
        centre[up] += source.geometry.get("centre_above_wick_mm", 0.0) / 1000.0 / metres
        UsdGeom.XformCommonAPI(light).SetTranslate(tuple(centre))
    light.GetPrim().CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(
        source.name)
    return light.GetPrim()
