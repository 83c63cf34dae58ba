"""Benchmark: the flames' images in a mirror varnish, as fireflies on the painting across the room.

A synthetic panel (``capture_pipeline.synthetic``: its true maps, as an asset) hangs in
Alfonso's frame and is rendered from the ``PaintingDetail`` camera by candlelight (96x64,
64 spp, as ``tests/test_capture_chain.py`` renders it) twice, with seeds 1 and 2, for each of:
plaster walls, the corami with a mirror varnish (coat roughness 0) and the corami as the scene
has them (a rough varnish). Printed: the mean CIEDE2000 between the two seeds' 6 x 6 pixel
block means over the painting (the Monte Carlo floor a comparison of two renders can reach),
its maximum, and the painting's mean luminance in each render.

    .venv/bin/python benchmarks/varnish_fireflies.py [--spp 64] [--lighting night_candles]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CROP = (slice(20, 44), slice(24, 72))
"""Rows and columns of the painting in the 96x64 view."""


def _blocks(image):
    return image[CROP].reshape(4, 6, 8, 6, 3).mean(axis=(1, 3))


def _lab(xyz, white_y):
    import colour

    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    return colour.XYZ_to_Lab(xyz / white_y, white)


def _render(scene, walls, coat_roughness, lighting, spp, seed):
    """(H, W, 3) XYZ of the painting camera; a layer over ``scene`` sets the walls' varnish
    roughness when ``coat_roughness`` is given (a local opinion outweighs the variant's)."""
    from pxr import Sdf

    from lightsim.render import RenderSettings, render_channels
    from lightsim.usd.stage import layer_over

    if coat_roughness is not None:
        layer = layer_over(scene)
        walls_spec = Sdf.CreatePrimInLayer(layer, "/Camerino/Looks/Walls")
        Sdf.AttributeSpec(walls_spec, "lightsim:coatRoughness", Sdf.ValueTypeNames.Float,
                          Sdf.VariabilityVarying, True).default = float(coat_roughness)
        scene = scene.with_name(f"coat_{coat_roughness}.usda")
        layer.Export(str(scene))
    channels, _ = render_channels(scene, {"lighting": lighting, "walls": walls},
                                  "/Camerino/Cameras/PaintingDetail",
                                  RenderSettings(spp=spp, pass_spp=spp, resolution=(96, 64),
                                                 seed=seed), vision=False)
    return channels[..., :3].astype(np.float64)


def main():
    from capture_pipeline.asset.painting import write_painting_asset
    from capture_pipeline.colour.ciede2000 import delta_E_CIE2000
    from capture_pipeline.synthetic import render_capture_session
    from lightsim.cli import main as cli

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--lighting", default="night_candles")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        facts = render_capture_session(folder / "session", size_px=(72, 96), alpha=0.0, seed=3)
        write_painting_asset(folder / "session" / "truth", folder / "scene" / "assets" / "truth",
                             "wood", facts["size_mm"])
        scene = folder / "scene" / "truth.usda"
        assert cli(["scene", "build", "--out", str(scene), "--asset",
                    "Alfonso=./assets/truth/painting.usda"]) == 0
        print(f"{args.lighting}, PaintingDetail 96x64, {args.spp} spp, seeds 1 and 2")
        print("walls | varnish | CIEDE2000 seed to seed, mean / max | painting Y, cd/m2")
        for walls, roughness, label in (("plaster", None, "-"), ("corami", 0.0, "mirror"),
                                        ("corami", None, "the scene's")):
            one, two = (_render(scene, walls, roughness, args.lighting, args.spp, seed)
                        for seed in (1, 2))
            white = np.percentile(one[..., 1][CROP], 99)
            difference = delta_E_CIE2000(_lab(_blocks(one), white), _lab(_blocks(two), white))
            print(f"{walls} | {label} | {difference.mean():.2f} / {difference.max():.2f} | "
                  f"{one[..., 1][CROP].mean():.4f}, {two[..., 1][CROP].mean():.4f}")


if __name__ == "__main__":
    main()
