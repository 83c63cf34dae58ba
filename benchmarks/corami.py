"""Benchmark: what the corami change in the camerino, under every lighting variant.

For each lighting variant, the ``Visitor`` view (the portrait from 3 m) is rendered with the
walls as the sources describe them (``walls=corami``: silver under a yellow varnish) and as
bare plaster (``walls=plaster``), at the same samples and seed. Printed per variant and walls:
the view's mean luminance, the illuminance on the portrait (the white probe of
``lightsim render``: direct and interreflected light), the chromaticity of the light on it,
and the seconds the render took.

    .venv/bin/python benchmarks/corami.py [--spp 64] [--resolution 160x107] [--lighting day ...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    from lightsim.cli.arguments import resolution
    from lightsim.render import RenderSettings, render_scene
    from scenes.camerino import DEFAULT_SCENE, LIGHTING

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--resolution", type=resolution, default=(160, 107))
    parser.add_argument("--lighting", action="append")
    args = parser.parse_args()
    print("lighting | walls | view mean cd/m² | lux on Alfonso | light on it (x, y) | s")
    with tempfile.TemporaryDirectory() as tmp:
        for lighting in args.lighting or list(LIGHTING):
            for walls in ("corami", "plaster"):
                t0 = time.perf_counter()
                result = render_scene(
                    DEFAULT_SCENE, Path(tmp) / f"{lighting}_{walls}",
                    {"lighting": lighting, "walls": walls}, "/Camerino/Cameras/Visitor",
                    RenderSettings(spp=args.spp, pass_spp=args.spp, resolution=args.resolution))
                record = result.record
                lux = [p["illuminance_lx"]["mean"] for p in record.get("paintings", [])
                       if p["prim"].endswith("/Alfonso")]
                xy = record.get("illuminant_xy") or (float("nan"),) * 2
                print(f"{lighting} | {walls} | {record['luminance_cd_m2']['mean']:.4g} | "
                      f"{lux[0] if lux else float('nan'):.4g} | ({xy[0]:.4f}, {xy[1]:.4f}) | "
                      f"{time.perf_counter() - t0:.0f}", flush=True)


if __name__ == "__main__":
    main()
