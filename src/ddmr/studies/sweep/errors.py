"""The errors of a sweep: a parameter it cannot use, a directory holding another sweep, Ctrl-C.

Messages name parameters as the Python API does (``chunk_size: must be at least 1, got 0``).
A front end that spells them otherwise rewords a message with ``worded``: the CLI passes
``{"chunk_size": "--chunk-size", …}`` and prints ``--chunk-size: must be at least 1, got 0``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ddmr.errors import ScenarioError

__all__ = ["SweepError", "SweepMismatch", "SweepInterrupted"]


class SweepError(ScenarioError):
    """A sweep that cannot run as asked. ``param`` names the parameter at fault (``runs``,
    ``seed``, ``vary``, ``grid``, ``chunk_size``, ``mode``, ``out``, ``workers``,
    ``scheduler``), or is ``None`` when the message names no parameter."""

    def __init__(self, param: str | None, detail: str) -> None:
        self.param = param
        self.detail = detail
        super().__init__(self.worded({}))

    def __reduce__(self):
        return (type(self), (self.param, self.detail))

    def worded(self, names: Mapping[str, str]) -> str:
        """The message with each parameter spelled as ``names`` says (else by its name)."""
        if self.param is None:
            return self.detail
        return f"{names.get(self.param, self.param)}: {self.detail}"


# the record's keys that are no parameter of their own
_RECORD_LABELS = {"format": "the sweep format", "n_runs": "the number of runs"}


class SweepMismatch(SweepError):
    """Directory ``out`` holds a sweep whose recorded ``param`` was ``old`` and is now ``new``
    (``param`` ``"scenario"``: the resolved scenario differs; None: some other entry)."""

    def __init__(self, out: Any, param: str | None, old: Any = None, new: Any = None) -> None:
        self.out, self.old, self.new = out, old, new
        super().__init__(param, "")

    def __reduce__(self):
        return (type(self), (self.out, self.param, self.old, self.new))

    def worded(self, names: Mapping[str, str]) -> str:
        if self.param is None:
            what = "parameters differ"
        elif self.param == "scenario":
            what = "the scenario differs"
        else:
            label = names.get(self.param, _RECORD_LABELS.get(self.param, self.param))
            what = f"{label} was {self.old!r}, now {self.new!r}"
        where = f"another {names['out']}" if "out" in names else "another directory"
        return (f"{self.out} holds a different sweep ({what}); use {where} or the recorded "
                f"parameters")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a sweep after ``runs_done`` of its ``n_runs`` runs were on disk; its
    message is the one line the CLI prints. A ``KeyboardInterrupt``, so that code catching
    that still sees it."""

    def __init__(self, runs_done: int, n_runs: int) -> None:
        self.runs_done, self.n_runs = runs_done, n_runs
        super().__init__(f"interrupted after {runs_done} of {n_runs} runs; rerun the same "
                         f"command to resume")

    def __reduce__(self):
        return (type(self), (self.runs_done, self.n_runs))
