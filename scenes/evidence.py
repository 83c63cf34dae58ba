"""How much is known of each element of a reconstructed room, as USD attributes.

A historical reconstruction mixes what a source documents with what is borrowed from similar
rooms and what is assumed. Following the "granular elements with varying reliability levels"
of heritage reconstructions (the London Charter's intellectual transparency: the sources and
the reliability of each element are documented), every element of the camerino
(geometry, material, light, painting) carries

* ``lightsim:evidence``: one of :data:`LEVELS`;
* ``lightsim:evidenceSource``: what the level rests on, in words a reader can check.

An element's level applies to its descendants unless they carry their own (a frame's four
bars share the frame's). :func:`evidence_gaps` lists the gprims, materials and lights that
have no level at all, which ``lightsim scene check`` reports.

References
----------
Denard, H. (ed.) (2009). The London Charter for the Computer-based Visualisation of Cultural
Heritage, version 2.1. Principle 4: documentation of the sources and of the reliability of
each element.
"""

from __future__ import annotations

__all__ = ["LEVELS", "ATTRIBUTE", "SOURCE_ATTRIBUTE", "mark", "level_of", "evidence_gaps"]

LEVELS = {
    "documented": "stated by a primary source (inventory, letter) or measured on the object",
    "analogous": "taken from an analogous element elsewhere in Villa d'Este or its period",
    "hypothetical": "assumed where no source speaks; the first thing a study should vary",
}
"""Evidence levels, from most to least reliable, with what each means."""

ATTRIBUTE = "lightsim:evidence"
SOURCE_ATTRIBUTE = "lightsim:evidenceSource"


def mark(prim, level: str, source: str) -> None:
    """Author ``level`` (a key of :data:`LEVELS`) and ``source`` on ``prim`` (a Usd.Prim or
    schema object)."""
    from pxr import Sdf, Vt

    if level not in LEVELS:
        raise ValueError(f"evidence level {level!r}: use one of {list(LEVELS)}")
    prim = prim.GetPrim() if hasattr(prim, "GetPrim") else prim
    attribute = prim.CreateAttribute(ATTRIBUTE, Sdf.ValueTypeNames.Token)
    attribute.SetMetadata("allowedTokens", Vt.TokenArray(list(LEVELS)))
    attribute.Set(level)
    prim.CreateAttribute(SOURCE_ATTRIBUTE, Sdf.ValueTypeNames.String).Set(source)


def level_of(prim):
    """``(level, source, prim path it was authored on)`` for ``prim`` or its nearest marked
    ancestor; None when no ancestor is marked."""
    while prim and prim.GetPath().pathString != "/":
        attribute = prim.GetAttribute(ATTRIBUTE)
        if attribute and attribute.HasAuthoredValue():
            source = prim.GetAttribute(SOURCE_ATTRIBUTE)
            return (str(attribute.Get()), str(source.Get()) if source else "",
                    prim.GetPath().pathString)
        prim = prim.GetParent()
    return None


def evidence_gaps(stage) -> list[str]:
    """Paths of the gprims, materials and lights of ``stage`` (as composed) without a level."""
    from pxr import Usd, UsdGeom, UsdLux, UsdShade

    gaps = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        element = (prim.IsA(UsdGeom.Gprim) or prim.IsA(UsdShade.Material)
                   or prim.HasAPI(UsdLux.LightAPI))
        if element and level_of(prim) is None:
            gaps.append(prim.GetPath().pathString)
    return gaps
