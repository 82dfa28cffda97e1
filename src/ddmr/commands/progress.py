"""What the long commands show on stderr while they work, and how Python warnings are printed.

``display(quiet)`` is the progress display of one command (``ddmr.studies.progress``): drawn
only when stderr is a terminal and ``--quiet`` was not given, so logs and pipes get only the
final lines. ``show_warning`` prints each Python warning as one line, ``warning: MESSAGE
(Category, where)``, above the progress lines when they are drawn.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer

from ddmr.studies import progress as _progress

__all__ = ["QuietOpt", "QUIET_HELP", "display", "show_warning"]

QUIET_HELP = "Show no progress on stderr (it is shown only on a terminal anyway)."
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help=QUIET_HELP)]

_ACTIVE: list[tuple[int, _progress.ProgressDisplay]] = []  # (pid, display) being drawn


@contextlib.contextmanager
def display(quiet: bool = False) -> Iterator[_progress.ProgressDisplay]:
    """The progress display of a command: enabled when stderr is a terminal and not ``quiet``."""
    shown = not quiet and _progress.stderr_is_terminal()
    with _progress.ProgressDisplay(enabled=shown) as shown_display:
        _ACTIVE.append((os.getpid(), shown_display))
        try:
            yield shown_display
        finally:
            _ACTIVE.pop()


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` for the command line: one line on stderr (a worker process,
    which inherits the display's state when forked, prints plainly)."""
    where = "/".join(Path(filename).parts[-2:])
    text = f"warning: {' '.join(str(message).split())} ({category.__name__}, {where}:{lineno})"
    if _ACTIVE and _ACTIVE[-1][0] == os.getpid():
        _ACTIVE[-1][1].echo(text)
    else:
        print(text, file=file or sys.stderr)
