"""Daylight through the camerino's window: Mitsuba's ``path`` against lightsim's interior
integrator (portal sampling of the sky, the sun through the window as its sunlit patch).

Each renders a view of ``lighting=day`` (XYZ film, 320x213) in PASSES independent passes of SPP
samples; the per-pixel relative standard error on a patch of plaster (``WALLS``: the north wall
left of the portrait in the visitor's view; the east wall beside the window, lit by the sunlit
floor, in the room view) comes from the spread of the passes, as does the median over the whole
view. Efficiency is 1 / (relative error^2 x seconds): how much accuracy a CPU second buys. The
interior integrator runs twice: with the sunlit-patch connection combined with direct sun by
multiple importance sampling (``interior``) and with the connection alone (``no sun MIS``).
Mean luminances show that all estimate the same image.

Run: ``.venv/bin/python benchmarks/daylight_portals.py [--spp 8] [--passes 8]
[--camera Visitor|Room] [--walls corami|plaster]`` (the walls' variant: the corami by default).
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

WALLS = {"Visitor": (slice(5, 40), slice(5, 60)), "Room": (slice(90, 150), slice(262, 300))}
"""Rows and columns of the plaster patch in each 320x213 view."""


def render_passes(mi, scene, integrator, spp, passes, film_to_cd):
    """((passes, H, W) luminance images, seconds for all passes): kernels compiled untimed."""
    mi.render(scene, spp=1, integrator=integrator)
    images = []
    t0 = time.perf_counter()
    for k in range(passes):
        images.append(np.array(mi.render(scene, seed=k, spp=spp, integrator=integrator))[..., 1])
    return np.array(images) * film_to_cd, time.perf_counter() - t0


def measure(mi, scene, integrator, spp, passes, film_to_cd, wall):
    images, seconds = render_passes(mi, scene, integrator, spp, passes, film_to_cd)
    mean = images.mean(axis=0)
    relative = images.std(axis=0, ddof=1) / np.sqrt(passes) / np.maximum(mean, 1e-12)
    error = float(np.median(relative[wall]))
    return {"seconds": seconds, "wall_cd_m2": float(mean[wall].mean()),
            "view_cd_m2": float(mean.mean()), "wall_error": error,
            "view_error": float(np.median(relative[mean > 0])),
            "efficiency": 1.0 / (error**2 * seconds)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=8)
    parser.add_argument("--passes", type=int, default=8)
    parser.add_argument("--camera", choices=sorted(WALLS), default="Visitor")
    parser.add_argument("--walls", choices=["corami", "plaster"], default="corami")
    args = parser.parse_args()

    from lightsim.mitsuba.interior import assemble, daylight_from_emitter, interior_integrator
    from lightsim.mitsuba.spectra import LUMINANCE_PER_FILM_Y
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import sensor_dict, translate_stage
    from scenes.camerino import DEFAULT_SCENE

    mi, choice = mitsuba()
    translation = translate_stage(open_stage(DEFAULT_SCENE, {"lighting": "day",
                                                            "walls": args.walls}),
                                  f"/Camerino/Cameras/{args.camera}")
    sensor = sensor_dict(translation.camera, 320, 213, args.spp, "box")
    results = {}
    for name in ("path", "no sun MIS", "interior"):
        if name == "path":  # Mitsuba's own, with the sky in the scene
            scene_dict, integrator = {**translation.scene, "integrator": {"type": "path"}}, None
        else:  # Mitsuba's roulette in every row, as the README's table was measured
            scene_dict, integrator = assemble(translation.scene, translation.portals,
                                              rr_threshold=None)
        if name == "no sun MIS":
            sky = next(k for k, v in translation.scene.items()
                       if isinstance(v, dict) and v.get("type") in ("sunsky", "envmap"))
            integrator = interior_integrator(-1, 5, translation.portals,
                                             daylight_from_emitter(translation.scene[sky]),
                                             sun_mis=False)
        scene_dict["sensor"] = sensor
        results[name] = measure(mi, mi.load_dict(scene_dict), integrator, args.spp,
                                args.passes, LUMINANCE_PER_FILM_Y, WALLS[args.camera])
    print(f"camerino day, walls {args.walls}, {args.camera} view 320x213, {args.passes} x "
          f"{args.spp} spp, {choice.variant}")
    print("integrator | seconds | wall cd/m2 | view cd/m2 | wall rel. error | view rel. error"
          " | efficiency")
    for name, r in results.items():
        print(f"{name} | {r['seconds']:.1f} | {r['wall_cd_m2']:.2f} | {r['view_cd_m2']:.2f} | "
              f"{100 * r['wall_error']:.1f} % | {100 * r['view_error']:.1f} % | "
              f"{r['efficiency']:.2f}")
    ratio = results["interior"]["efficiency"] / results["path"]["efficiency"]
    print(f"interior / path efficiency: {ratio:.1f}x; peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
