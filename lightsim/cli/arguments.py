"""Argument types that check at the door: a value outside its range is refused by argparse
(exit 2, the option named, the allowed range given) before any work starts."""

from __future__ import annotations

import argparse
import contextlib

from lightsim import ranges
from lightsim.errors import SceneError

__all__ = ["count", "number", "fraction", "seconds", "resolution", "memory", "input_errors",
           "print_record", "source", "write_or_print"]


def _argparse_type(check):
    """A :mod:`lightsim.ranges` check as an argparse type (its message kept)."""
    def parse(text: str):
        try:
            return check(text)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
    return parse


def count(minimum: int = 1, maximum: int | None = None):
    """An integer type for argparse, at least ``minimum`` (and at most ``maximum``)."""
    return _argparse_type(ranges.count(minimum, maximum))


def number(low: float | None = None, high: float | None = None, low_open: bool = False,
           high_open: bool = False):
    """A finite float type for argparse in [low, high] (``*_open``: the bound excluded)."""
    return _argparse_type(ranges.number(low, high, low_open, high_open))


fraction = _argparse_type(ranges.fraction)
seconds = _argparse_type(ranges.seconds)
resolution = _argparse_type(ranges.resolution)


def memory(text: str) -> str:
    """A memory budget such as ``6GB`` or ``512MB`` (checked here, passed on as text)."""
    from capture_pipeline.ps.tiled import check_memory

    return _argparse_type(check_memory)(text)


@contextlib.contextmanager
def input_errors():
    """A library's bad-input errors (ValueError and its subclasses, an output that exists) as
    a SceneError: the message already names the file; ``main`` exits 2."""
    try:
        yield
    except (ValueError, FileExistsError) as error:
        raise SceneError(str(error)) from None


def source(name: str):
    """The abacus entry ``name``, or a SceneError listing the entries."""
    import abacus

    try:
        return abacus.get(name)
    except (KeyError, ValueError) as error:
        raise SceneError(error.args[0]) from None


def write_or_print(text: str, out, force: bool) -> None:
    """``text`` into the file ``out`` (an output set of one: refused if it exists without
    ``force``) and its name printed; to standard output when ``out`` is None."""
    import sys
    from pathlib import Path

    if not out:
        sys.stdout.write(text)
        return
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    with OutputSet.for_files([out], force) as stage:
        write_text_atomic(stage / Path(out).name, text)
    print(out)


def print_record(record: dict, as_json: bool, sort_keys: bool = False) -> None:
    """``record`` as indented JSON, or as ``key: value`` lines with the keys right-aligned."""
    import json

    if as_json:
        print(json.dumps(record, indent=2, sort_keys=sort_keys))
        return
    width = max((len(key) for key in record), default=0)
    for key, value in record.items():
        print(f"{key:>{width}}: {value}")
