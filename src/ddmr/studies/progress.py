"""Progress of a long study, reported through a callback and drawn on a terminal.

A study (compare, reproduce, sweep) calls ``progress(phase, done, total)`` as it goes:
``phase`` says what it is doing ("compiling …", "sweep thesis-circle"), ``done`` of ``total``
items are finished; ``total`` None marks a phase without a count (compiling, rendering). A call
with a new ``phase`` ends the previous one. ``silent`` ignores every call; ``ProgressDisplay``
draws the phases on stderr with rich, one line each, when stderr is a terminal.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable, Iterator
from typing import IO, Any

__all__ = ["Progress", "silent", "ProgressDisplay", "progress_context", "stderr_is_terminal"]

Progress = Callable[..., None]  # (phase: str, done: int = 0, total: int | None = None)

TICK_S = 0.25  # seconds between two redraws of a phase without a count (its elapsed time)


def silent(phase: str, done: int = 0, total: int | None = None) -> None:
    """A ``Progress`` that shows nothing."""


def stderr_is_terminal() -> bool:
    """True when stderr is a terminal (progress is drawn only there)."""
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty is not None and isatty())


class ProgressDisplay:
    """A ``Progress`` that draws each phase as a line on stderr: description, bar, ``done/total``
    and elapsed time. Use it as a context manager; ``enabled`` False (default: whether stderr
    is a terminal) draws nothing, ``file`` replaces stderr and ``width`` the terminal's width
    (tests). Nothing is written before the first phase.

    The display redraws on each call, and from a thread only while a phase has no count (a
    compile, during which no call comes): no thread runs when a study forks its workers, which
    always happens inside a counted phase, so no lock of this process is copied held."""

    def __init__(self, *, enabled: bool | None = None, file: IO[str] | None = None,
                 width: int | None = None) -> None:
        self.enabled = stderr_is_terminal() if enabled is None else enabled
        self._file = file
        self._width = width
        self._bar: Any = None
        self._task: Any = None
        self._phase: str | None = None
        self._total: int | None = None
        self._stop_tick: threading.Event | None = None
        self._ticker: threading.Thread | None = None

    def __enter__(self) -> ProgressDisplay:
        return self

    def _start(self) -> None:
        """Start drawing (at the first phase)."""
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
        from rich.table import Column

        console = Console(file=self._file, stderr=self._file is None, force_terminal=True,
                          width=self._width)
        # on a narrow terminal a long description wraps; the count and the time stay whole
        self._bar = Progress(
            TextColumn("{task.description}", markup=False,
                       table_column=Column(ratio=1, overflow="fold")),
            BarColumn(bar_width=20),
            TextColumn("{task.fields[count]}", markup=False,
                       table_column=Column(no_wrap=True)),
            TimeElapsedColumn(), console=console, auto_refresh=False,
            redirect_stdout=False, redirect_stderr=False, expand=True)
        self._bar.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._bar is not None:
            self._end_phase(finished=exc_type is None)
            self._bar.stop()
            self._bar = None

    def __call__(self, phase: str, done: int = 0, total: int | None = None) -> None:
        if not self.enabled:
            return
        if self._bar is None:
            self._start()
        if phase != self._phase:
            self._end_phase(finished=True)
            self._phase = phase
            self._task = self._bar.add_task(phase, total=total, count="")
            if total is None:
                self._start_ticking()
        self._total = total
        count = "" if total is None else f"{done}/{total}"
        self._bar.update(self._task, completed=done, total=total, count=count)
        self._bar.refresh()

    def echo(self, message: str) -> None:
        """Print ``message`` on stderr above the progress lines (or plainly without them)."""
        if self._bar is not None:
            self._bar.console.print(message, markup=False, highlight=False, soft_wrap=True)
        else:
            print(message, file=self._file or sys.stderr)

    def _start_ticking(self) -> None:
        self._stop_tick = threading.Event()
        self._ticker = threading.Thread(target=self._tick, args=(self._stop_tick,), daemon=True,
                                        name="ddmr-progress")
        self._ticker.start()

    def _tick(self, stop: threading.Event) -> None:
        while not stop.wait(TICK_S):
            self._bar.refresh()

    def _end_phase(self, *, finished: bool) -> None:
        if self._ticker is not None:
            self._stop_tick.set()
            self._ticker.join()
            self._ticker = None
        if self._task is not None and finished:
            if self._total is None:  # a phase without a count: show it done, stop its clock
                self._bar.update(self._task, total=1, completed=1)
            self._bar.refresh()
        self._task = None
        self._phase = None


@contextlib.contextmanager
def progress_context(progress: bool | Progress | None) -> Iterator[Progress]:
    """The ``Progress`` a study's ``progress`` argument asks for: a callable as it is, True a
    ``ProgressDisplay`` (drawn when stderr is a terminal), False or None ``silent``."""
    if callable(progress):
        yield progress
    elif progress:
        with ProgressDisplay() as display:
            yield display
    else:
        yield silent
