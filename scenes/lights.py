"""UsdLux prims for abacus entries, readable by any USD client.

lightsim renders a light from its ``abacus:source`` (spectrum and photometry) and ignores the
UsdLux values; other clients (Blender, usdview, Omniverse) read only those. So each prim also
carries the UsdLux values computed from the entry, in the units of the UsdLux clarification
(NVIDIA 2024, OpenUSD proposal "Clarification of UsdLux Quantities"):

* ``inputs:color``: the entry's chromaticity as linear Rec.709 RGB, its largest component 1
  (clients clamp colours to [0, 1]; a flame's blue, outside Rec.709, is clipped to 0);
* ``inputs:intensity``: such that ``intensity * luminance(color)`` is the light's luminance:
  in nits on a SphereLight's surface, ``I / (pi r^2)`` for a luminous intensity I (a Lambertian
  sphere of radius r seen from afar) or ``Phi / (4 pi^2 r^2)`` for a flux; a DistantLight's
  illuminance in lux; a DomeLight's uniform luminance ``E / pi`` for a horizontal illuminance E
  (the skies that depend on a date and hour get none).

References
----------
NVIDIA (2024). Clarification of UsdLux Quantities and Behavior. OpenUSD proposals,
usdlux-clarification.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["author_light", "author_usdlux_values", "usdlux_colour", "usdlux_luminance",
           "REC709_Y"]

REC709_Y = np.array([0.2126, 0.7152, 0.0722])
"""Luminance of linear Rec.709 RGB (ITU-R BT.709)."""


def usdlux_colour(source) -> tuple[float, float, float]:
    """Linear Rec.709 RGB of ``source``'s spectrum, largest component 1, negatives clipped."""
    import colour

    from abacus.colorimetry import on_grid

    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(
        colour.SpectralShape(360, 830, 1)).values
    xyz = on_grid(source.spd) @ cmfs
    rgb = np.clip(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB @ xyz, 0, None)
    return tuple(float(v) for v in rgb / rgb.max())


def usdlux_luminance(source, radius_m: float | None = None) -> float | None:
    """The light's own photometric figure as UsdLux reads it: nits on a sphere of
    ``radius_m``, lux for a distant source, the uniform luminance of a dome (None for the
    date-dependent skies)."""
    if source.sky_model in ("sunsky", "moon"):
        return None
    quantity, value = source.photometric()
    if quantity == "illuminance_lx":
        return value / math.pi if source.kind == "daylight" else value
    if quantity == "luminous_intensity_cd":
        return value / (math.pi * radius_m**2)
    return value / (4 * math.pi**2 * radius_m**2)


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
    radius_m = None
    if source.kind == "daylight":
        light = UsdLux.DomeLight.Define(stage, path)
    elif source.sky_model is not None or source.photometric()[0] == "illuminance_lx":
        light = UsdLux.DistantLight.Define(stage, path)
        light.CreateAngleAttr(0.53)
        UsdGeom.XformCommonAPI(light).SetRotate((-90.0, 0.0, 0.0) if
                                                str(UsdGeom.GetStageUpAxis(stage)) == "Y"
                                                else (0.0, 0.0, 0.0))
    else:
        radius_m = equivalent_sphere_radius_m(source.geometry)
        light = UsdLux.SphereLight.Define(stage, path)
        light.CreateRadiusAttr(radius_m / metres)
        up = 1 if str(UsdGeom.GetStageUpAxis(stage)) == "Y" else 2
        centre = [float(c) for c in position]
        centre[up] += source.geometry.get("centre_above_wick_mm", 0.0) / 1000.0 / metres
        UsdGeom.XformCommonAPI(light).SetTranslate(tuple(centre))
    light.GetPrim().CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(
        source.name)
    author_usdlux_values(light, source, radius_m)
    return light.GetPrim()


def author_usdlux_values(light, source, radius_m: float | None = None) -> None:
    """``inputs:color`` and ``inputs:intensity`` of the UsdLux ``light`` from ``source`` (the
    module's rules); nothing for the sun-sky model, whose spectrum and level are its own."""
    if source.sky_model == "sunsky":
        return
    colour = usdlux_colour(source)
    light.CreateColorAttr(colour)
    luminance = usdlux_luminance(source, radius_m)
    if luminance is not None:
        light.CreateIntensityAttr(luminance / float(np.dot(colour, REC709_Y)))
