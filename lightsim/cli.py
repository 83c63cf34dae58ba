"""``lightsim``: the umbrella command. Each subcommand parses, calls one library function, prints.

Exit codes: 0 success, 1 unexpected failure, 2 invalid input (scene, parameters, existing
outputs without ``--force``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import sys

from lightsim.errors import EXIT_BAD_INPUT, OutputExistsError, SceneError

__all__ = ["main", "build_parser"]


@contextlib.contextmanager
def _input_errors():
    """A library's bad-input errors (ValueError and its subclasses, an output that exists) as
    a SceneError: the message already names the file; ``main`` exits 2."""
    try:
        yield
    except (ValueError, FileExistsError) as error:
        raise SceneError(str(error)) from None


def _resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must look like WIDTHxHEIGHT, e.g. 640x480")
    return width, height


def _fraction(text: str) -> float:
    """``2%`` or ``0.02``."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be a fraction such as 2% or 0.02")
    return value


def _seconds(text: str) -> float:
    """``60``, ``60s``, ``5min``."""
    units = {"s": 1.0, "min": 60.0, "m": 60.0, "h": 3600.0}
    for suffix in sorted(units, key=len, reverse=True):
        if text.endswith(suffix):
            text, factor = text[:-len(suffix)], units[suffix]
            break
    else:
        factor = 1.0
    try:
        return float(text) * factor
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be a duration such as 60s or 5min")


def _cmd_render(args) -> int:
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
    result = render_scene(args.scene, args.out, parse_variant_selections(args.variant),
                          args.camera, settings, force=args.force, progress=True)
    stats = result.record["luminance_cd_m2"]
    sampling = result.record["sampling"]
    print(f"{result.exr}\n{result.png}\n{result.json}")
    noise_text = "" if sampling["noise"] is None else f", view noise {100 * sampling['noise']:.1f}%"
    print(f"mean luminance {stats['mean']:.4g} cd/m^2 (median {stats['median']:.4g}, "
          f"p99 {stats['p99']:.4g}); {result.record['spp']} spp with "
          f"{result.record['mitsuba_variant']} in {result.record['seconds']['render']:.1f} s"
          f"{noise_text}" + (" (resumed)" if sampling["resumed"] else ""))
    if sampling.get("noise_target_met") is False:
        print(f"warning: the noise target {100 * settings.noise:.1f}% was not met "
              f"(stopped by {sampling['stopped_because']}); raise --spp or --time-budget",
              file=sys.stderr)
    return 0


def _cmd_doctor(args) -> int:
    from lightsim.doctor import doctor_report

    report = doctor_report()
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for key, value in report.items():
            print(f"{key:>16}: {value}")
    return 0


def _cmd_scene_build(args) -> int:
    from scenes.camerino import build_camerino

    assets, notes = {}, []
    with _input_errors():
        for entry in args.asset or []:
            name, equals, path = entry.partition("=")
            if not equals or not name or not path:
                raise ValueError(f"--asset {entry!r}: give PAINTING=PATH, e.g. "
                                 "Alfonso=./assets/alfonso/painting.usda")
            assets[name] = path
        path = build_camerino(args.out, assets=assets, keep_size=args.keep_size, notes=notes)
    for line in notes:
        print(line)
    print(path)
    return 0


def _cmd_scene_check(args) -> int:
    from scenes.compliance import check_compliance

    errors, warnings = check_compliance(args.scene)
    for line in warnings:
        print(f"warning: {line}")
    for line in errors:
        print(f"error: {line}")
    print(f"{args.scene}: {len(errors)} error(s), {len(warnings)} warning(s)")
    return EXIT_BAD_INPUT if errors else 0


def _cmd_abacus_list(args) -> int:
    import abacus
    from abacus.report import TABLE_HEADER, table_row

    rows = [TABLE_HEADER] + [table_row(abacus.get(name)) for name in abacus.names()]
    widths = [max(len(row[i]) for row in rows) for i in range(len(TABLE_HEADER))]
    for row in rows:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip())
    for base, entry in abacus.PARAMETRIC.items():
        low, high = entry["range"]
        print(f"{base}@VALUE: {entry['parameter']} {low:g}-{high:g} {entry['unit']}")
    return 0


def _get_source(name):
    import abacus

    try:
        return abacus.get(name)
    except (KeyError, ValueError) as error:
        raise SceneError(error.args[0]) from None


def _cmd_abacus_show(args) -> int:
    record = _get_source(args.name).to_json()
    if args.json:
        print(json.dumps(record, indent=2, sort_keys=True))
    else:
        for key, value in record.items():
            print(f"{key:>22}: {value}")
    return 0


def _cmd_abacus_plot(args) -> int:
    from abacus.report import plot_spds

    plot_spds([_get_source(name) for name in args.names], args.out)
    print(args.out)
    return 0


def _cmd_abacus_export(args) -> int:
    from abacus.report import spd_csv

    text = spd_csv(_get_source(args.name))
    if args.out:
        from lightsim.atomic import write_text_atomic

        write_text_atomic(args.out, text)
        print(args.out)
    else:
        sys.stdout.write(text)
    return 0


def _cmd_abacus_sun(args) -> int:
    from abacus.historical_time import resolve_instant, sunset_hhmm
    from abacus.moonlight import (illuminated_fraction, moon_illuminance_lx, moon_position,
                                  phase_angle_deg)
    from abacus.solar_position import sun_position

    try:
        instant = resolve_instant(args.date, args.time, args.latitude, args.longitude,
                                  args.calendar, args.italian_epoch)
    except ValueError as error:
        raise SceneError(f"{error}; see lightsim abacus sun --help") from None
    elevation, azimuth = sun_position(instant.julian_day_ut, args.latitude, args.longitude)
    moon_elevation, moon_azimuth, distance = moon_position(instant.julian_day_ut, args.latitude,
                                                           args.longitude)
    phase = phase_angle_deg(instant.julian_day_ut)
    moonlight = moon_illuminance_lx(phase, moon_elevation, distance)
    record = {"note": instant.note, "calendar": instant.calendar,
              "local_date": "%04d-%02d-%02d" % instant.local_date,
              "local_mean_time": sunset_hhmm(instant.local_hours),
              "gregorian_date": "%04d-%02d-%02d" % instant.gregorian_date,
              "julian_day_ut": round(instant.julian_day_ut, 6),
              "sun_elevation_deg": round(elevation, 3), "sun_azimuth_deg": round(azimuth, 3),
              "moon_elevation_deg": round(moon_elevation, 3),
              "moon_azimuth_deg": round(moon_azimuth, 3),
              "moon_illuminated_fraction": round(illuminated_fraction(phase), 3),
              "moonlight_normal_lx": round(moonlight, 5)}
    if args.json:
        print(json.dumps(record, indent=2))
    else:
        for key, value in record.items():
            print(f"{key:>18}: {value}")
    return 0


def _cmd_selftest(args) -> int:
    from lightsim.validate.selftest import format_table, run_selftest, to_json

    with _input_errors():
        rows = run_selftest(spp=args.spp, seed=args.seed, only=args.case,
                            progress=sys.stderr.isatty())
    print(to_json(rows) if args.json else format_table(rows))
    return 1 if any(row["status"] == "FAIL" for row in rows) else 0


def _cmd_validate(args) -> int:
    if args.target == "export-shader":
        from lightsim.validate.shader_export import shader_source

        with _input_errors():
            source = shader_source(args.lang)
        if args.out:
            from lightsim.atomic import write_text_atomic

            write_text_atomic(args.out, source)
            print(args.out)
        else:
            sys.stdout.write(source)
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
                            parse_variant_selections(args.variant), args.camera, settings,
                            force=args.force, progress=sys.stderr.isatty())
    for name, truth in report["ground_truths"].items():
        de = truth["delta_e2000"]
        print(f"{name:>6}: CIEDE2000 mean {de['mean']:.3f}, p95 {de['p95']:.3f}; HDR-FLIP mean "
              f"{truth['hdr_flip_mean']:.4f}; luminance ratio median "
              f"{truth['luminance_ratio']['median']:.3f}")
    print(f"{args.out}/report.json")
    return 0


def _cmd_tonemap(args) -> int:
    from lightsim.perception import tonemap_exr

    parameters = tonemap_exr(args.exr, args.out, args.model, args.adaptation, args.region,
                             args.display, args.acuity, denoise=not args.no_denoise)
    adaptation = parameters["adaptation"]
    print(f"{args.out}: {parameters['model']} vision, adaptation "
          f"{adaptation['photopic_cd_m2']:.4g} cd/m^2 ({adaptation['region']})"
          + (f", m = {parameters['m']:.3f}" if "m" in parameters else ""))
    return 0


def _cmd_chart(args) -> int:
    import json

    from pathlib import Path

    from lightsim.atomic import write_text_atomic
    from lightsim.perception.chart import chart_appearances, chart_table, plot_chart

    for name in args.sources or []:
        _get_source(name)
    appearances = chart_appearances(args.sources, model=args.model)
    rows = chart_table(appearances)
    plot_chart(args.out, appearances)
    write_text_atomic(Path(args.out).with_suffix(".json"), json.dumps(rows, indent=2) + "\n")
    print(f"{'source':>18} {'cd/m2':>6} {'model':>8} {'neutral C*':>10} {'hue':>5} "
          f"{'colour C*':>9} {'blue/red':>8}  flame L*a*b*")
    for row in rows:
        flame = " ".join(f"{v:5.1f}" for v in row["flame_lab"])
        print(f"{row['source']:>18} {row['level_cd_m2']:>6g} {row['model']:>8} "
              f"{row['neutral_chroma']:>10.1f} {row['neutral_hue_deg']:>5.0f} "
              f"{row['colour_chroma']:>9.1f} {row['purkinje_ratio']:>8.2f}  {flame}")
    print(args.out)
    return 0


def _cmd_compare(args) -> int:
    from lightsim.compare import compare_renders

    summary = compare_renders(args.renders, args.out, args.labels, args.model, args.force,
                              denoise=not args.no_denoise)
    for row in summary["hypotheses"]:
        difference = (f", CIEDE2000 vs {row['compared_with']} mean {row['de2000_mean']:.2f}"
                      if row["compared_with"] else "")
        print(f"{row['hypothesis']:>24}: {row['group']}, {row['model']} vision, mean "
              f"{row['luminance_mean_cd_m2']:.4g} cd/m^2{difference}")
    print(f"{args.out}/sheet.png\n{args.out}/index.html")
    return 0


def _cmd_capture_integrate(args) -> int:
    from capture_pipeline.integration.io import integrate_files

    with _input_errors():
        report = integrate_files(args.normals, args.out, args.mask, args.K, args.method,
                                 args.pixel_size, args.force, args.prior, args.prior_crossover)
    print(f"{args.out}/depth.exr: {report['method']}, {report['projection']}, "
          f"{report['pixels']} pixels in {report['seconds']:.2f} s")
    return 0


def _cmd_capture_asset(args) -> int:
    from capture_pipeline.asset.painting import write_painting_asset

    with _input_errors():
        report = write_painting_asset(args.maps, args.out, args.support, args.size_mm,
                                      args.ior, args.step, args.force, args.decimate,
                                      args.panel_mm, args.tiff, args.title)
    print(f"{args.out}/painting.usda\n{args.out}/painting.glb\n{report['vertices']} vertices, "
          f"{report['triangles']} triangles, ior {report['ior']}")
    return 0


def _cmd_capture_run(args) -> int:
    from capture_pipeline.session import run_session

    def said(name, status, seconds):
        print(f"{name:>12}: {status}" + (f" in {seconds:.1f} s" if status == "ran" else
                                         " (finished before, inputs unchanged)"), flush=True)

    try:
        with _input_errors():
            summary = run_session(args.session, args.out, args.force, sys.stderr.isatty(),
                                  on_stage=said)
    except KeyboardInterrupt:
        print(f"interrupted: finished stages are kept in {args.out}; run the same command "
              "again to resume", file=sys.stderr)
        return 130
    figures = summary["figures"]
    print(f"{summary['asset']}\n{summary['preview']}\n{figures['pixels']} pixels, relief "
          f"{figures['relief_mm']:.3g} mm, {figures['triangles']} triangles")
    return 0


def _cmd_capture_mosaic(args) -> int:
    from rich.progress import Progress

    from capture_pipeline.mosaic.run import mosaic_files

    with _input_errors(), Progress(disable=not sys.stderr.isatty(), transient=True) as bar:
        task = bar.add_task("mosaic", total=None)
        report = mosaic_files(args.tiles, args.out, args.force, memory=args.memory,
                              progress=lambda k, n, what: bar.update(
                                  task, completed=k, total=n, description=what))
    worst = max((s["delta_e2000"] for s in report["seams"]), default=float("nan"))
    for pair in report["pairs"]:
        if pair.get("weak"):
            print(f"warning: tiles {pair['tiles']} match by {pair['inliers']} inliers only: "
                  "weighed as such, check their overlap in seams.png")
    print(f"{args.out}: {len(report['tiles'])} tiles, {report['size_px'][0]} x "
          f"{report['size_px'][1]} px, registration RMS {report['registration_rms_px']:.3f} px, "
          f"worst seam CIEDE2000 {worst:.2f}" + ("" if report.get("out_of_core") else
                                                  f"\n{args.out}/seams.png") +
          f"\n{report['viewer']}")
    return 0


def _cmd_capture_align(args) -> int:
    from rich.progress import Progress

    from capture_pipeline.align.run import align_files

    with _input_errors(), Progress(disable=not sys.stderr.isatty(), transient=True) as bar:
        task = bar.add_task("point-to-plane ICP", total=None)
        report = align_files(args.painting, args.frame, args.out, args.reference_distance or (),
                             args.init, args.estimate_scale, args.frame_units, args.force,
                             progress=lambda k, rms: bar.update(
                                 task, description=f"ICP iteration {k}: RMS {rms:.4f} mm"))
    print(f"{args.out}: RMS {report['rms_mm']:.4f} mm over {100 * report['overlap_kept']:.0f} % "
          f"of the painting, scale {report['scale']:.5f} ({report['scale_source']}), turned "
          f"{report['rotation_deg']:.2f} deg, {report['iterations']} iterations")
    for warning in report["warnings"]:
        print(f"warning: {warning}")
    print(report.get("placed", f"{args.out}/painting_aligned.ply"))
    return 0


def _cmd_capture_view(args) -> int:
    from pathlib import Path

    from capture_pipeline.mosaic.deepzoom import VIEWER, serve

    folder = Path(args.folder)
    folder = folder / "deepzoom" if (folder / "deepzoom" / VIEWER).is_file() else folder
    if not (folder / VIEWER).is_file():
        raise SceneError(f"{args.folder}: no {VIEWER} (nor deepzoom/{VIEWER}); give a "
                         "`lightsim capture mosaic` output folder")
    try:
        server = serve(folder, args.port)
    except OSError as error:
        raise SceneError(f"--port {args.port}: {error.strerror}; choose another port") from None
    print(f"http://127.0.0.1:{server.server_address[1]}/{VIEWER}  (Ctrl-C stops)")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def _cmd_capture_synthesize(args) -> int:
    from pathlib import Path

    from rich.progress import Progress

    from capture_pipeline.synthetic import render_capture_session

    out = Path(args.out)
    if (out / "session.yaml").exists() and not args.force:
        raise SceneError(f"{out / 'session.yaml'} exists; pass --force to overwrite")
    height, width = args.size
    with _input_errors():
        if height < 8 or width < 8 or not args.pitch_mm > 0 or not 0 <= args.alpha < 1:
            raise ValueError("--size needs at least 8 x 8 px, --pitch-mm a positive pitch and "
                             "--alpha a roughness in [0, 1)")
        with Progress(disable=not sys.stderr.isatty(), transient=True) as bar:
            task = bar.add_task("rendering the rig's 32 frames", total=32)
            facts = render_capture_session(out, (height, width), args.pitch_mm, args.alpha,
                                           seed=args.seed, support=args.support,
                                           progress=lambda k: bar.advance(task))
    print(f"{facts['frames']} frames of {width} x {height} px ({facts['size_mm'][0]:g} x "
          f"{facts['size_mm'][1]:g} mm, relief {facts['relief_mm']:.3g} mm)\n"
          f"{facts['session']}\n{facts['truth']}/  (the maps it was rendered from)")
    return 0


def _cmd_capture_ps(args) -> int:
    from capture_pipeline.ps.io import run_photometric_stereo

    try:
        with _input_errors():
            report = run_photometric_stereo(args.dataset, args.out, args.method, args.force,
                                            args.flat, args.flat_mode, args.ior, args.memory,
                                            sys.stderr.isatty(), args.materials)
    except KeyboardInterrupt:
        print(f"interrupted: finished bands are kept in {args.out}/.tiles; run the same "
              "command again to resume", file=sys.stderr)
        return 130
    print(f"{args.out}: {report['method']} on {report['images']} images, {report['pixels']} "
          f"pixels, mean residual {report['mean_residual']:.4g}")
    return 0


def _cmd_capture_calibrate_lights(args) -> int:
    from pathlib import Path

    from capture_pipeline.ps.chrome_sphere import (calibrate_lights, read_psbox_circle,
                                                   read_sphere_images)
    from lightsim.atomic import write_text_atomic

    with _input_errors():
        images = read_sphere_images(args.images)
        if args.circle:
            circle = args.circle
        else:
            beside = Path(args.images[0]).with_name("circle_data.txt")
            if not beside.is_file():
                raise SceneError("give --circle CX CY R (pixels, origin top-left) or put "
                                 "PSBox's circle_data.txt beside the images", file=str(beside))
            circle = read_psbox_circle(beside, images[0].shape[0])
        lights = calibrate_lights(images, (circle[0], circle[1]), circle[2])
    text = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in lights) + "\n"
    write_text_atomic(args.out, text)
    print(f"{args.out}: {len(lights)} light directions (camera frame, one per line)")
    return 0


def _cmd_capture_colour_calibrate(args) -> int:
    from capture_pipeline.colour.calibrate import calibrate_chart
    from capture_pipeline.colour.chart import parse_corners

    with _input_errors():
        corners = parse_corners(args.chart_corners) if args.chart_corners else None
        report = calibrate_chart(args.image, args.out, args.report, corners, args.reference,
                                 args.dark, args.flat, args.transfer)
    chosen = report["delta_e2000"][report["chosen"]]
    print(f"{args.out}: {report['chosen']} ({report['linearisation']} linearisation), mean "
          f"CIEDE2000 {chosen['mean']:.3f}, leave-one-out {chosen['loo_mean']:.3f}; chart "
          f"{report['corners_from']}; report in {args.report}")
    return 0


def _cmd_capture_colour_apply(args) -> int:
    from capture_pipeline.colour.apply import apply_to_images

    try:
        result = apply_to_images(args.profile, args.images, args.out, args.space, args.format,
                                 sys.stderr.isatty(), args.resolution, args.dark, args.flat,
                                 args.transfer)
    except (ValueError, OSError) as error:
        raise SceneError(str(error), file=args.profile) from None
    for path in result["written"]:
        print(path)
    for line in result["warnings"]:
        print(f"warning: {line}", file=sys.stderr)
    for name, why in result["failed"].items():
        print(f"lightsim: error: {why}", file=sys.stderr)
    if result["failed"]:
        print(f"{len(result['failed'])} of {len(args.images)} images failed", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def build_parser() -> argparse.ArgumentParser:
    from lightsim.render import QUALITY_PRESETS

    parser = argparse.ArgumentParser(prog="lightsim", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log translation details")
    commands = parser.add_subparsers(dest="command", required=True)

    render = commands.add_parser("render", help="render a USD scene to EXR + PNG + JSON")
    render.add_argument("scene", help=".usd, .usda, .usdc or .usdz file")
    render.add_argument("--out", required=True, help="output folder")
    render.add_argument("--variant", action="append", metavar="SET=NAME",
                        help="variant selection, repeatable (e.g. lighting=night_candles)")
    render.add_argument("--camera", metavar="PRIM", help="camera prim path (default: the first)")
    render.add_argument("--spp", type=int, default=None,
                        help="samples per pixel (64; with --noise/--time-budget the cap)")
    render.add_argument("--noise", type=_fraction, metavar="FRACTION",
                        help="stop at this view noise (median relative standard error of "
                             "luminance), e.g. 2%%")
    render.add_argument("--time-budget", type=_seconds, metavar="DURATION",
                        help="stop before rendering longer than this, e.g. 60s or 5min")
    render.add_argument("--quality", choices=sorted(QUALITY_PRESETS),
                        help="preset: preview (8%% noise) or final (2%%)")
    render.add_argument("--resolution", type=_resolution, metavar="WxH",
                        help="image size (default: 640 wide, the aperture's aspect)")
    render.add_argument("--seed", type=int, default=0, help="random seed (0)")
    render.add_argument("--max-depth", type=int, default=-1,
                        help="longest path (-1: unbounded, ended by Russian roulette)")
    render.add_argument("--rr-depth", type=int, default=5,
                        help="depth from which Russian roulette may end paths (5)")
    render.add_argument("--rr-threshold", type=float, default=0.05,
                        help="throughput below which Russian roulette plays (0.05; 0.01 for "
                             "a closed bright room; 0 for Mitsuba's rule)")
    render.add_argument("--force", action="store_true", help="overwrite existing outputs")
    render.set_defaults(func=_cmd_render)

    selftest = commands.add_parser("selftest", help="render the closed-form cases, z-tested")
    selftest.add_argument("--spp", type=int, default=256, help="samples per pixel (256)")
    selftest.add_argument("--seed", type=int, default=1)
    selftest.add_argument("--case", action="append", help="run only cases starting with this")
    selftest.add_argument("--json", action="store_true")
    selftest.set_defaults(func=_cmd_selftest)

    validate = commands.add_parser(
        "validate", help="a real-time shader's image against the ground truth; or "
                         "'validate export-shader --lang glsl|hlsl'")
    validate.add_argument("target", help="SCENE (.usd*) or 'export-shader'")
    validate.add_argument("--candidate", help="image file (EXR/PNG/TIFF) or 'builtin'")
    validate.add_argument("--out", help="output folder (export-shader: a file)")
    validate.add_argument("--candidate-space", choices=["linear", "srgb"], default="linear")
    validate.add_argument("--exposure-match", action="store_true",
                          help="scale the candidate's luminance onto the ground truth's")
    validate.add_argument("--diffuse-model", choices=["reference", "coat"], default="reference",
                          help="built-in shader's diffuse term: equation (1) or a varnish coat")
    validate.add_argument("--variant", action="append", metavar="SET=NAME")
    validate.add_argument("--camera", metavar="PRIM")
    validate.add_argument("--spp", type=int, default=256)
    validate.add_argument("--resolution", type=_resolution, metavar="WxH")
    validate.add_argument("--seed", type=int, default=0)
    validate.add_argument("--lang", choices=["glsl", "hlsl"], default="glsl")
    validate.add_argument("--force", action="store_true")
    validate.set_defaults(func=_cmd_validate)

    tonemap = commands.add_parser("tonemap", help="what a visitor sees: perceptual display image")
    tonemap.add_argument("exr", help="a lightsim render (with its scotopic channel)")
    tonemap.add_argument("--out", required=True, help="PNG (a sidecar .json is written beside)")
    tonemap.add_argument("--model", default="auto",
                         choices=["auto", "photopic", "mesopic", "scotopic", "exposure"])
    tonemap.add_argument("--adaptation", type=float, metavar="CD_M2",
                         help="adapting luminance (default: log-average of the region)")
    tonemap.add_argument("--region", default="centre", choices=["centre", "view", "painting"],
                         help="where the adaptation is measured: the central half of the "
                              "view, the whole view, or the pixels that see a painting")
    tonemap.add_argument("--display", default="srgb", choices=["srgb", "p3"])
    tonemap.add_argument("--acuity", action="store_true",
                         help="blur to the acuity of the adapted eye (Ferwerda et al. 1996)")
    tonemap.add_argument("--no-denoise", action="store_true",
                         help="show the Monte Carlo estimate as it is (by default the image "
                              "shown is denoised with Open Image Denoise; the EXR never is)")
    tonemap.set_defaults(func=_cmd_tonemap)

    chart = commands.add_parser("chart", help="a ColorChecker under each flame, 100 to 0.03 "
                                              "cd/m^2, as a visitor sees it")
    chart.add_argument("--out", required=True, help="PNG (a sidecar .json is written beside)")
    chart.add_argument("--sources", nargs="+", metavar="ABACUS_NAME",
                       help="abacus entries (default: every flame, and D65)")
    chart.add_argument("--model", default="auto",
                       choices=["auto", "photopic", "mesopic", "scotopic", "exposure"])
    chart.set_defaults(func=_cmd_chart)

    compare = commands.add_parser("compare", help="sheets and an HTML page comparing renders")
    compare.add_argument("renders", nargs="+", help="lightsim EXRs (the first is the reference)")
    compare.add_argument("--out", required=True)
    compare.add_argument("--labels", nargs="+")
    compare.add_argument("--model", default="auto",
                         choices=["auto", "photopic", "mesopic", "scotopic", "exposure"])
    compare.add_argument("--force", action="store_true")
    compare.add_argument("--no-denoise", action="store_true",
                         help="show the visitor images as rendered (not denoised)")
    compare.set_defaults(func=_cmd_compare)

    capture = commands.add_parser("capture", help="capture pipeline stages").add_subparsers(
        dest="capture_command", required=True)
    integrate = capture.add_parser("integrate", help="normal map to depth")
    integrate.add_argument("normals", help="normal.exr or a 16-bit normal PNG")
    integrate.add_argument("--out", required=True)
    integrate.add_argument("--mask")
    integrate.add_argument("--K", help="3x3 intrinsics (text): perspective integration")
    integrate.add_argument("--method", default="dct", choices=["dct", "fft", "lsq", "bilateral"])
    integrate.add_argument("--pixel-size", type=float, metavar="MM",
                           help="pixel pitch on the painting (mm) for orthographic depth in "
                                "mm (default: the pitch the normal map declares; without "
                                "one, depth is in pixels)")
    integrate.add_argument("--prior", metavar="DEPTH|plane",
                           help="coarse depth (.exr/.npy, output units) or 'plane': its "
                                "low frequencies replace the normals'")
    integrate.add_argument("--prior-crossover", type=float, default=64.0, metavar="PX",
                           help="wavelength (pixels) where prior and normals weigh one half")
    integrate.add_argument("--force", action="store_true")
    integrate.set_defaults(func=_cmd_capture_integrate)
    run = capture.add_parser("run", help="a capture session (SESSION.yaml) to a painting "
                             "asset: photometric stereo, integration, asset, preview")
    run.add_argument("session", help="session file (capture_pipeline.session)")
    run.add_argument("--out", required=True)
    run.add_argument("--force", action="store_true", help="rerun every stage")
    run.set_defaults(func=_cmd_capture_run)
    mosaic = capture.add_parser("mosaic", help="tiles' maps (a TILES.yaml of folders and "
                                "nominal offsets) to mosaic maps, with a seam report")
    mosaic.add_argument("tiles", help="tiles file (capture_pipeline.mosaic.run)")
    mosaic.add_argument("--out", required=True)
    mosaic.add_argument("--memory", default="6GB", help="above it the mosaic is composed out "
                        "of core with libvips (default 6GB)")
    mosaic.add_argument("--force", action="store_true")
    mosaic.set_defaults(func=_cmd_capture_mosaic)
    align = capture.add_parser("align", help="place the painting (asset or mesh) in a "
                               "photogrammetry mesh of its frame by point-to-plane ICP")
    align.add_argument("painting", help="painting asset folder or mesh (mm)")
    align.add_argument("frame", help="frame mesh or point cloud (PLY, OBJ, GLB, STL)")
    align.add_argument("--out", required=True)
    align.add_argument("--reference-distance", nargs=5, type=float, action="append",
                       metavar=("X1", "Y1", "X2", "Y2", "MM"),
                       help="two points on the painting (its plane, mm) and their measured "
                       "distance: fixes the scale (repeatable)")
    align.add_argument("--init", help="JSON start: a 4 x 4 'matrix' or picked 'pairs'")
    align.add_argument("--estimate-scale", action="store_true",
                       help="let ICP fit a uniform scale (without reference distances)")
    align.add_argument("--frame-units", default="mm", choices=("mm", "cm", "m"))
    align.add_argument("--force", action="store_true")
    align.set_defaults(func=_cmd_capture_align)
    view = capture.add_parser("view", help="serve a mosaic's Deep Zoom viewer over http "
                              "(pan, zoom, relight)")
    view.add_argument("folder", help="a `capture mosaic` output (or its deepzoom/)")
    view.add_argument("--port", type=int, default=8000)
    view.set_defaults(func=_cmd_capture_view)
    synthesize = capture.add_parser("synthesize", help="render a capture session of a synthetic "
                                    "painted panel (frames, rig.json, session.yaml, truth/)")
    synthesize.add_argument("--out", required=True)
    synthesize.add_argument("--size", nargs=2, type=int, default=(72, 96),
                            metavar=("H", "W"), help="frame size in pixels (72 96)")
    synthesize.add_argument("--pitch-mm", type=float, default=0.5)
    synthesize.add_argument("--alpha", type=float, default=0.0,
                            help="varnish GGX roughness (0: matte paint, no varnish)")
    synthesize.add_argument("--support", default="wood", choices=["wood", "canvas"])
    synthesize.add_argument("--seed", type=int, default=0)
    synthesize.add_argument("--force", action="store_true")
    synthesize.set_defaults(func=_cmd_capture_synthesize)
    ps = capture.add_parser("ps", help="photometric stereo (DiLiGenT folder or rig manifest)")
    ps.add_argument("dataset", help="folder with filenames.txt, light_*.txt, images, mask.png; "
                                    "or a rig manifest .json (capture_pipeline.ps.manifest)")
    ps.add_argument("--out", required=True)
    ps.add_argument("--method", default="robust", choices=["ls", "robust", "near"],
                    help="near: nearby LEDs (needs a rig manifest .json as DATASET)")
    ps.add_argument("--flat", metavar="DIR",
                    help="flat-target frames, one per light (filenames.txt + images)")
    ps.add_argument("--flat-mode", default="radiometric", choices=["radiometric", "bias"],
                    help="divide by the flat frames, or remove their normal-bias field")
    ps.add_argument("--ior", type=float, default=1.55,
                    help="varnish refractive index for the GGX lobe fit of --method near "
                         "(1.55 oil on wood, 1.45 oil on canvas)")
    ps.add_argument("--materials", type=int, default=1,
                    help="--method near: fit one specular lobe per material (k-means on the "
                         "albedo)")
    ps.add_argument("--memory", default="6GB",
                    help="peak memory budget (6GB); larger captures are solved by bands of "
                         "rows and resume after an interruption")
    ps.add_argument("--force", action="store_true")
    ps.set_defaults(func=_cmd_capture_ps)
    calibrate = capture.add_parser("calibrate-lights", help="light directions from a chrome "
                                   "sphere's images")
    calibrate.add_argument("images", nargs="+")
    calibrate.add_argument("--out", required=True, help="lights.txt (one direction per line)")
    calibrate.add_argument("--circle", nargs=3, type=float, metavar=("CX", "CY", "R"),
                           help="sphere outline in pixels, origin top-left")
    calibrate.set_defaults(func=_cmd_capture_calibrate_lights)
    colour_cmd = capture.add_parser("colour", help="ColorChecker characterisation").add_subparsers(
        dest="colour_command", required=True)
    calibrate_colour = colour_cmd.add_parser("calibrate", help="chart capture to profile.json")
    calibrate_colour.add_argument("image", help="camera RAW (DNG, .fff, CR2, NEF...), TIFF or PNG")
    calibrate_colour.add_argument("--out", required=True, help="profile.json")
    calibrate_colour.add_argument("--report", required=True, help="report folder")
    calibrate_colour.add_argument("--chart-corners",
                                  help="x1,y1,...,x4,y4 (TL, TR, BR, BL, half-resolution pixels "
                                       "for RAW); detected when omitted")
    calibrate_colour.add_argument("--reference",
                                  help="the chart's measured values: CGATS or CSV "
                                       "(XYZ or Lab, D50)")
    apply_colour = colour_cmd.add_parser("apply", help="profile.json applied to captures")
    apply_colour.add_argument("profile")
    apply_colour.add_argument("images", nargs="+")
    apply_colour.add_argument("--out", required=True)
    apply_colour.add_argument("--space", default="prophoto", choices=["prophoto", "rec2020",
                                                                      "srgb"])
    apply_colour.add_argument("--format", default="exr", choices=["exr", "tiff"])
    apply_colour.add_argument("--resolution", default="full", choices=["full", "half"],
                              help="RAW: demosaicked (full) or 2x2-binned (half)")
    for command in (calibrate_colour, apply_colour):
        command.add_argument("--dark", help="dark frame (same camera, exposure, size)")
        command.add_argument("--flat", help="flat-field frame of a uniform target")
        command.add_argument("--transfer", choices=["linear", "srgb", "p3", "prophoto"],
                             help="TIFF/PNG transfer curve (default: from the file's profile)")
    calibrate_colour.set_defaults(func=_cmd_capture_colour_calibrate)
    apply_colour.set_defaults(func=_cmd_capture_colour_apply)
    asset = capture.add_parser("asset", help="maps to the painting asset (USD + glTF)")
    asset.add_argument("maps", help="folder with albedo, normal, roughness [, depth, mask]")
    asset.add_argument("--support", required=True, choices=["wood", "canvas"])
    asset.add_argument("--size-mm", required=True, nargs=2, type=float, metavar=("W", "H"))
    asset.add_argument("--out", required=True)
    asset.add_argument("--ior", type=float, help="override (default 1.55 wood, 1.45 canvas)")
    asset.add_argument("--step", type=int, default=1, help="a vertex every STEP pixels")
    asset.add_argument("--decimate", type=float, metavar="FRACTION",
                       help="keep this fraction of the triangles (quadric error metrics)")
    asset.add_argument("--panel-mm", type=float, metavar="THICKNESS",
                       help="close the painting into a solid panel this thick (back, sides)")
    asset.add_argument("--tiff", action="store_true",
                       help="also write tiled pyramidal TIFFs (automatic above 16384 px)")
    asset.add_argument("--title", help="the painting's title (lightsim:title on the asset)")
    asset.add_argument("--force", action="store_true")
    asset.set_defaults(func=_cmd_capture_asset)

    doctor = commands.add_parser("doctor", help="variant, LLVM library, versions, threads")
    doctor.add_argument("--json", action="store_true")
    doctor.set_defaults(func=_cmd_doctor)

    scene = commands.add_parser("scene", help="bundled scenes").add_subparsers(
        dest="scene_command", required=True)
    build = scene.add_parser("build", help="regenerate the camerino .usda")
    build.add_argument("--out", default=None,
                       help="target .usda (default: the bundled one; required with --asset)")
    build.add_argument("--asset", action="append", metavar="PAINTING=PATH",
                       help="reference a captured painting asset instead of a placeholder, "
                            "centred and scaled to the painting's documented size")
    build.add_argument("--keep-size", action="store_true",
                       help="hang assets at their measured size instead of fitting them")
    build.set_defaults(func=_cmd_scene_build)
    check = scene.add_parser("check", help="UsdUtils.ComplianceChecker on a scene")
    check.add_argument("scene")
    check.set_defaults(func=_cmd_scene_check)

    abacus_cmd = commands.add_parser("abacus", help="light-source catalogue").add_subparsers(
        dest="abacus_command", required=True)
    abacus_cmd.add_parser("list", help="the entries with their colorimetry").set_defaults(
        func=_cmd_abacus_list)
    show = abacus_cmd.add_parser("show", help="one entry, its colorimetry and provenance")
    show.add_argument("name")
    show.add_argument("--json", action="store_true")
    show.set_defaults(func=_cmd_abacus_show)
    plot = abacus_cmd.add_parser("plot", help="relative SPDs with V and V' overlaid")
    plot.add_argument("names", nargs="+")
    plot.add_argument("--out", required=True, help="PNG file")
    plot.set_defaults(func=_cmd_abacus_plot)
    export = abacus_cmd.add_parser("export", help="an entry's SPD as CSV")
    export.add_argument("name")
    export.add_argument("--csv", action="store_true", help="CSV (the only format)")
    export.add_argument("--out", help="file (default: standard output)")
    export.set_defaults(func=_cmd_abacus_export)
    sun = abacus_cmd.add_parser("sun", help="sun and moon for a historical date and hour")
    sun.add_argument("--date", required=True, help="YYYY-MM-DD")
    sun.add_argument("--time", required=True,
                     help="local mean time HH:MM, or an Italian hour: '2 italian', "
                          "'ore 2 di notte', 'second hour of the night'")
    sun.add_argument("--italian-epoch", default="ave-maria", choices=["ave-maria", "sunset"],
                     help="Italian hour 0: the evening Ave Maria (clocks and bells, half an "
                          "hour after sunset) or sunset (sundials)")
    sun.add_argument("--calendar", default="auto", choices=["auto", "julian", "gregorian"],
                     help="auto: Julian before 15 October 1582")
    sun.add_argument("--latitude", type=float, default=41.963, help="deg N (Tivoli)")
    sun.add_argument("--longitude", type=float, default=12.796, help="deg E (Tivoli)")
    sun.add_argument("--json", action="store_true")
    sun.set_defaults(func=_cmd_abacus_sun)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="lightsim: %(levelname)s: %(message)s")
    try:
        return args.func(args)
    except (SceneError, OutputExistsError) as error:
        print(f"lightsim: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:        # an --out that is a file, read-only, full, under /proc...
        where = f"{error.filename}: " if error.filename else ""
        print(f"lightsim: error: {where}{error.strerror or error}; choose another place to "
              "read or write", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
