"""Mosaics of a painting's tiles: registration (SIFT, RANSAC, one global adjustment).

Warping each map by its meaning, blending and gigapixel output are still to come."""

from capture_pipeline.mosaic.registration import (MODELS, PairMatch, adjust_tiles, match_pair,
                                                  register_tiles)

__all__ = ["MODELS", "PairMatch", "adjust_tiles", "match_pair", "register_tiles"]
