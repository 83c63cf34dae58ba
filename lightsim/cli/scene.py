"""``lightsim scene build`` and ``scene check``: the bundled camerino."""

from __future__ import annotations


from lightsim.cli.arguments import input_errors
from lightsim.errors import EXIT_BAD_INPUT

__all__ = ["add_commands"]


def _scene_build(args) -> int:
    from scenes.camerino import build_camerino

    assets, notes = {}, []
    with input_errors():
        for entry in args.asset or []:
            name, equals, path = entry.partition("=")
            if not equals or not name or not path:
                raise ValueError(f"--asset {entry!r}: give PAINTING=PATH, e.g. "
                                 "Alfonso=./assets/alfonso/painting.usda")
            assets[name] = path
        path = build_camerino(args.out, assets=assets, keep_size=args.keep_size, notes=notes,
                              force=args.force)
    for line in notes:
        print(line)
    print(path)
    return 0


def _scene_check(args) -> int:
    from scenes.compliance import check_compliance

    with input_errors():
        errors, warnings = check_compliance(args.scene)
    for line in warnings:
        print(f"warning: {line}")
    for line in errors:
        print(f"error: {line}")
    print(f"{args.scene}: {len(errors)} error(s), {len(warnings)} warning(s)")
    return EXIT_BAD_INPUT if errors else 0



def _scene_describe(args) -> int:
    from lightsim.usd.evidence import describe_markdown
    from lightsim.usd.stage import open_stage, parse_variant_selections

    with input_errors():
        info = open_stage(args.scene, parse_variant_selections(args.variant))
    print(describe_markdown(info.stage), end="")
    return 0


def add_commands(commands) -> None:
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
    build.add_argument("--force", action="store_true",
                       help="replace an existing .usda (the bundled scene included)")
    build.set_defaults(func=_scene_build)
    check = scene.add_parser("check", help="USD validation (UsdValidation) and evidence "
                             "levels of a scene")
    check.add_argument("scene")
    check.set_defaults(func=_scene_check)
    describe = scene.add_parser("describe", help="the scene's paintings and the evidence of "
                                "its elements, as Markdown tables")
    describe.add_argument("scene")
    describe.add_argument("--variant", action="append", metavar="SET=NAME",
                          help="variant selection, repeatable (e.g. lighting=night_candles)")
    describe.set_defaults(func=_scene_describe)

