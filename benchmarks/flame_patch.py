"""Candlelight in the camerino: Mitsuba's ``path`` against lightsim's interior integrator with and
without the flame patch (light from the surface a flame first strikes, connected to every vertex).

Each renders the room view of a night lighting (XYZ film, 360x240, the demo's view and size) in
PASSES independent passes of SPP samples. The per-pixel relative error on the plaster of the
east wall (``demo_noise.WALL``) comes from the spread of the passes, as its median and as its
root mean square (fireflies are in the second, not the first). Efficiency is
1 / (RMS error^2 x seconds). Mean luminances show that all estimate the same image.

Run: ``.venv/bin/python benchmarks/flame_patch.py [--spp 16] [--passes 8]
[--lighting night_candles|night_oil_lamps|night_torches] [--max-depth -1]
[--walls corami|plaster] [--coat-roughness R]`` (the walls' variant: the corami, glossy, by
default; ``--coat-roughness`` overrides their varnish's roughness, 0 for a mirror).
"""

from __future__ import annotations

import argparse
import resource

import numpy as np

from daylight_portals import render_passes
from demo_noise import WALL

CAMERA = "/Camerino/Cameras/Room"


def measure(mi, scene, integrator, spp, passes, film_to_cd):
    images, seconds = render_passes(mi, scene, integrator, spp, passes, film_to_cd)
    mean = images.mean(axis=0)
    relative = (images.std(axis=0, ddof=1) / np.sqrt(passes) / np.maximum(mean, 1e-12))[WALL]
    rms = float(np.sqrt(np.mean(relative**2)))
    return {"seconds": seconds, "wall_cd_m2": float(mean[WALL].mean()),
            "view_cd_m2": float(mean.mean()), "median": float(np.median(relative)),
            "rms": rms, "efficiency": 1.0 / (rms**2 * seconds)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--passes", type=int, default=8)
    parser.add_argument("--lighting", default="night_candles")
    parser.add_argument("--max-depth", type=int, default=-1)
    parser.add_argument("--walls", choices=["corami", "plaster"], default="corami")
    parser.add_argument("--coat-roughness", type=float, default=None)
    args = parser.parse_args()

    from lightsim.mitsuba.interior import interior_integrator
    from lightsim.mitsuba.spectra import LUMINANCE_PER_FILM_Y
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import sensor_dict, translate_stage
    from scenes.camerino import DEFAULT_SCENE

    mi, choice = mitsuba()
    info = open_stage(DEFAULT_SCENE, {"lighting": args.lighting, "walls": args.walls})
    if args.coat_roughness is not None:
        from pxr import Sdf

        info.stage.GetPrimAtPath("/Camerino/Looks/Walls").CreateAttribute(
            "lightsim:coatRoughness", Sdf.ValueTypeNames.Float).Set(args.coat_roughness)
    translation = translate_stage(info, CAMERA)
    scene_dict = {**translation.scene,
                  "sensor": sensor_dict(translation.camera, 360, 240, args.spp, "box"),
                  "integrator": {"type": "path", "max_depth": args.max_depth}}
    scene = mi.load_dict(scene_dict)
    results = {}
    for name, integrator in (
            ("path", None),
            ("interior, no flame patch", interior_integrator(args.max_depth, flame_patch=False)),
            ("interior, flame patch", interior_integrator(args.max_depth, flame_patch=True))):
        results[name] = measure(mi, scene, integrator, args.spp, args.passes,
                                LUMINANCE_PER_FILM_Y)
    coat = "" if args.coat_roughness is None else f" (coat roughness {args.coat_roughness})"
    print(f"camerino {args.lighting}, walls {args.walls}{coat}, room view 360x240, "
          f"{args.passes} x {args.spp} spp, "
          f"max_depth {args.max_depth}, {choice.variant}")
    print("integrator | seconds | wall cd/m2 | view cd/m2 | wall error (median) | "
          "wall error (RMS) | efficiency")
    for name, r in results.items():
        print(f"{name} | {r['seconds']:.1f} | {r['wall_cd_m2']:.3f} | {r['view_cd_m2']:.3f} | "
              f"{100 * r['median']:.1f} % | {100 * r['rms']:.1f} % | {r['efficiency']:.3g}")
    ratio = results["interior, flame patch"]["efficiency"] / results["path"]["efficiency"]
    print(f"flame patch / path efficiency: {ratio:.1f}x; peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
