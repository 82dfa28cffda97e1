"""What a run will cost, known before anything is allocated: memory [bytes] and time [s].

The loop fills one float64 row per recorded control sample (``ddmr.sim.simulate``): the 7
states, the applied and external torques (4) and the composition's report channels (none for
an open loop; 21 of the cascade plus the laws' declared outputs). Writing result.h5 and the
metrics take about 20 more floats per row at their peak, the figures about ``columns + 30``
(measured: tests/test_rundir.py holds the estimate to a factor of two of tracemalloc's peak).
The external disturbance is drawn in advance, one pair of samples per ``hold_time``. The
interpreter and its libraries take about 200 MB (260 MB with the figures).

Times are rough (a 2020s core): 0.2 µs per RK4 substep and 0.5 µs per control step, 0.2 µs per
value written, about 3 s for the figures.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

from ddmr.config import registry
from ddmr.config.schema import CascadeController, Scenario
from ddmr.errors import UserError
from ddmr.kernel.model.dynamics import N_STATE
from ddmr.sim.results import Record

__all__ = ["ResourceEstimate", "estimate_resources", "check_budget", "memory_limit",
           "parse_size", "format_size"]

_CASCADE_CHANNELS = 21  # reference (10), wheel references and errors (8), commands (3)
_WORK_FLOATS = 20  # per row: result.h5 and the metrics
_FIGURE_FLOATS = 30  # per row, beyond one per column: the figures
_BASELINE = 200 * 2**20
_FIGURE_BASELINE = 60 * 2**20
_FIXED = 2**19
_S_SUBSTEP, _S_STEP, _S_VALUE, _S_FIGURES = 0.2e-6, 0.5e-6, 0.2e-6, 3.0


@dataclass(frozen=True)
class ResourceEstimate:
    """The cost of one run: control ``steps``, trace ``rows`` × ``columns`` kept, bytes of the
    traces, of the transient work (writing, metrics, figures, disturbance samples) and of the
    interpreter (``baseline_bytes``), and ``seconds``."""

    steps: int
    substeps: int
    rows: int
    columns: int
    trace_bytes: int
    work_bytes: int
    baseline_bytes: int
    seconds: float

    @property
    def data_bytes(self) -> int:
        """The arrays of the run: traces and transient work (what tracemalloc sees)."""
        return self.trace_bytes + self.work_bytes

    @property
    def peak_bytes(self) -> int:
        """The whole process at its peak."""
        return self.data_bytes + self.baseline_bytes

    def describe(self) -> str:
        kept = ("no traces" if self.rows == 0 else
                f"{format_size(self.trace_bytes)} of traces: {self.rows:,} samples × "
                f"{self.columns} signals")
        return (f"about {format_size(self.peak_bytes)} of memory ({kept}) and "
                f"{_format_time(self.seconds)} for {self.steps:,} steps × {self.substeps} "
                f"substeps")


def _columns(scenario: Scenario) -> int:
    ctrl = scenario.controller
    if not isinstance(ctrl, CascadeController):
        return N_STATE + 4
    outer, inner = registry.outer_law(ctrl.outer.law), registry.inner_law(ctrl.inner.law)
    return N_STATE + 4 + _CASCADE_CHANNELS + len(outer.outputs) + len(inner.outputs)


def _disturbance_samples(scenario: Scenario) -> int:
    ext = scenario.disturbance.external
    if ext.variance == 0.0 and ext.mean == 0.0:
        return 0
    return 2 * (int(math.floor(scenario.sim.t_final / ext.hold_time + 1e-9)) + 2)


def estimate_resources(scenario: Scenario, record: Record | int | None = 1, *,
                       figures: bool = False) -> ResourceEstimate:
    """Memory and time ``scenario`` needs with recording policy ``record`` (a ``Record``, every
    how many samples, None: metrics only) and, with ``figures``, its PNG figures."""
    policy = Record.of(record)
    steps, substeps = int(scenario.sim.n_steps), int(scenario.sim.substeps)
    rows = policy.rows(steps + 1)
    columns = _columns(scenario)
    figures = figures and rows > 0
    per_row = _WORK_FLOATS + (columns + _FIGURE_FLOATS if figures else 0)
    work = 8 * (rows * per_row + _disturbance_samples(scenario)) + _FIXED
    seconds = (steps * (substeps * _S_SUBSTEP + _S_STEP) + rows * columns * _S_VALUE
               + (_S_FIGURES if figures else 0.0))
    return ResourceEstimate(steps=steps, substeps=substeps, rows=rows, columns=columns,
                            trace_bytes=8 * rows * columns, work_bytes=work,
                            baseline_bytes=_BASELINE + (_FIGURE_BASELINE if figures else 0),
                            seconds=seconds)


def _cgroup_limit() -> int | None:
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(path).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 2**60:
            return int(text)
    return None


def memory_limit() -> int:
    """The default budget [bytes]: half of the machine's RAM, or of the container's limit."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 * 2**30  # a platform without sysconf: assume a small machine
    cgroup = _cgroup_limit()
    return (min(total, cgroup) if cgroup else total) // 2


_SIZE = re.compile(r"\s*([0-9]+(?:\.[0-9]*)?(?:[eE][0-9]+)?)\s*([kKmMgGtT]?)(i?[bB])?\s*")
_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def parse_size(text: str, option: str = "--max-memory") -> int:
    """Bytes from ``8G``, ``512M``, ``1.5GiB``, ``1e9`` (K, M, G, T: powers of 1024)."""
    m = _SIZE.fullmatch(text)
    value = float(m[1]) * _UNITS[m[2].lower()] if m else math.nan
    if not math.isfinite(value) or value < 1:
        raise UserError(f"{option}: expected a size such as 8G, 512M or 1e9 (bytes), got "
                        f"{text[:40]!r}")
    return int(value)


def format_size(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def _format_time(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.2g} s"
    return f"{seconds / 60:.3g} min" if seconds < 7200 else f"{seconds / 3600:.3g} h"


def _advice(scenario: Scenario, est: ResourceEstimate, max_memory: int, figures: bool) -> str:
    """How to bring a run within ``max_memory``: the smallest --every that fits, or less."""
    if est.rows > 1:
        figs = ", --no-figures" if figures else ""
        for every in (2, 5, 10, 20, 50, 100, 1000, 10000, 100000):
            if estimate_resources(scenario, every, figures=figures).peak_bytes <= max_memory:
                return (f"lower it with --every {every} (keeps every {every}th sample){figs}, "
                        f"--metrics-only or a shorter sim.t_final; or raise --max-memory")
    if estimate_resources(scenario, None).peak_bytes <= max_memory:
        return "lower it with --metrics-only or a shorter sim.t_final; or raise --max-memory"
    return ("the disturbance samples alone exceed it: raise disturbance.external.hold_time or "
            "shorten sim.t_final; or raise --max-memory")


def check_budget(scenario: Scenario, est: ResourceEstimate, *, max_memory: int | None = None,
                 max_time: float | None = None, figures: bool = False) -> None:
    """``UserError`` (with the estimate and how to lower it) when ``est`` needs more than
    ``max_memory`` bytes (default ``memory_limit()``) or ``max_time`` seconds (None: no
    limit)."""
    limit = memory_limit() if max_memory is None else max_memory
    if est.peak_bytes > limit:
        raise UserError(f"--max-memory: the run needs {est.describe()}, over the budget of "
                        f"{format_size(limit)}; {_advice(scenario, est, limit, figures)}")
    if max_time is not None and est.seconds > max_time:
        raise UserError(f"--max-time: the run needs {est.describe()}, over the budget of "
                        f"{_format_time(max_time)}; lower sim.t_final or sim.substeps, or "
                        f"raise --max-time")
