"""Mosaics of a painting's tiles: registration (SIFT, RANSAC, one global adjustment) and
composition of the maps by their meaning (albedo with exposure equalisation, normals turned
with their tile, feathered blending, a seam report, depth re-integrated from the mosaic's
normals). Gradient-domain blending and gigapixel output are still to come."""

from capture_pipeline.mosaic.compose import (compose_maps, exposure_gains, mosaic_depth,
                                             rotate_normals, warp_tile)
from capture_pipeline.mosaic.registration import (MODELS, PairMatch, adjust_tiles, match_pair,
                                                  register_tiles)

__all__ = ["MODELS", "PairMatch", "adjust_tiles", "compose_maps", "exposure_gains",
           "match_pair", "mosaic_depth", "register_tiles", "rotate_normals", "warp_tile"]
