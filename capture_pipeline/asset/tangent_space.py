"""Tangent-space normal maps baked against the mesh they are applied to.

A displaced mesh already carries the relief it resolves; its normal map must hold only the
detail the mesh does not, expressed in the frame the renderer builds at each point: the
interpolated vertex normal N, the tangent T along increasing s (here +x, since ``st`` is an
affine map of (x, y)) made orthogonal to N, and the bitangent B = N x T (towards +t, up the
painting). The baked texel is ``(n . T, n . B, n . N)`` for the measured camera-frame normal
n, so a renderer that perturbs N by the map (glTF's MikkTSpace-style TBN with vertex ``TANGENT``
w = +1, UsdPreviewSurface, Mitsuba's ``normalmap``) gets n back. On a flat mesh the bake is the
identity; on a full-resolution grid it is nearly flat (0, 0, 1).

References
----------
Mikkelsen, M. S. (2008). Simulation of wrinkled surfaces revisited. MSc thesis, University of
Copenhagen (the tangent frame glTF 2.0 prescribes).
Khronos Group (2021). glTF 2.0 Specification, 3.7.2.1 (NORMAL, TANGENT; normal textures).
"""

from __future__ import annotations

import numpy as np

__all__ = ["bake_tangent_space", "vertex_normals", "vertex_tangents"]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n, 3) unit vertex normals: the area-weighted mean of the adjacent faces' normals."""
    corners = vertices[faces]
    face = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])  # 2 x area
    normals = np.zeros_like(vertices, dtype=np.float64)
    for k in range(3):
        np.add.at(normals, faces[:, k], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.where(length > 0, normals / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])


def vertex_tangents(normals: np.ndarray) -> np.ndarray:
    """(n, 4) glTF tangents: +x made orthogonal to each normal, handedness w = +1."""
    tangent = np.array([1.0, 0.0, 0.0]) - normals[:, :1] * normals
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return np.column_stack([tangent, np.ones(len(normals))])


def bake_tangent_space(normals: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                       pitch_mm: float, rows: int = 256) -> np.ndarray:
    """(H, W, 3) tangent-space normal map of (H, W, 3) camera-frame unit ``normals`` against a
    height-field mesh (vertices in mm, texel (i, j) at x = j pitch, y = (H - 1 - i) pitch).

    Texels outside the mesh keep their camera-frame normal (the frame there is taken flat).
    """
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    h, w, _ = normals.shape
    vertex_n = vertex_normals(vertices, faces)
    vertex_t = vertex_tangents(vertex_n)[:, :3]
    triangulation = Triangulation(vertices[:, 0], vertices[:, 1], faces)
    finder = triangulation.get_trifinder()
    interpolators = [LinearTriInterpolator(triangulation, field[:, k], trifinder=finder)
                     for field in (vertex_n, vertex_t) for k in range(3)]
    baked = np.empty((h, w, 3), np.float32)
    x = np.arange(w) * pitch_mm
    for top in range(0, h, rows):
        count = min(rows, h - top)
        y = (h - 1 - np.arange(top, top + count)) * pitch_mm
        grid_x, grid_y = np.meshgrid(x, y)
        values = [np.ma.filled(f(grid_x, grid_y), np.nan) for f in interpolators]
        frame_n, frame_t = np.stack(values[:3], axis=2), np.stack(values[3:], axis=2)
        outside = ~np.isfinite(frame_n).all(axis=2)
        frame_n[outside], frame_t[outside] = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)
        frame_n /= np.linalg.norm(frame_n, axis=2, keepdims=True)
        frame_t -= frame_n * np.sum(frame_t * frame_n, axis=2, keepdims=True)
        frame_t /= np.linalg.norm(frame_t, axis=2, keepdims=True)
        frame_b = np.cross(frame_n, frame_t)
        n = normals[top:top + count]
        baked[top:top + count] = np.stack([np.sum(n * frame_t, axis=2),
                                           np.sum(n * frame_b, axis=2),
                                           np.sum(n * frame_n, axis=2)], axis=2)
    return baked
