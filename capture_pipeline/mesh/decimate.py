"""Decimation of relief meshes by quadric error metrics (Garland and Heckbert 1997).

Edge collapses are chosen by the squared distance to the planes of the original faces around
each vertex, so flat areas lose vertices first and brush strokes, craquelure and a panel's warp
keep theirs. The collapses run in fast-simplification (a C++ implementation of the method) with
the mesh border preserved, so the outline of the painting, and the sides of a solid panel built
on it, stay put. Texture coordinates of a height-field grid are an affine function of (x, y);
that map is fitted on the input and re-applied to the surviving vertices.

References
----------
Garland, M. and Heckbert, P. S. (1997). Surface simplification using quadric error metrics.
SIGGRAPH 97, 209-216. doi:10.1145/258734.258849
"""

from __future__ import annotations

import numpy as np

from capture_pipeline.mesh.grid import GridMesh

__all__ = ["decimate_Garland1997"]


def decimate_Garland1997(mesh: GridMesh, fraction: float) -> GridMesh:
    """The mesh reduced to about ``fraction`` (0, 1] of its triangles, border kept.

    Raises
    ------
    ValueError
        ``fraction`` outside (0, 1].
    """
    import fast_simplification

    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"the decimation fraction must be in (0, 1], got {fraction}")
    if fraction == 1.0:
        return mesh
    vertices, faces = fast_simplification.simplify(
        mesh.vertices.astype(np.float64), mesh.faces.astype(np.int32),
        target_count=max(2, int(round(fraction * len(mesh.faces)))), preserve_border=True)
    design = np.column_stack([mesh.vertices[:, :2], np.ones(len(mesh.vertices))])
    affine, *_ = np.linalg.lstsq(design, mesh.st, rcond=None)
    st = np.column_stack([vertices[:, :2], np.ones(len(vertices))]) @ affine
    return GridMesh(vertices, faces.astype(np.int64), st)
