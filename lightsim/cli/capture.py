"""``lightsim capture ...``: the capture pipeline's stages, one subcommand each."""

from __future__ import annotations

import sys

from lightsim.cli.arguments import count, input_errors, memory, number
from lightsim.errors import EXIT_BAD_INPUT, SceneError

__all__ = ["add_commands"]


def _integrate(args) -> int:
    from capture_pipeline.integration.io import integrate_files

    with input_errors():
        report = integrate_files(args.normals, args.out, mask_path=args.mask, K_path=args.K,
                                 method=args.method, pixel_size=args.pixel_size,
                                 force=args.force, prior=args.prior,
                                 crossover_px=args.prior_crossover)
    print(f"{args.out}/depth.exr: {report['method']}, {report['projection']}, "
          f"{report['pixels']} pixels in {report['seconds']:.2f} s")
    return 0


def _asset(args) -> int:
    from capture_pipeline.asset.painting import write_painting_asset

    with input_errors():
        report = write_painting_asset(args.maps, args.out, support=args.support,
                                      size_mm=args.size_mm, ior=args.ior, step=args.step,
                                      force=args.force, decimate=args.decimate,
                                      panel_mm=args.panel_mm, tiff=args.tiff, title=args.title)
    print(f"{args.out}/painting.usda\n{args.out}/painting.glb\n{report['vertices']} vertices, "
          f"{report['triangles']} triangles, ior {report['ior']}")
    return 0


def _run(args) -> int:
    from capture_pipeline.session import run_session

    def said(name, status, seconds):
        print(f"{name:>12}: {status}" + (f" in {seconds:.1f} s" if status == "ran" else
                                         " (finished before, inputs unchanged)"), flush=True)

    try:
        with input_errors():
            summary = run_session(args.session, args.out, force=args.force,
                                  progress=sys.stderr.isatty(), on_stage=said)
    except KeyboardInterrupt:
        print(f"interrupted: finished stages are kept in {args.out}; run the same command "
              "again to resume", file=sys.stderr)
        return 130
    figures = summary["figures"]
    print(f"{summary['asset']}\n{summary['preview']}\n{figures['pixels']} pixels, relief "
          f"{figures['relief_mm']:.3g} mm, {figures['triangles']} triangles")
    return 0


def _mosaic(args) -> int:
    from rich.progress import Progress

    from capture_pipeline.mosaic.run import mosaic_files

    with input_errors(), Progress(disable=not sys.stderr.isatty(), transient=True) as bar:
        task = bar.add_task("mosaic", total=None)
        report = mosaic_files(args.tiles, args.out, force=args.force, memory=args.memory,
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


def _align(args) -> int:
    from rich.progress import Progress

    from capture_pipeline.align.run import align_files

    with input_errors(), Progress(disable=not sys.stderr.isatty(), transient=True) as bar:
        task = bar.add_task("point-to-plane ICP", total=None)
        report = align_files(args.painting, args.frame, args.out,
                             references=args.reference_distance or (), init=args.init,
                             estimate_scale=args.estimate_scale, frame_units=args.frame_units,
                             force=args.force,
                             progress=lambda k, rms: bar.update(
                                 task, description=f"ICP iteration {k}: RMS {rms:.4f} mm"))
    print(f"{args.out}: RMS {report['rms_mm']:.4f} mm over {100 * report['overlap_kept']:.0f} % "
          f"of the painting, scale {report['scale']:.5f} ({report['scale_source']}), turned "
          f"{report['rotation_deg']:.2f} deg, {report['iterations']} iterations")
    for warning in report["warnings"]:
        print(f"warning: {warning}")
    print(report.get("placed", f"{args.out}/painting_aligned.ply"))
    return 0


def _view(args) -> int:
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


def _synthesize(args) -> int:
    from rich.progress import Progress

    from capture_pipeline.synthetic import render_capture_session

    height, width = args.size
    with input_errors(), Progress(disable=not sys.stderr.isatty(), transient=True) as bar:
        task = bar.add_task("rendering the rig's 32 frames", total=32)
        facts = render_capture_session(args.out, (height, width), args.pitch_mm, args.alpha,
                                       seed=args.seed, support=args.support,
                                       progress=lambda k: bar.advance(task), force=args.force)
    print(f"{facts['frames']} frames of {width} x {height} px ({facts['size_mm'][0]:g} x "
          f"{facts['size_mm'][1]:g} mm, relief {facts['relief_mm']:.3g} mm)\n"
          f"{facts['session']}\n{facts['truth']}/  (the maps it was rendered from)")
    return 0


def _ps(args) -> int:
    from capture_pipeline.ps.io import run_photometric_stereo

    try:
        with input_errors():
            report = run_photometric_stereo(args.dataset, args.out, method=args.method,
                                            force=args.force, flat=args.flat,
                                            flat_mode=args.flat_mode, ior=args.ior,
                                            memory=args.memory, progress=sys.stderr.isatty(),
                                            materials=args.materials)
    except KeyboardInterrupt:
        print(f"interrupted: finished bands are kept in {args.out}/.tiles; run the same "
              "command again to resume", file=sys.stderr)
        return 130
    print(f"{args.out}: {report['method']} on {report['images']} images, {report['pixels']} "
          f"pixels, mean residual {report['mean_residual']:.4g}")
    return 0


def _calibrate_lights(args) -> int:
    from pathlib import Path

    from capture_pipeline.ps.chrome_sphere import (calibrate_lights, read_psbox_circle,
                                                   read_sphere_images)
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    output = OutputSet.for_files([args.out], args.force)   # refused before any work
    with input_errors():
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
    with output as stage:
        write_text_atomic(stage / Path(args.out).name, text)
    print(f"{args.out}: {len(lights)} light directions (camera frame, one per line)")
    return 0


def _colour_calibrate(args) -> int:
    from capture_pipeline.colour.calibrate import calibrate_chart
    from capture_pipeline.colour.chart import parse_corners

    with input_errors():
        corners = parse_corners(args.chart_corners) if args.chart_corners else None
        report = calibrate_chart(args.image, args.out, args.report, corners=corners,
                                 reference=args.reference, dark=args.dark, flat=args.flat,
                                 transfer=args.transfer, force=args.force)
    chosen = report["delta_e2000"][report["chosen"]]
    print(f"{args.out}: {report['chosen']} ({report['linearisation']} linearisation), mean "
          f"CIEDE2000 {chosen['mean']:.3f}, leave-one-out {chosen['loo_mean']:.3f}; chart "
          f"{report['corners_from']}; report in {args.report}")
    return 0


def _colour_apply(args) -> int:
    from capture_pipeline.colour.apply import apply_to_images

    with input_errors():
        result = apply_to_images(args.profile, args.images, args.out, space=args.space,
                                 fmt=args.format, progress=sys.stderr.isatty(),
                                 resolution=args.resolution, dark=args.dark, flat=args.flat,
                                 transfer=args.transfer, force=args.force)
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


def add_commands(commands) -> None:
    from capture_pipeline.asset.painting import IOR_BY_SUPPORT
    from capture_pipeline.colour.apply import FORMATS, SPACES
    from capture_pipeline.colour.images import TRANSFERS
    from capture_pipeline.ps.io import FLAT_FIELD_MODES, SOLVERS

    capture = commands.add_parser("capture", help="capture pipeline stages").add_subparsers(
        dest="capture_command", required=True)
    integrate = capture.add_parser("integrate", help="normal map to depth")
    integrate.add_argument("normals", help="normal.exr or a 16-bit normal PNG")
    integrate.add_argument("--out", required=True)
    integrate.add_argument("--mask")
    integrate.add_argument("--K", help="3x3 intrinsics (text): perspective integration")
    integrate.add_argument("--method", default="dct", choices=["dct", "fft", "lsq", "bilateral"])
    integrate.add_argument("--pixel-size", type=number(0, low_open=True), metavar="MM",
                           help="pixel pitch on the painting (mm) for orthographic depth in "
                                "mm (default: the pitch the normal map declares; without "
                                "one, depth is in pixels)")
    integrate.add_argument("--prior", metavar="DEPTH|plane",
                           help="coarse depth (.exr/.npy, output units) or 'plane': its "
                                "low frequencies replace the normals'")
    integrate.add_argument("--prior-crossover", type=number(2, low_open=True), default=64.0,
                           metavar="PX",
                           help="wavelength (pixels) where prior and normals weigh one half")
    integrate.add_argument("--force", action="store_true")
    integrate.set_defaults(func=_integrate)
    run = capture.add_parser("run", help="a capture session (SESSION.yaml) to a painting "
                             "asset: photometric stereo, integration, asset, preview")
    run.add_argument("session", help="session file (capture_pipeline.session)")
    run.add_argument("--out", required=True)
    run.add_argument("--force", action="store_true", help="rerun every stage")
    run.set_defaults(func=_run)
    mosaic = capture.add_parser("mosaic", help="tiles' maps (a TILES.yaml of folders and "
                                "nominal offsets) to mosaic maps, with a seam report")
    mosaic.add_argument("tiles", help="tiles file (capture_pipeline.mosaic.run)")
    mosaic.add_argument("--out", required=True)
    mosaic.add_argument("--memory", type=memory, default="6GB",
                        help="above it the mosaic is composed out "
                        "of core with libvips (default 6GB)")
    mosaic.add_argument("--force", action="store_true")
    mosaic.set_defaults(func=_mosaic)
    align = capture.add_parser("align", help="place the painting (asset or mesh) in a "
                               "photogrammetry mesh of its frame by point-to-plane ICP")
    align.add_argument("painting", help="painting asset folder or mesh (mm)")
    align.add_argument("frame", help="frame mesh or point cloud (PLY, OBJ, GLB, STL)")
    align.add_argument("--out", required=True)
    align.add_argument("--reference-distance", nargs=5, type=number(), action="append",
                       metavar=("X1", "Y1", "X2", "Y2", "MM"),
                       help="two points on the painting (its plane, mm) and their measured "
                       "distance: fixes the scale (repeatable)")
    align.add_argument("--init", help="JSON start: a 4 x 4 'matrix' or picked 'pairs'")
    align.add_argument("--estimate-scale", action="store_true",
                       help="let ICP fit a uniform scale (without reference distances)")
    align.add_argument("--frame-units", default="mm", choices=("mm", "cm", "m"))
    align.add_argument("--force", action="store_true")
    align.set_defaults(func=_align)
    view = capture.add_parser("view", help="serve a mosaic's Deep Zoom viewer over http "
                              "(pan, zoom, relight)")
    view.add_argument("folder", help="a `capture mosaic` output (or its deepzoom/)")
    view.add_argument("--port", type=count(0, 65535), default=8000)
    view.set_defaults(func=_view)
    synthesize = capture.add_parser("synthesize", help="render a capture session of a synthetic "
                                    "painted panel (frames, rig.json, session.yaml, truth/)")
    synthesize.add_argument("--out", required=True)
    synthesize.add_argument("--size", nargs=2, type=count(8, 8192), default=(72, 96),
                            metavar=("H", "W"), help="frame size in pixels (72 96)")
    synthesize.add_argument("--pitch-mm", type=number(0, low_open=True), default=0.5)
    synthesize.add_argument("--alpha", type=number(0, 1, high_open=True), default=0.0,
                            help="varnish GGX roughness (0: matte paint, no varnish)")
    synthesize.add_argument("--support", default="wood", choices=sorted(IOR_BY_SUPPORT))
    synthesize.add_argument("--seed", type=count(0), default=0)
    synthesize.add_argument("--force", action="store_true")
    synthesize.set_defaults(func=_synthesize)
    ps = capture.add_parser("ps", help="photometric stereo (DiLiGenT folder or rig manifest)")
    ps.add_argument("dataset", help="folder with filenames.txt, light_*.txt, images, mask.png; "
                                    "or a rig manifest .json (capture_pipeline.ps.manifest)")
    ps.add_argument("--out", required=True)
    ps.add_argument("--method", default="robust", choices=sorted(SOLVERS),
                    help="near: nearby LEDs (needs a rig manifest .json as DATASET)")
    ps.add_argument("--flat", metavar="DIR",
                    help="flat-target frames, one per light (filenames.txt + images)")
    ps.add_argument("--flat-mode", default="radiometric", choices=FLAT_FIELD_MODES,
                    help="divide by the flat frames, or remove their normal-bias field")
    ps.add_argument("--ior", type=number(1, 3, low_open=True), default=1.55,
                    help="varnish refractive index for the GGX lobe fit of --method near "
                         "and the coat's transmission in the albedo's metadata (1.55 oil on "
                         "wood, 1.45 oil on canvas)")
    ps.add_argument("--materials", type=count(1, 16), default=1,
                    help="--method near: fit one specular lobe per material (k-means on the "
                         "albedo)")
    ps.add_argument("--memory", type=memory, default="6GB",
                    help="peak memory budget (6GB); larger captures are solved by bands of "
                         "rows and resume after an interruption")
    ps.add_argument("--force", action="store_true")
    ps.set_defaults(func=_ps)
    calibrate = capture.add_parser("calibrate-lights", help="light directions from a chrome "
                                   "sphere's images")
    calibrate.add_argument("images", nargs="+")
    calibrate.add_argument("--out", required=True, help="lights.txt (one direction per line)")
    calibrate.add_argument("--circle", nargs=3, type=number(0, low_open=True),
                           metavar=("CX", "CY", "R"),
                           help="sphere outline in pixels, origin top-left")
    calibrate.add_argument("--force", action="store_true", help="replace an existing file")
    calibrate.set_defaults(func=_calibrate_lights)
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
    apply_colour.add_argument("--space", default="prophoto", choices=list(SPACES))
    apply_colour.add_argument("--format", default="exr", choices=FORMATS)
    apply_colour.add_argument("--resolution", default="full", choices=["full", "half"],
                              help="RAW: demosaicked (full) or 2x2-binned (half)")
    for command in (calibrate_colour, apply_colour):
        command.add_argument("--force", action="store_true", help="replace existing outputs")
        command.add_argument("--dark", help="dark frame (same camera, exposure, size)")
        command.add_argument("--flat", help="flat-field frame of a uniform target")
        command.add_argument("--transfer", choices=sorted(TRANSFERS),
                             help="TIFF/PNG transfer curve (default: from the file's profile)")
    calibrate_colour.set_defaults(func=_colour_calibrate)
    apply_colour.set_defaults(func=_colour_apply)
    asset = capture.add_parser("asset", help="maps to the painting asset (USD + glTF)")
    asset.add_argument("maps", help="folder with albedo, normal, roughness [, depth, mask]")
    asset.add_argument("--support", required=True, choices=sorted(IOR_BY_SUPPORT))
    asset.add_argument("--size-mm", required=True, nargs=2, type=number(0, low_open=True),
                       metavar=("W", "H"))
    asset.add_argument("--out", required=True)
    asset.add_argument("--ior", type=number(1, 3),
                       help="the varnish's index; 1 for a matte painting (default: the one "
                            "the albedo was measured with, else 1.55 wood, 1.45 canvas)")
    asset.add_argument("--step", type=count(1), default=1, help="a vertex every STEP pixels")
    asset.add_argument("--decimate", type=number(0, 1, low_open=True), metavar="FRACTION",
                       help="keep this fraction of the triangles (quadric error metrics)")
    asset.add_argument("--panel-mm", type=number(0, low_open=True), metavar="THICKNESS",
                       help="close the painting into a solid panel this thick (back, sides)")
    asset.add_argument("--tiff", action="store_true",
                       help="also write tiled pyramidal TIFFs (automatic above 16384 px)")
    asset.add_argument("--title", help="the painting's title (lightsim:title on the asset)")
    asset.add_argument("--force", action="store_true")
    asset.set_defaults(func=_asset)

