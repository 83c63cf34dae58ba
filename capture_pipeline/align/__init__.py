"""Aligning the painting mesh with a photogrammetry mesh of it in its frame: point-to-plane
ICP (trimmed, Huber-weighted, optional uniform scale) after an in-plane start from the relief
(phase correlation), a closed-form start from picked point pairs, and a scale from measured
distances."""

from capture_pipeline.align.icp import (IcpResult, apply_similarity, icp_point_to_plane,
                                        rotation_matrix, scale_from_references,
                                        similarity_matrix)
from capture_pipeline.align.normals import point_normals
from capture_pipeline.align.painting import align_painting
from capture_pipeline.align.pairs import similarity_from_pairs
from capture_pipeline.align.relief import height_map, register_relief

__all__ = ["IcpResult", "align_painting", "apply_similarity", "height_map",
           "icp_point_to_plane", "point_normals", "register_relief", "rotation_matrix",
           "scale_from_references", "similarity_from_pairs", "similarity_matrix"]
