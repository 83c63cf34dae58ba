"""Materials described physically by ``lightsim:*`` attributes on a Material prim.

A UsdPreviewSurface cannot say "silver leaf under a yellow varnish"; scenes that mean it author
``lightsim:bsdf`` on the Material prim (see :mod:`scenes.materials`) beside a UsdPreviewSurface
fallback for other clients. This module turns those attributes into Mitsuba BSDFs, one entry
of :data:`LAYERED_BSDFS` per ``lightsim:bsdf`` value.
"""

from __future__ import annotations

from lightsim.errors import SceneError

__all__ = ["LAYERED_BSDFS", "layered_bsdf"]


def _value(prim, name: str, default=None):
    attribute = prim.GetAttribute(f"lightsim:{name}")
    if not attribute or not attribute.HasAuthoredValue():
        if default is None:
            raise SceneError(f"lightsim:{name} is missing; a lightsim:bsdf "
                             f"{prim.GetAttribute('lightsim:bsdf').Get()!r} needs it",
                             prim_path=str(prim.GetPath()))
        return default
    return attribute.Get()


def _coated_conductor(mi, prim) -> dict:
    from lightsim.mitsuba.coated_conductor import coated_conductor_dict, register

    register(mi)
    path = str(prim.GetPath())
    roughness = float(_value(prim, "roughness"))
    coat_ior = float(_value(prim, "coatIor", 1.0))
    transmittance = tuple(float(c) for c in _value(prim, "coatTransmittance", (1.0, 1.0, 1.0)))
    coat_roughness = float(_value(prim, "coatRoughness", 0.0))
    if not 0.0 < roughness <= 1.0:
        raise SceneError(f"lightsim:roughness {roughness} must be in (0, 1]", prim_path=path)
    if coat_ior < 1.0:
        raise SceneError(f"lightsim:coatIor {coat_ior} must be at least 1 (1: no coat)",
                         prim_path=path)
    if not 0.0 <= coat_roughness <= 1.0:
        raise SceneError(f"lightsim:coatRoughness {coat_roughness} must be in [0, 1] (0: a "
                         "mirror)", prim_path=path)
    if not all(0.0 < c <= 1.0 for c in transmittance):
        raise SceneError(f"lightsim:coatTransmittance {transmittance} must be in (0, 1]",
                         prim_path=path)
    coat = None if transmittance == (1.0, 1.0, 1.0) else {"type": "rgb", "value": transmittance}
    try:
        return coated_conductor_dict(str(_value(prim, "conductor")), roughness**2, coat_ior,
                                     coat, coat_roughness**2)
    except ValueError as error:
        raise SceneError(f"lightsim:conductor: {error}", prim_path=path) from None


LAYERED_BSDFS = {"coated_conductor": _coated_conductor}
"""``lightsim:bsdf`` value -> builder of the Mitsuba BSDF dict from the Material prim."""


def layered_bsdf(mi, material_prim) -> dict | None:
    """The Mitsuba BSDF dict a Material prim's ``lightsim:bsdf`` describes (without the
    two-sided and normal-map wrappers), or None when it has none.

    Raises
    ------
    SceneError
        An unknown ``lightsim:bsdf`` or an attribute out of range, with the prim path.
    """
    attribute = material_prim.GetAttribute("lightsim:bsdf")
    if not attribute or not attribute.HasAuthoredValue():
        return None
    kind = str(attribute.Get())
    if kind not in LAYERED_BSDFS:
        raise SceneError(f"lightsim:bsdf {kind!r} is not one lightsim knows "
                         f"({sorted(LAYERED_BSDFS)})", prim_path=str(material_prim.GetPath()))
    return LAYERED_BSDFS[kind](mi, material_prim)
