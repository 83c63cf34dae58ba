"""Materials described physically by ``lightsim:*`` attributes on a Material prim.

A UsdPreviewSurface cannot say "silver leaf under a yellow varnish"; scenes that mean it author
``lightsim:bsdf`` on the Material prim (see :mod:`scenes.materials`) beside a UsdPreviewSurface
fallback for other clients. This module turns those attributes into Mitsuba BSDFs, one entry
of :data:`LAYERED_BSDFS` per ``lightsim:bsdf`` value:

* ``coated_conductor``: a metal under an absorbing coat (the corami);
* ``varnished_paint``: a captured painting (:mod:`capture_pipeline.asset.painting`). Its
  UsdPreviewSurface's ``diffuseColor`` is the albedo photometric stereo measured, the light
  that leaves the varnish, which is what other clients take a base colour to be; lightsim
  renders the varnish as a coat (``roughplastic`` of ``lightsim:roughness`` squared and
  ``lightsim:coatIor``) over the paint beneath, whose reflectance is that albedo over the
  coat's transmission at the capture's lights, ``lightsim:coatTransmission``
  (:mod:`capture_pipeline.ps.varnish`).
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


def _coated_conductor(mi, prim, base=None) -> dict:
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


def _scaled(mi, texture: dict, factor: float) -> dict:
    """An ``rgb`` or in-memory ``bitmap`` texture dict times ``factor``, at most 1."""
    import numpy as np

    if texture.get("type") == "bitmap":
        pixels = np.clip(np.array(texture["bitmap"], dtype=np.float32) * factor, 0.0, 1.0)
        return {**texture, "bitmap": mi.Bitmap(np.ascontiguousarray(pixels))}
    return {**texture, "value": [min(float(c) * factor, 1.0) for c in texture["value"]]}


def _varnished_paint(mi, prim, base=None) -> dict:
    path = str(prim.GetPath())
    roughness = float(_value(prim, "roughness"))
    coat_ior = float(_value(prim, "coatIor"))
    transmission = float(_value(prim, "coatTransmission"))
    if not 0.0 <= roughness <= 1.0:
        raise SceneError(f"lightsim:roughness {roughness} must be in [0, 1]", prim_path=path)
    if coat_ior <= 1.0:
        raise SceneError(f"lightsim:coatIor {coat_ior} must be above 1 (a varnish)",
                         prim_path=path)
    if not 0.0 < transmission <= 1.0:
        raise SceneError(f"lightsim:coatTransmission {transmission} must be in (0, 1]",
                         prim_path=path)
    if base is None:
        raise SceneError("lightsim:bsdf 'varnished_paint' needs the UsdPreviewSurface's "
                         "diffuseColor (the measured albedo)", prim_path=path)
    paint = _scaled(mi, base, 1.0 / transmission)
    if roughness**2 < 1e-4:
        return {"type": "plastic", "int_ior": coat_ior, "nonlinear": False,
                "diffuse_reflectance": paint}
    return {"type": "roughplastic", "distribution": "ggx", "alpha": roughness**2,
            "int_ior": coat_ior, "nonlinear": False, "diffuse_reflectance": paint}


LAYERED_BSDFS = {"coated_conductor": _coated_conductor, "varnished_paint": _varnished_paint}
"""``lightsim:bsdf`` value -> builder(mi, material prim, base texture or colour) of the
Mitsuba BSDF dict."""


def layered_bsdf(mi, material_prim, base: dict | None = None) -> dict | None:
    """The Mitsuba BSDF dict a Material prim's ``lightsim:bsdf`` describes (without the
    two-sided and normal-map wrappers), or None when it has none. ``base`` is the
    UsdPreviewSurface's diffuseColor as a Mitsuba texture or ``rgb`` dict.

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
    return LAYERED_BSDFS[kind](mi, material_prim, base)
