"""Progress of a render that runs in passes: a bar that moves during a pass on a terminal, a
plain line every few seconds elsewhere (a log file, CI).

A pass is one blocking Mitsuba call, so the bar advances inside it by the time the previous
pass took (never past 95 % of the pass until it really ends).
"""

from __future__ import annotations

import sys
import threading
import time

__all__ = ["PassProgress"]

PLAIN_INTERVAL_S = 5.0
"""Seconds between plain progress lines when the output is not a terminal."""


class PassProgress:
    """Context manager: ``start_pass(count)``, ``end_pass(done, noise)``.

    Parameters
    ----------
    total_spp : int
        Samples per pixel at most (the bar's length).
    done : int
        Samples already taken (a resumed render).
    enabled : bool
    stream : file, optional
        Where plain lines go (standard error by default).
    what, unit : str
        What is being done and what is counted (``rendering``, ``spp``; the viewer's bake:
        ``baking``, ``vertices``).
    """

    def __init__(self, total_spp: int, done: int = 0, enabled: bool = True, stream=None,
                 what: str = "rendering", unit: str = "spp"):
        self.what, self.unit = what, unit
        self.total, self.done, self.enabled = int(total_spp), int(done), enabled
        self.stream = stream or sys.stderr
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.noise = None
        self._pass_start = self._expected = None
        self._count = 0
        self._last_line = 0.0
        self._t0 = time.perf_counter()
        self._stop = threading.Event()
        self._bar = self._task = self._thread = None

    def __enter__(self):
        if not self.enabled:
            return self
        if self.tty:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._bar = Progress(TextColumn(self.what), BarColumn(), MofNCompleteColumn(),
                                 TextColumn(self.unit + " {task.fields[noise]}"), TimeElapsedColumn(),
                                 TimeRemainingColumn(), console=Console(file=self.stream),
                                 transient=False)
            self._bar.__enter__()
            self._task = self._bar.add_task("render", total=self.total, completed=self.done,
                                            noise="")
        self._thread = threading.Thread(target=self._tick, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done)
            self._bar.__exit__(*exc)
        elif self.enabled:
            self._line(final=True)
        return False

    def start_pass(self, count: int):
        self._count, self._pass_start = int(count), time.perf_counter()

    def end_pass(self, done: int, noise: float | None = None):
        if self._pass_start is not None:
            self._expected = (time.perf_counter() - self._pass_start) / max(self._count, 1)
        self.done, self.noise, self._pass_start = int(done), noise, None
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, noise=self._noise_text())

    def _noise_text(self) -> str:
        return "" if self.noise is None else f"noise {100 * self.noise:.1f}%"

    def _estimate(self) -> float:
        """spp done, counting the running pass's share by the time per sample so far."""
        start, expected = self._pass_start, self._expected
        if start is None or expected is None:
            return float(self.done)
        share = min((time.perf_counter() - start) / expected, 0.95 * self._count)
        return self.done + share

    def _line(self, final: bool = False):
        elapsed = time.perf_counter() - self._t0
        text = (f"{self.what}: {self._estimate():.0f}/{self.total} {self.unit}, "
                f"{elapsed:.0f} s"
                + (f", {self._noise_text()}" if self.noise is not None else "")
                + (" (done)" if final else ""))
        print(text, file=self.stream, flush=True)

    def _tick(self):
        while not self._stop.wait(0.2):
            if self._bar is not None:
                self._bar.update(self._task, completed=self._estimate())
            elif time.perf_counter() - self._last_line >= PLAIN_INTERVAL_S:
                self._last_line = time.perf_counter()
                self._line()
