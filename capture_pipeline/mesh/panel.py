"""A solid panel: the painted surface closed by a flat back and vertical sides.

A painting on wood is a slab, not a sheet: seen at a grazing angle, lit from the side or
casting a shadow on the wall, its edges matter. The back is the front's own triangulation
flattened to ``z = min(front) - thickness`` and reversed; every border edge of the front (an
edge of one triangle only) gets a wall of two triangles down to the back. The result is closed
(watertight) whenever the front is a manifold height field, and its faces are labelled front or
panel so the paint and the wood take different materials.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capture_pipeline.mesh.grid import GridMesh

__all__ = ["SolidPanel", "border_edges", "solid_panel"]


@dataclass
class SolidPanel(GridMesh):
    """A closed mesh; ``front`` (m,) bool marks the painted faces (the rest: back and sides)."""

    front: np.ndarray = None

    def parts(self) -> tuple[GridMesh, GridMesh]:
        """(painted front, back and sides) as two meshes without unused vertices."""
        return _submesh(self, self.front), _submesh(self, ~self.front)


def _submesh(mesh: GridMesh, keep: np.ndarray) -> GridMesh:
    faces = mesh.faces[keep]
    used, inverse = np.unique(faces, return_inverse=True)
    return GridMesh(mesh.vertices[used], inverse.reshape(faces.shape), mesh.st[used])


def border_edges(faces: np.ndarray) -> np.ndarray:
    """(k, 2) directed edges that belong to a single triangle, in that triangle's order."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return edges[counts[inverse.ravel()] == 1]


def solid_panel(mesh: GridMesh, thickness_mm: float) -> SolidPanel:
    """Close the front ``mesh`` (mm, z towards the viewer) into a panel ``thickness_mm`` thick
    below its lowest point.

    Raises
    ------
    ValueError
        A non-positive thickness, or a front without a border (already closed).
    """
    if not thickness_mm > 0:
        raise ValueError(f"the panel thickness must be positive, got {thickness_mm} mm")
    n = len(mesh.vertices)
    border = border_edges(mesh.faces)
    if len(border) == 0:
        raise ValueError("the front mesh has no border to close")
    back = mesh.vertices.copy()
    back[:, 2] = mesh.vertices[:, 2].min() - thickness_mm
    a, b = border[:, 0], border[:, 1]
    # A border edge a -> b runs the front's way round; the wall below it runs b -> a (each
    # edge is shared by opposite orientations), which faces it outwards.
    walls = np.concatenate([np.stack([b, a, a + n], axis=1), np.stack([b, a + n, b + n], axis=1)])
    faces = np.concatenate([mesh.faces, mesh.faces[:, ::-1] + n, walls])
    front = np.zeros(len(faces), bool)
    front[:len(mesh.faces)] = True
    return SolidPanel(np.concatenate([mesh.vertices, back]), faces,
                      np.concatenate([mesh.st, mesh.st]), front)
