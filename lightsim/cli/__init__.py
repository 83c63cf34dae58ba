"""``lightsim``: the umbrella command. Each subcommand parses, calls one library function, prints.

Exit codes: 0 success, 1 a bug (an unexpected error: rerun with ``--debug`` for its traceback),
2 invalid input (scene, parameters, files, outputs that exist or cannot be written), 130
interrupted. One module per command group; this one maps errors to exit codes, in one place.
"""

from __future__ import annotations

import argparse
import logging
import sys

from lightsim.errors import EXIT_BAD_INPUT, InputError, OutputExistsError

__all__ = ["main", "build_parser"]

GROUPS = ("render", "perception", "study", "capture", "scene", "abacus")
"""The command-group modules, in the order ``lightsim --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    import importlib

    from lightsim import __version__

    parser = argparse.ArgumentParser(prog="lightsim", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log translation details")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an unexpected error (a bug: please report)")
    parser.add_argument("--version", action="version", version=f"lightsim {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        importlib.import_module(f"lightsim.cli.{group}").add_commands(commands)
    return parser


def _os_error_text(error: OSError) -> str:
    from lightsim.output import final_name

    where = f"{final_name(error.filename)}: " if error.filename else ""
    return (f"{where}{error.strerror or error}; check the path, its permissions and the free "
            "space, or choose another place")


def _refuse_swallowed_values(parser: argparse.ArgumentParser, args) -> None:
    """argparse takes ``--spp=--`` as an empty list without calling the option's type: refuse
    it as the type would have (exit 2, the option named)."""
    stack = [parser]
    while stack:
        current = stack.pop()
        for action in current._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
            elif (type(action) is argparse._StoreAction and action.nargs is None
                  and isinstance(getattr(args, action.dest, None), list)):
                parser.error(f"argument {'/'.join(action.option_strings)}: expected a value")


def _interrupted(error: BaseException) -> bool:
    """Whether ``error`` wraps a KeyboardInterrupt (Dr.Jit re-raises one from inside a render
    as a RuntimeError caused by it)."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _refuse_swallowed_values(parser, args)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="lightsim: %(levelname)s: %(message)s")
    try:
        return args.func(args)
    except (InputError, OutputExistsError) as error:
        print(f"lightsim: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:         # `lightsim abacus list | head`: the reader has gone
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as error:        # an --out that is a file, read-only, full, under /proc...
        if args.debug:
            raise
        print(f"lightsim: error: {_os_error_text(error)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as error:      # a bug: one line, the traceback on request
        if _interrupted(error):     # Ctrl-C inside a Dr.Jit kernel comes wrapped
            return _interrupt_exit()
        if args.debug:
            raise
        print(f"lightsim: internal error: {type(error).__name__}: {error}\n"
              "this is a bug in lightsim; rerun with --debug for the traceback and report it",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return _interrupt_exit()


def _interrupt_exit() -> int:
    print("lightsim: interrupted; finished work is kept, run the same command again to resume",
          file=sys.stderr)
    return 130
