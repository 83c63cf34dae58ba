"""How far the real-time viewer is from the path tracer, per lighting hypothesis.

For each hypothesis ``lightsim view`` can show, the viewer's radiance (its float target, the
lights at their mean intensity, read back from headless Chromium's SwiftShader WebGL 2) is
written as an EXR (``lightsim view --snapshot``) and compared by ``lightsim validate`` with the path tracer's
direct-light (max depth 2) and full (max depth 8) renders of the same camera: mean and 95th
percentile CIEDE2000 (under one white: the truth's 99th-percentile luminance), mean HDR-FLIP,
and the median luminance ratio. Two readings of the same viewer: its point lights alone
(``lightsimRadiance({baked: false})``) and with the light bake (bounced light, sky, sun). The
numpy reference shader (``--candidate builtin``) is run the same way on the hypotheses without
daylight: the viewer's shader is that one on the GPU, with the varnish's coat term on every
material whose ior is not 1 (the built-in runs equation (1) as published), without the
built-in's 4x4 supersampling, and with the spots' cones, which the built-in's point lights do not
have.

Run: ``.venv/bin/python benchmarks/viewer_validation.py [--resolution 240x160] [--spp 256]
[--bake-spp 128] [--hypothesis NAME ...]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CAMERA = "/Camerino/Cameras/Room"


def main():
    from lightsim.cli.arguments import resolution
    from lightsim.validate.tool import ValidationSettings, validate_scene
    from lightsim.view.bake import BAKE_SPP
    from lightsim.view.snapshot import snapshot_viewer
    from lightsim.view.viewer import write_viewer

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=resolution, default=(240, 160))
    parser.add_argument("--spp", type=int, default=256)
    parser.add_argument("--bake-spp", type=int, default=BAKE_SPP)
    parser.add_argument("--hypothesis", action="append")
    parser.add_argument("--walls", default="plaster",
                        help="the walls' variant: plaster (the README's figures) or corami, "
                             "which the viewer shows as plain metals")
    args = parser.parse_args()
    room = {"walls": args.walls}
    scene = ROOT / "scenes" / "camerino.usda"
    settings = ValidationSettings(spp=args.spp, resolution=args.resolution)
    print("hypothesis | candidate | truth | CIEDE2000 mean | p95 | HDR-FLIP | luminance ratio "
          "(median) | mean luminance candidate / truth")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        result = write_viewer(scene, folder / "viewer", camera=CAMERA, size=args.resolution,
                              bake={"spp": args.bake_spp}, hypotheses=args.hypothesis,
                              variants=room)
        print(f"viewer written in {time.perf_counter() - t0:.0f} s "
              f"({len(result['hypotheses'])} hypotheses, bake {args.bake_spp} rays a vertex)")
        for hypothesis in result["hypotheses"]:
            variants = {"lighting": hypothesis, **room}
            candidates = []
            for baked in (True,) if hypothesis.startswith("day") else (False, True):
                [exr] = snapshot_viewer(folder / "viewer", folder / f"snapshots_{baked}",
                                        [hypothesis], baked)
                candidates.append(("viewer + bake" if baked else "viewer, point lights",
                                   str(exr)))
            if not hypothesis.startswith("day"):
                candidates.append(("numpy builtin", "builtin"))
            first = None
            for label, candidate in candidates:
                out = folder / f"v_{hypothesis}_{label.replace(' ', '_')}"
                report = validate_scene(scene, candidate, out, variants, CAMERA, settings,
                                        truths_from=first)
                first = first or out
                for truth, r in report["ground_truths"].items():
                    de = r["delta_e2000"]
                    means = r["mean_luminance_cd_m2"]
                    print(f"{hypothesis} | {label} | {truth} | {de['mean']:.2f} | "
                          f"{de['p95']:.2f} | {r['hdr_flip_mean']:.3f} | "
                          f"{r['luminance_ratio']['median']:.3f} | "
                          f"{means['candidate'] / means['truth']:.3f}", flush=True)


if __name__ == "__main__":
    main()
