"""``lightsim render``, ``selftest``, ``validate`` and ``doctor``: the renderer's commands."""

from __future__ import annotations

import sys
from pathlib import Path

from lightsim.cli.arguments import (count, fraction, input_errors, number, print_record,
                                    resolution, seconds, write_or_print)
from lightsim.errors import SceneError

__all__ = ["add_commands"]


def _render(args) -> int:
    from lightsim.render import QUALITY_PRESETS, RenderSettings, render_scene
    from lightsim.usd.stage import parse_variant_selections

    preset = QUALITY_PRESETS.get(args.quality, {})
    noise = args.noise if args.noise is not None else preset.get("noise")
    spp = args.spp if args.spp is not None else preset.get(
        "spp", 65536 if (noise or args.time_budget) else 64)
    settings = RenderSettings(spp=spp, resolution=args.resolution, seed=args.seed,
                              max_depth=args.max_depth, rr_depth=args.rr_depth,
                              rr_threshold=args.rr_threshold or None, noise=noise,
                              time_budget_s=args.time_budget)
    result = render_scene(args.scene, args.out, variants=parse_variant_selections(args.variant),
                          camera=args.camera, settings=settings, force=args.force,
                          progress=True)
    stats = result.record["luminance_cd_m2"]
    sampling = result.record["sampling"]
    print(f"{result.exr}\n{result.png}\n{result.json}")
    noise_text = ("" if sampling["noise"] is None
                  else f", view noise {100 * sampling['noise']:.1f}%")
    print(f"mean luminance {stats['mean']:.4g} cd/m^2 (median {stats['median']:.4g}, "
          f"p99 {stats['p99']:.4g}); {result.record['spp']} spp with "
          f"{result.record['mitsuba_variant']} in {result.record['seconds']['render']:.1f} s"
          f"{noise_text}" + (" (resumed)" if sampling["resumed"] else ""))
    if sampling.get("noise_target_met") is False:
        print(f"warning: the noise target {100 * settings.noise:.1f}% was not met "
              f"(stopped by {sampling['stopped_because']}); raise --spp or --time-budget",
              file=sys.stderr)
    return 0


def _doctor(args) -> int:
    from lightsim.doctor import doctor_report

    report = doctor_report()
    print_record(report, args.json)
    return 0


def _selftest(args) -> int:
    from lightsim.validate.selftest import format_table, run_selftest, to_json

    with input_errors():
        rows = run_selftest(spp=args.spp, seed=args.seed, only=args.case,
                            progress=sys.stderr.isatty())
    print(to_json(rows) if args.json else format_table(rows))
    return 1 if any(row["status"] == "FAIL" for row in rows) else 0


def _validate(args) -> int:
    if args.target == "export-shader":
        from lightsim.validate.shader_export import shader_source

        with input_errors():
            source = shader_source(args.lang)
        write_or_print(source, args.out, args.force)
        return 0
    if not args.candidate or not args.out:
        raise SceneError("lightsim validate SCENE needs --candidate IMAGE|builtin and --out DIR")
    from lightsim.usd.stage import parse_variant_selections
    from lightsim.validate.tool import ValidationSettings, validate_scene

    settings = ValidationSettings(spp=args.spp, resolution=args.resolution, seed=args.seed,
                                  candidate_space=args.candidate_space,
                                  exposure_match=args.exposure_match,
                                  diffuse_model=args.diffuse_model)
    report = validate_scene(args.target, args.candidate, args.out,
                            variants=parse_variant_selections(args.variant), camera=args.camera,
                            settings=settings, force=args.force, progress=sys.stderr.isatty(),
                            truths_from=args.truths_from)
    for name, truth in report["ground_truths"].items():
        de = truth["delta_e2000"]
        print(f"{name:>6}: CIEDE2000 mean {de['mean']:.3f}, p95 {de['p95']:.3f}; HDR-FLIP mean "
              f"{truth['hdr_flip_mean']:.4f}; luminance ratio median "
              f"{truth['luminance_ratio']['median']:.3f}")
    print(f"{args.out}/report.json")
    return 0



def _flicker(args) -> int:
    from lightsim.flicker import render_flicker
    from lightsim.render import RenderSettings
    from lightsim.usd.stage import parse_variant_selections

    settings = RenderSettings(spp=args.spp, resolution=args.resolution, seed=args.seed,
                              noise=args.noise, time_budget_s=args.time_budget)
    summary = render_flicker(args.scene, args.out,
                             variants=parse_variant_selections(args.variant),
                             camera=args.camera, settings=settings, duration_s=args.duration,
                             fps=args.fps, seed=args.seed, force=args.force, progress=True,
                             denoise=not args.no_denoise)
    print(f"{summary['frames']} frames at {summary['fps']:g}/s from {summary['renders']} "
          f"renders ({len(summary['lights'])} flames) in {args.out}")
    return 0


def _view(args) -> int:
    from lightsim.view.viewer import write_viewer

    from lightsim.usd.stage import parse_variant_selections

    bake = None if args.bake_spp == 0 else {"spp": args.bake_spp, "progress": True}
    result = write_viewer(args.scene, args.out, camera=args.camera,
                          variant_set=args.variant_set, size=args.canvas_size,
                          force=args.force, bake=bake, hypotheses=args.hypothesis,
                          variants=parse_variant_selections(args.variant))
    print(f"{result['out']}/index.html: {', '.join(result['hypotheses'])}")
    for name, why in result["missing"].items():
        print(f"not in the viewer: {name} ({why})", file=sys.stderr)
    if result["metals"]:
        print(f"shown as plain metals (no coat glint; the baked light reflected from the "
              f"mirror direction, a linear model of it at each vertex): "
              f"{', '.join(result['metals'])}", file=sys.stderr)
    if args.snapshot:
        from lightsim.view.snapshot import snapshot_viewer

        camera = f" --camera {args.camera}" if args.camera else ""
        camera += " --resolution {}x{}".format(*args.canvas_size)
        for path in snapshot_viewer(result["out"]):
            print(f"{path} (and .png); to compare it with the path tracer: lightsim validate "
                  f"{args.scene} --candidate {path} --variant {args.variant_set}={path.stem}"
                  f"{camera} --out {Path(result['out']) / 'validation' / path.stem}")
    return 0


def add_commands(commands) -> None:
    from lightsim.render import QUALITY_PRESETS
    from lightsim.validate.shader import DIFFUSE_MODELS
    from lightsim.validate.shader_export import LANGUAGES
    from lightsim.view.bake import BAKE_SPP

    render = commands.add_parser("render", help="render a USD scene to EXR + PNG + JSON")
    render.add_argument("scene", help=".usd, .usda, .usdc or .usdz file")
    render.add_argument("--out", required=True, help="output folder")
    render.add_argument("--variant", action="append", metavar="SET=NAME",
                        help="variant selection, repeatable (e.g. lighting=night_candles)")
    render.add_argument("--camera", metavar="PRIM", help="camera prim path (default: the first)")
    render.add_argument("--spp", type=count(1), default=None,
                        help="samples per pixel (64; with --noise/--time-budget the cap)")
    render.add_argument("--noise", type=fraction, metavar="FRACTION",
                        help="stop at this view noise (median relative standard error of "
                             "luminance), e.g. 2%%")
    render.add_argument("--time-budget", type=seconds, metavar="DURATION",
                        help="stop before rendering longer than this, e.g. 60s or 5min")
    render.add_argument("--quality", choices=sorted(QUALITY_PRESETS),
                        help="preset: preview (8%% noise) or final (2%%)")
    render.add_argument("--resolution", type=resolution, metavar="WxH",
                        help="image size (default: 640 wide, the aperture's aspect)")
    render.add_argument("--seed", type=count(0), default=0, help="random seed (0)")
    render.add_argument("--max-depth", type=count(-1), default=-1,
                        help="longest path (-1: unbounded, ended by Russian roulette)")
    render.add_argument("--rr-depth", type=count(1), default=5,
                        help="depth from which Russian roulette may end paths (5)")
    render.add_argument("--rr-threshold", type=number(0, 1, high_open=True), default=0.05,
                        help="throughput below which Russian roulette plays (0.05; 0.01 for "
                             "a closed bright room; 0 for Mitsuba's rule)")
    render.add_argument("--force", action="store_true", help="overwrite existing outputs")
    render.set_defaults(func=_render)

    flicker = commands.add_parser(
        "flicker", help="the flames' flicker over time: EXR frames, an animation of what a "
                        "visitor sees, the lux on the paintings")
    flicker.add_argument("scene", help=".usd, .usda, .usdc or .usdz file")
    flicker.add_argument("--out", required=True, help="output folder")
    flicker.add_argument("--variant", action="append", metavar="SET=NAME")
    flicker.add_argument("--camera", metavar="PRIM")
    flicker.add_argument("--duration", type=seconds, default=4.0, help="seconds (4s)")
    flicker.add_argument("--fps", type=number(0, 240, low_open=True), default=12.0,
                         help="frames a second (12)")
    flicker.add_argument("--seed", type=count(0), default=0,
                         help="seed of the flicker generators and of the renders (0)")
    flicker.add_argument("--spp", type=count(1), default=64,
                         help="samples per pixel of each flame's render (64)")
    flicker.add_argument("--noise", type=fraction, metavar="FRACTION")
    flicker.add_argument("--time-budget", type=seconds, metavar="DURATION",
                         help="budget of each flame's render")
    flicker.add_argument("--resolution", type=resolution, metavar="WxH")
    flicker.add_argument("--no-denoise", action="store_true",
                         help="show the frames as rendered (the EXRs never are denoised)")
    flicker.add_argument("--force", action="store_true", help="overwrite existing outputs")
    flicker.set_defaults(func=_flicker)

    view = commands.add_parser(
        "view", help="a self-contained web viewer (three.js) of the scene's lighting "
                     "hypotheses, with lightsim's shader")
    view.add_argument("scene", help=".usd, .usda, .usdc or .usdz file")
    view.add_argument("--out", required=True, help="output folder (index.html opens offline)")
    view.add_argument("--camera", metavar="PRIM", help="where the visitor starts")
    view.add_argument("--variant-set", default="lighting",
                      help="the variant set whose variants are the hypotheses (lighting)")
    view.add_argument("--size", dest="canvas_size", type=resolution, default=(1280, 720),
                      metavar="WxH",
                      help="canvas size (1280x720)")
    view.add_argument("--hypothesis", action="append", metavar="NAME",
                      help="a variant to write, repeatable (default: every one)")
    view.add_argument("--variant", action="append", metavar="SET=NAME",
                      help="a selection of another variant set for every hypothesis, "
                           "repeatable (e.g. walls=plaster)")
    view.add_argument("--bake-spp", type=count(0), default=BAKE_SPP, metavar="N",
                      help=f"rays per vertex of the light bake (bounced light, sky, sun; "
                           f"{BAKE_SPP}); 0: point lights alone, no daylight")
    view.add_argument("--snapshot", action="store_true",
                      help="then open it in headless Chromium and write snapshots/NAME.exr "
                           "(the shader's radiance, for lightsim validate) and NAME.png")
    view.add_argument("--force", action="store_true", help="overwrite existing outputs")
    view.set_defaults(func=_view)

    selftest = commands.add_parser("selftest", help="render the closed-form cases, z-tested")
    selftest.add_argument("--spp", type=count(1), default=256, help="samples per pixel (256)")
    selftest.add_argument("--seed", type=count(0), default=1)
    selftest.add_argument("--case", action="append", help="run only cases starting with this")
    selftest.add_argument("--json", action="store_true")
    selftest.set_defaults(func=_selftest)

    validate = commands.add_parser(
        "validate", help="a real-time shader's image against the ground truth; or "
                         "'validate export-shader --lang glsl|hlsl|unity|threejs'")
    validate.add_argument("target", help="SCENE (.usd*) or 'export-shader'")
    validate.add_argument("--candidate", help="image file (EXR/PNG/TIFF) or 'builtin'")
    validate.add_argument("--out", help="output folder (export-shader: a file)")
    validate.add_argument("--candidate-space", choices=["linear", "srgb"], default="linear")
    validate.add_argument("--truths-from", metavar="DIR",
                          help="an earlier validation of the same view: its ground truths are "
                               "reused where inputs and settings match")
    validate.add_argument("--exposure-match", action="store_true",
                          help="scale the candidate's luminance onto the ground truth's")
    validate.add_argument("--diffuse-model", choices=list(DIFFUSE_MODELS), default="reference",
                          help="built-in shader's diffuse term: equation (1) or a varnish coat")
    validate.add_argument("--variant", action="append", metavar="SET=NAME")
    validate.add_argument("--camera", metavar="PRIM")
    validate.add_argument("--spp", type=count(1), default=256)
    validate.add_argument("--resolution", type=resolution, metavar="WxH")
    validate.add_argument("--seed", type=count(0), default=0)
    validate.add_argument("--lang", choices=list(LANGUAGES), default="glsl")
    validate.add_argument("--force", action="store_true")
    validate.set_defaults(func=_validate)

    doctor = commands.add_parser("doctor", help="variant, LLVM library, versions, threads")
    doctor.add_argument("--json", action="store_true")
    doctor.set_defaults(func=_doctor)

