"""Meshes of painting surfaces: a regular grid over the mask with a vertex per pixel,
decimated by quadric error metrics and optionally closed into a solid panel."""

from capture_pipeline.mesh.decimate import decimate_Garland1997
from capture_pipeline.mesh.grid import GridMesh, export_mesh, grid_mesh
from capture_pipeline.mesh.panel import SolidPanel, border_edges, solid_panel

__all__ = ["GridMesh", "SolidPanel", "border_edges", "decimate_Garland1997", "export_mesh",
           "grid_mesh", "solid_panel"]
