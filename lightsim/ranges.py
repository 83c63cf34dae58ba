"""Range checks of numbers given by a user (a command-line option, a session file's key): one
wording of the allowed range everywhere. Each factory returns ``check(value) -> number`` that
raises ValueError saying what was given and what is allowed; ``fraction``, ``seconds`` and
``resolution`` read text (``2%``, ``5min``, ``640x480``) the same way."""

from __future__ import annotations

import math

__all__ = ["count", "number", "fraction", "seconds", "resolution"]


def count(minimum: int = 1, maximum: int | None = None):
    """A check of an integer at least ``minimum`` (and at most ``maximum``)."""
    def check(value) -> int:
        try:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError
            whole = int(value) if isinstance(value, (int, float)) else int(str(value))
        except (TypeError, ValueError):
            raise ValueError(f"{value!r} is not an integer") from None
        if whole < minimum or (maximum is not None and whole > maximum):
            top = "" if maximum is None else f" and at most {maximum}"
            raise ValueError(f"{whole} is out of range: give at least {minimum}{top}")
        return whole
    return check


def number(low: float | None = None, high: float | None = None, low_open: bool = False,
           high_open: bool = False):
    """A check of a finite number in [low, high] (``*_open``: that bound excluded)."""
    left = "(" if low_open or low is None else "["
    right = ")" if high_open or high is None else "]"
    interval = (f"{left}{'-inf' if low is None else f'{low:g}'}, "
                f"{'inf' if high is None else f'{high:g}'}{right}")

    def check(value) -> float:
        try:
            if isinstance(value, bool):
                raise ValueError
            real = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{value!r} is not a number") from None
        if (not math.isfinite(real)
                or (low is not None and (real < low or (low_open and real == low)))
                or (high is not None and (real > high or (high_open and real == high)))):
            raise ValueError(f"{value} is out of range: give a finite number in {interval}")
        return real
    return check


def fraction(text: str) -> float:
    """``2%`` or ``0.02``: a fraction in (0, 1)."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise ValueError(f"{text!r} must be a fraction such as 2% or 0.02") from None
    if not 0 < value < 1:
        raise ValueError(f"{text} is out of range: give a fraction between 0 and 1 (0 and "
                         "100%), exclusive")
    return value


def seconds(text: str) -> float:
    """``60``, ``60s``, ``5min``, ``1h``: a positive, finite duration in seconds."""
    units = {"s": 1.0, "min": 60.0, "m": 60.0, "h": 3600.0}
    body, factor = text, 1.0
    for suffix in sorted(units, key=len, reverse=True):
        if text.endswith(suffix):
            body, factor = text[:-len(suffix)], units[suffix]
            break
    try:
        value = float(body) * factor
    except ValueError:
        raise ValueError(f"{text!r} must be a duration such as 60s or 5min") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{text} is out of range: give a positive, finite duration")
    return value


def resolution(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT``, both from 1 to 16384 pixels."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"{text!r} must look like WIDTHxHEIGHT, e.g. 640x480") from None
    if not (1 <= width <= 16384 and 1 <= height <= 16384):
        raise ValueError(f"{text} is out of range: give 1 to 16384 pixels a side")
    return width, height
