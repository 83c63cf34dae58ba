"""``lightsim tonemap``, ``chart`` and ``compare``: what a visitor sees, and comparisons."""

from __future__ import annotations

import json

from lightsim.cli.arguments import number, source

__all__ = ["add_commands"]


def _tonemap(args) -> int:
    from lightsim.perception import tonemap_exr

    parameters = tonemap_exr(args.exr, args.out, model=args.model,
                             adaptation_cd_m2=args.adaptation, region=args.region,
                             display=args.display, acuity=args.acuity,
                             denoise=not args.no_denoise, force=args.force)
    adaptation = parameters["adaptation"]
    print(f"{args.out}: {parameters['model']} vision, adaptation "
          f"{adaptation['photopic_cd_m2']:.4g} cd/m^2 ({adaptation['region']})"
          + (f", m = {parameters['m']:.3f}" if "m" in parameters else ""))
    return 0


def _chart(args) -> int:
    from pathlib import Path

    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet
    from lightsim.perception.chart import chart_appearances, chart_table, plot_chart

    for name in args.sources or []:
        source(name)
    png = Path(args.out)
    output = OutputSet.for_files([png, png.with_suffix(".json")], args.force)
    appearances = chart_appearances(args.sources, model=args.model)
    rows = chart_table(appearances)
    with output as stage:
        plot_chart(stage / png.name, appearances)
        write_text_atomic(stage / png.with_suffix(".json").name,
                          json.dumps(rows, indent=2) + "\n")
    print(f"{'source':>18} {'cd/m2':>6} {'model':>8} {'neutral C*':>10} {'hue':>5} "
          f"{'colour C*':>9} {'blue/red':>8}  flame L*a*b*")
    for row in rows:
        flame = " ".join(f"{v:5.1f}" for v in row["flame_lab"])
        print(f"{row['source']:>18} {row['level_cd_m2']:>6g} {row['model']:>8} "
              f"{row['neutral_chroma']:>10.1f} {row['neutral_hue_deg']:>5.0f} "
              f"{row['colour_chroma']:>9.1f} {row['purkinje_ratio']:>8.2f}  {flame}")
    print(args.out)
    return 0


def _compare(args) -> int:
    from lightsim.compare import compare_renders

    summary = compare_renders(args.renders, args.out, labels=args.labels, model=args.model,
                              force=args.force, denoise=not args.no_denoise)
    for row in summary["hypotheses"]:
        difference = (f", CIEDE2000 vs {row['compared_with']} mean {row['de2000_mean']:.2f}"
                      if row["compared_with"] else "")
        print(f"{row['hypothesis']:>24}: {row['group']}, {row['model']} vision, mean "
              f"{row['luminance_mean_cd_m2']:.4g} cd/m^2{difference}")
    print(f"{args.out}/sheet.png\n{args.out}/index.html")
    return 0



def add_commands(commands) -> None:
    from lightsim.perception.display import DISPLAYS
    from lightsim.perception.models import ADAPTATION_REGIONS, MODELS

    tonemap = commands.add_parser("tonemap", help="what a visitor sees: perceptual display image")
    tonemap.add_argument("exr", help="a lightsim render (with its scotopic channel)")
    tonemap.add_argument("--out", required=True, help="PNG (a sidecar .json is written beside)")
    tonemap.add_argument("--model", default="auto",
                         choices=["auto", *MODELS])
    tonemap.add_argument("--adaptation", type=number(0, low_open=True), metavar="CD_M2",
                         help="adapting luminance (default: log-average of the region)")
    tonemap.add_argument("--region", default="centre", choices=ADAPTATION_REGIONS,
                         help="where the adaptation is measured: the central half of the "
                              "view, the whole view, or the pixels that see a painting")
    tonemap.add_argument("--display", default="srgb", choices=list(DISPLAYS))
    tonemap.add_argument("--acuity", action="store_true",
                         help="blur to the acuity of the adapted eye (Ferwerda et al. 1996)")
    tonemap.add_argument("--no-denoise", action="store_true",
                         help="show the Monte Carlo estimate as it is (by default the image "
                              "shown is denoised with Open Image Denoise; the EXR never is)")
    tonemap.add_argument("--force", action="store_true", help="replace an existing PNG and JSON")
    tonemap.set_defaults(func=_tonemap)

    chart = commands.add_parser("chart", help="a ColorChecker under each flame, 100 to 0.03 "
                                              "cd/m^2, as a visitor sees it")
    chart.add_argument("--out", required=True, help="PNG (a sidecar .json is written beside)")
    chart.add_argument("--sources", nargs="+", metavar="ABACUS_NAME",
                       help="abacus entries (default: every flame, and D65)")
    chart.add_argument("--model", default="auto",
                       choices=["auto", *MODELS])
    chart.add_argument("--force", action="store_true", help="replace an existing PNG and JSON")
    chart.set_defaults(func=_chart)

    compare = commands.add_parser("compare", help="sheets and an HTML page comparing renders")
    compare.add_argument("renders", nargs="+", help="lightsim EXRs (the first is the reference)")
    compare.add_argument("--out", required=True)
    compare.add_argument("--labels", nargs="+")
    compare.add_argument("--model", default="auto",
                         choices=["auto", *MODELS])
    compare.add_argument("--force", action="store_true")
    compare.add_argument("--no-denoise", action="store_true",
                         help="show the visitor images as rendered (not denoised)")
    compare.set_defaults(func=_compare)

