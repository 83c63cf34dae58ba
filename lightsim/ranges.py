"""Range checks of numbers given by a user (a command-line option, a session file's key): one
wording of the allowed range everywhere. Each factory returns ``check(value) -> number`` that
raises ValueError saying what was given and what is allowed."""

from __future__ import annotations

import math

__all__ = ["count", "number"]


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
