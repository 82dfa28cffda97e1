"""Labelled simulation results, and the recording policy that decides what they hold."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ddmr.config.schema import Scenario
from ddmr.kernel.checks import STATE_LIMIT, TORQUE_LIMIT
from ddmr.kernel.model.dynamics import STATE_NAMES, STATE_UNITS

__all__ = ["SimResult", "Divergence", "SimulationDiverged", "Record", "TORQUE_NAMES"]

TORQUE_NAMES = ("tau_r", "tau_l", "tau_ext_r", "tau_ext_l")


@dataclass(frozen=True)
class Record:
    """What a run keeps: every ``every``-th control sample of its traces (1: all of them), or
    none (``every=None``: metrics only). The metrics are computed from every sample either way.

    Like diffrax's ``SaveAt``: ``Record()`` is full traces, ``Record(every=10)`` keeps one
    sample in ten (a 1,000 s run then needs a tenth of the memory), ``Record.metrics_only()``
    keeps the final state and the metrics.
    """

    every: int | None = 1

    def __post_init__(self) -> None:
        e = self.every
        if e is not None and (isinstance(e, bool) or not isinstance(e, (int, np.integer))
                              or e < 1):
            raise ValueError(f"Record.every must be None or a positive integer, got {e!r}")

    @classmethod
    def metrics_only(cls) -> Record:
        return cls(every=None)

    @classmethod
    def of(cls, value: Record | int | None) -> Record:
        """A ``Record`` from itself, an integer ``every`` or None (metrics only)."""
        return value if isinstance(value, Record) else cls(every=value)

    @property
    def full(self) -> bool:
        """Whether every sample is kept."""
        return self.every == 1

    def rows(self, n_samples: int) -> int:
        """Trace rows kept of ``n_samples`` control samples."""
        return 0 if self.every is None else (n_samples - 1) // self.every + 1


@dataclass(frozen=True)
class Divergence:
    """Where a run stopped: the offending signal, the sample time [s] and the value there."""

    signal: str
    time: float
    value: float

    def message(self) -> str:
        if not math.isfinite(self.value):
            what = f"became {self.value!r}"
        elif self.signal in TORQUE_NAMES:
            what = f"= {self.value:.6g} N m, beyond the {TORQUE_LIMIT:.0e} N m bound"
        else:
            what = f"= {self.value:.6g}, beyond the {STATE_LIMIT:.0e} bound"
        return f"simulation diverged: signal '{self.signal}' {what} at t = {self.time:.6g} s"


@dataclass(frozen=True, eq=False)
class SimResult:
    """Traces of one run, sampled at the recorded control instants t = k · every · T.

    ``states`` columns follow ``STATE_NAMES``; ``tau`` is the applied (held) torque [N m] and
    ``tau_ext`` the external torque disturbance [N m] per wheel (right, left); ``reports`` are
    the controller's named channels. A diverged run keeps every recorded row up to and
    including the bad sample. ``samples`` is how many control samples the run produced,
    ``final`` the state at the last of them (recorded or not), ``kernel_metrics`` the metrics
    the loop accumulated over every sample (None when the traces hold them all: then
    ``ddmr.analysis.metrics`` computes them from the traces) with the thresholds
    ``kernel_thresholds`` (position [m], heading [rad], sliding band [rad/s]), ``sliding`` the
    two channels the sliding metrics read. Results compare equal when every field is equal (NaN equal to NaN).
    """

    scenario: Scenario
    t: np.ndarray
    states: np.ndarray
    tau: np.ndarray
    tau_ext: np.ndarray
    reports: np.ndarray
    report_names: tuple[str, ...]
    report_units: tuple[str, ...]
    divergence: Divergence | None = None
    seed_spawn_key: tuple[int, ...] = field(default=())
    every: int | None = 1
    samples: int = -1
    final: np.ndarray | None = None
    kernel_metrics: np.ndarray | None = None
    kernel_thresholds: tuple[float, float, float] = (0.01, 0.01, 0.1)
    sliding: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.samples < 0:
            object.__setattr__(self, "samples", int(self.t.shape[0]))
        if self.final is None and self.states.shape[0]:
            object.__setattr__(self, "final", np.array(self.states[-1]))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimResult):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if a is None or b is None or not np.array_equal(a, b, equal_nan=True):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    @property
    def diverged(self) -> bool:
        return self.divergence is not None

    @property
    def full(self) -> bool:
        """Whether the traces hold every control sample."""
        return self.every == 1

    @property
    def v(self) -> np.ndarray:
        """Linear speed of the axle centre [m/s]."""
        r = self.scenario.robot.r
        return 0.5 * r * (self.states[:, 5] + self.states[:, 6])

    @property
    def omega(self) -> np.ndarray:
        """Yaw rate [rad/s]."""
        p = self.scenario.robot
        return 0.5 * p.r * (self.states[:, 5] - self.states[:, 6]) / p.D

    def signal_units(self) -> dict[str, str]:
        """Name -> unit of every trace ``signal`` knows."""
        units = {"t": "s", **dict(zip(STATE_NAMES, STATE_UNITS)), "v": "m/s", "omega": "rad/s",
                 "tau_r": "N m", "tau_l": "N m", "tau_ext_r": "N m", "tau_ext_l": "N m"}
        units.update(zip(self.report_names, self.report_units))
        return units

    def signal(self, name: str) -> np.ndarray:
        """One trace by name (see ``signal_units``)."""
        if name == "t":
            return self.t
        if name in STATE_NAMES:
            return self.states[:, STATE_NAMES.index(name)]
        if name in ("v", "omega"):
            return getattr(self, name)
        torques = {"tau_r": (self.tau, 0), "tau_l": (self.tau, 1),
                   "tau_ext_r": (self.tau_ext, 0), "tau_ext_l": (self.tau_ext, 1)}
        if name in torques:
            arr, col = torques[name]
            return arr[:, col]
        if name in self.report_names:
            return self.reports[:, self.report_names.index(name)]
        raise KeyError(f"unknown signal {name!r}; known: {', '.join(self.signal_units())}")

    def has(self, name: str) -> bool:
        return name in self.signal_units()

    def to_pandas(self):
        """The traces as a ``pandas.DataFrame``: one row per recorded sample on a float index
        ``t`` [s], one column per trace of ``signal_units`` (``t`` aside), and the units in
        ``df.attrs["units"]`` (column name -> unit, ``t`` included). Empty for a metrics-only
        run. ``attrs`` survive copies and slices but not every pandas operation: keep the map
        (``result.signal_units()``) where the units matter."""
        import pandas as pd  # imported here: pandas takes a while to import

        units = self.signal_units()
        data = {name: np.asarray(self.signal(name), dtype=float) for name in units if name != "t"}
        df = pd.DataFrame(data, index=pd.Index(np.asarray(self.t, dtype=float), name="t"))
        df.attrs["units"] = units
        df.attrs["scenario"] = self.scenario.name
        return df

    def final_state(self) -> dict[str, float]:
        """The state at the last simulated sample, by name."""
        final = self.final if self.final is not None else np.full(len(STATE_NAMES), np.nan)
        return {n: float(v) for n, v in zip(STATE_NAMES, final)}


class SimulationDiverged(RuntimeError):
    """Raised by ``simulate(..., raise_on_divergence=True)``; carries the partial result."""

    def __init__(self, result: SimResult):
        if result.divergence is None:
            raise ValueError("SimulationDiverged needs a diverged result")
        super().__init__(result.divergence.message())
        self.result = result
