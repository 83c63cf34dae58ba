"""What a scene says it knows of itself: the ``lightsim:evidence`` of its elements.

A reconstructed room grades each element by the evidence behind it (``lightsim:evidence``:
documented, analogous, hypothetical; ``lightsim:evidenceSource``: on what it rests; see
``scenes/evidence.py``, which writes them). This module reads them from the composed stage,
variants applied, for the render's JSON and the comparison page: one row per prim that
carries a level (its descendants share it).
"""

from __future__ import annotations

__all__ = ["LEVEL_ORDER", "evidence_listing", "describe_markdown"]

LEVEL_ORDER = ("documented", "analogous", "hypothetical")
"""Levels from most to least reliable (rows are sorted by it; unknown levels come last)."""


def _kind(prim) -> str:
    from pxr import UsdLux, UsdShade

    if prim.HasAttribute("lightsim:support"):
        return "painting"
    if prim.IsA(UsdShade.Material):
        return "material"
    if prim.HasAPI(UsdLux.LightAPI) or any(
            child.HasAPI(UsdLux.LightAPI) for child in prim.GetChildren()):
        return "light"
    return "geometry"


def evidence_listing(stage) -> list[dict]:
    """``[{"prim", "kind", "level", "source"}, ...]`` of the prims of ``stage`` carrying
    ``lightsim:evidence``, most reliable first; a painting also gives its ``size`` evidence
    and whether its canvas is still a ``placeholder``."""
    from pxr import Usd

    rows = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        level = prim.GetAttribute("lightsim:evidence")
        if not level or not level.HasAuthoredValue():
            continue
        source = prim.GetAttribute("lightsim:evidenceSource")
        row = {"prim": prim.GetPath().pathString, "kind": _kind(prim),
               "level": str(level.Get()), "source": str(source.Get()) if source else ""}
        if row["kind"] == "painting":
            size = prim.GetAttribute("lightsim:sizeEvidence")
            canvas = prim.GetChild("Canvas")
            placeholder = canvas.GetAttribute("lightsim:placeholder") if canvas else None
            row.update(size=str(size.Get()) if size and size.HasValue() else None,
                       placeholder=bool(placeholder and placeholder.Get()))
        rows.append(row)
    rank = {level: k for k, level in enumerate(LEVEL_ORDER)}
    return sorted(rows, key=lambda r: (rank.get(r["level"], len(rank)), r["prim"]))


def describe_markdown(stage) -> str:
    """The scene's paintings and graded elements as Markdown tables (what the README shows of
    the bundled camerino, written by ``lightsim scene describe``): each painting's size and
    how it is known, each material and light group with its level and source, and the count
    of elements at each level."""
    from collections import Counter

    rows = evidence_listing(stage)
    lines = ["| Painting | Size (mm) | Size known | From |", "|---|---|---|---|"]
    for row in rows:
        if row["kind"] != "painting":
            continue
        prim = stage.GetPrimAtPath(row["prim"])
        size = prim.GetAttribute("lightsim:size_mm").Get()
        source = prim.GetAttribute("lightsim:sizeSource")
        lines.append(f"| {prim.GetAttribute('lightsim:title').Get()} | "
                     f"{size[0]:.0f} x {size[1]:.0f} | {row['size']} | "
                     f"{source.Get() if source else ''} |")
    lines += ["", "| Element | Evidence | What it rests on |", "|---|---|---|"]
    groups: dict[tuple, list] = {}
    for row in rows:
        if row["kind"] in ("material", "light") or row["prim"].count("/") == 2:
            groups.setdefault((row["level"], row["source"]), []).append(row["prim"])
    for (level, source), prims in groups.items():
        more = f" and {len(prims) - 1} more" if len(prims) > 1 else ""
        lines.append(f"| `{prims[0]}`{more} | {level} | {source} |")
    counts = Counter(row["level"] for row in rows)
    lines += ["", "Graded elements: " + ", ".join(
        f"{counts[level]} {level}" for level in LEVEL_ORDER if counts[level]) + "."]
    return "\n".join(lines) + "\n"
