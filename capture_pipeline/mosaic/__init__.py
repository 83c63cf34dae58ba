"""Mosaics of a painting's tiles: registration (SIFT, RANSAC, one global adjustment) and
composition of the maps by their meaning (albedo with exposure equalisation, normals turned
with their tile, feathered or gradient-domain (multi-spline Poisson) blending, a seam report,
depth re-integrated from the mosaic's normals). Gigapixel output is still to come."""

from capture_pipeline.mosaic.compose import (BLENDS, compose_maps, exposure_gains, mosaic_depth,
                                             rotate_normals, warp_tile)
from capture_pipeline.mosaic.poisson import labels_from_weights, poisson_blend
from capture_pipeline.mosaic.registration import (MODELS, PairMatch, adjust_tiles, match_pair,
                                                  register_tiles)

__all__ = ["BLENDS", "MODELS", "PairMatch", "adjust_tiles", "compose_maps", "exposure_gains",
           "labels_from_weights", "match_pair", "mosaic_depth", "poisson_blend",
           "register_tiles", "rotate_normals", "warp_tile"]
