"""The paintings the sources place in the camerino, with what is known of each.

The reference reconstruction (after the inventory of Ippolito II d'Este's goods at Tivoli,
3-4 December 1572; Borgia 2008 edits it, Occhipinti 2009 follows the pictures' dispersal in
1587) hangs Titian's portrait of Alfonso I d'Este with Raphael's Holy Family with a Lamb,
Palma il Vecchio's Schiava and Bella, a portrait of Henry II of France from the circle of
Francois Clouet, and Ludovico Mazzolino's two small panels, the Massacre of the Innocents and
the Circumcision, in frames "gilded with mordant".

Each entry gives the canvas (or panel) as (width, height) in mm and how its size is known:

* ``"documented"``: the size the present owner publishes (``size_source``);
* ``"hypothetical"``: no published size was found; the size is assumed from paintings of the
  same kind and says so (``size_source``), until a measurement replaces it.

Where the paintings hung in the room is not recorded: every placement (wall, height, position
along the wall) is hypothetical. Frames are hypothetical too, except that Mazzolino's panels
had mordant-gilded ones (``frame``: ``"mordant_gilt"``: gold leaf laid on an oil mordant,
rougher than water gilding; ``"gilt"`` otherwise).

References
----------
Borgia, R. (ed.) (2008). Inventario dei beni del cardinale Ippolito II d'Este trovati nel
palazzo e giardino di Tivoli (3-4 dicembre 1572). Annali del Liceo Classico Amedeo di Savoia
di Tivoli, 21, 39-80.
Occhipinti, C. (2009). Roma 1587. La dispersione della quadreria estense e gli acquisti del
cardinale Ferdinando de' Medici. Studi di Memofonte, 2.
"""

from __future__ import annotations

__all__ = ["PAINTINGS", "IOR_BY_SUPPORT", "PLACEMENT_SOURCE", "viewing_distance_m"]

PLACEMENT_SOURCE = ("the 1572 inventory places the painting in the camerino, not on a wall: "
                    "wall, height and position are assumed")

_SAME_FORMAT = "assumed: no published size found; the format of {like}"

PAINTINGS = {
    "Alfonso": {
        "title": "Titian, Portrait of Alfonso I d'Este", "support": "canvas",
        "canvas_mm": (984, 1270), "size": "documented",
        "size_source": "Metropolitan Museum of Art, New York: oil on canvas, 127 x 98.4 cm",
        "frame_mm": (1230, 1540), "frame": "gilt",
        "wall": "north", "along_m": 0.0, "centre_height_m": 1.95,
        "texture": "alfonso_placeholder.png"},
    "HolyFamily": {
        "title": "Raphael, The Holy Family with a Lamb", "support": "wood",
        "canvas_mm": (215, 280), "size": "documented",
        "size_source": "Museo del Prado, Madrid, P000296: oil on panel, 28 x 21.5 cm",
        "frame_mm": (335, 400), "frame": "gilt",
        "wall": "south", "along_m": -0.9, "centre_height_m": 1.55,
        "texture": "madonna_placeholder.png"},
    "Bella": {
        "title": "Palma il Vecchio, Portrait of a Young Woman ('La Bella')", "support": "canvas",
        "canvas_mm": (800, 950), "size": "documented",
        "size_source": ("Museo Nacional Thyssen-Bornemisza, Madrid, inv. 310 (1959.2): oil on "
                        "canvas, 95 x 80 cm (some catalogues give 90 x 80 cm)"),
        "frame_mm": (1000, 1150), "frame": "gilt",
        "wall": "west", "along_m": -0.25, "centre_height_m": 1.9,
        "texture": "bella_placeholder.png"},
    "Schiava": {
        "title": "Palma il Vecchio, Portrait of a Woman ('La Schiava')", "support": "canvas",
        "canvas_mm": (800, 950), "size": "hypothetical",
        "size_source": _SAME_FORMAT.format(like="Palma's half-length women (La Bella, 95 x 80 cm)"),
        "frame_mm": (1000, 1150), "frame": "gilt",
        "wall": "south", "along_m": 0.8, "centre_height_m": 1.9,
        "texture": "schiava_placeholder.png"},
    "HenryII": {
        "title": "Circle of Francois Clouet, Portrait of Henry II of France", "support": "wood",
        "canvas_mm": (250, 320), "size": "hypothetical",
        "size_source": _SAME_FORMAT.format(like="the Clouet workshop's small panel portraits"),
        "frame_mm": (370, 440), "frame": "gilt",
        "wall": "west", "along_m": -2.05, "centre_height_m": 1.7,
        "texture": "henry_placeholder.png"},
    "Massacre": {
        "title": "Ludovico Mazzolino, The Massacre of the Innocents", "support": "wood",
        "canvas_mm": (330, 400), "size": "hypothetical",
        "size_source": _SAME_FORMAT.format(like="Mazzolino's small devotional panels"),
        "frame_mm": (430, 500), "frame": "mordant_gilt",
        "wall": "north", "along_m": -1.6, "centre_height_m": 1.75,
        "texture": "history_placeholder.png"},
    "Circumcision": {
        "title": "Ludovico Mazzolino, The Circumcision", "support": "wood",
        "canvas_mm": (330, 400), "size": "hypothetical",
        "size_source": _SAME_FORMAT.format(like="Mazzolino's small devotional panels"),
        "frame_mm": (430, 500), "frame": "mordant_gilt",
        "wall": "north", "along_m": 1.6, "centre_height_m": 1.75,
        "texture": "temple_placeholder.png"},
}
"""Painting name (its prim under ``/Camerino/Paintings``) -> what is known and where it hangs:
sizes (width, height) in mm, support, frame, wall and placement (metres), placeholder texture."""

IOR_BY_SUPPORT = {"wood": 1.55, "canvas": 1.45}
"""Refractive index of the varnished paint layer by support."""


def viewing_distance_m(name: str) -> float:
    """Where a visitor stands to look at ``name``: 1.5 frame diagonals, at least 0.8 m (a
    hypothetical rule of thumb; it gives the 3 m of the portrait's visitor view)."""
    fw, fh = (v / 1000.0 for v in PAINTINGS[name]["frame_mm"])
    return max(0.8, 1.5 * (fw * fw + fh * fh) ** 0.5)
