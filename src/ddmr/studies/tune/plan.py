"""A tuning problem: which gains are searched, on which runs, for which objectives.

* The *search space* is every real or integer gain of the controller's outer and inner law that
  declares a ``search`` range (``ddmr.kernel.laws.declaration.Gain``), on its declared scale;
  for ``"mpc"``, the fields ``ddmr.config.mpc.MPC_GAINS`` declares so (its weights);
  ``--bound KEY=LOW:HIGH`` narrows, widens or adds a range within the gain's valid values.
* *Objectives* are metrics of ``ddmr.sim.batch.ALL_METRICS`` (the drive metrics need limits or
  motors in the scenarios), all minimised, each
  aggregated over a trial's runs (``AGGREGATES``). *Constraints* (``metric<=bound``,
  ``metric>=bound``) must hold on every run (worst case).
* A trial runs every scenario × ``samples`` robust samples. Sample ``j`` draws its robust values
  (``key=LOW:HIGH``, uniform, in the order given) from ``default_rng(SeedSequence(seed,
  spawn_key=(j,)))`` and seeds the disturbance with that sequence, so every trial sees the same
  samples (common random numbers) and validation samples ``j ≥ samples`` are held out.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ddmr.config.laws import gain_values, law_model
from ddmr.config.mpc import MPC_GAINS, MPCController
from ddmr.config.registry import controller_config, inner_law, outer_law
from ddmr.config.schema import Scenario
from ddmr.errors import ScenarioError, UserError
from ddmr.sim.batch import ALL_METRICS as METRIC_NAMES  # the drive metrics too
from ddmr.sim.batch import METRIC_NAMES as BASE_METRICS  # without them

__all__ = ["Param", "Constraint", "RobustSpec", "TunePlan", "AGGREGATES", "make_plan",
           "parse_objectives", "parse_constraint", "parse_robust", "CVAR_ALPHA"]

AGGREGATES = ("cvar", "mean", "worst")
CVAR_ALPHA = 0.25  # CVaR: the mean of the worst quarter of a trial's runs
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=)\s*(\S+)\s*$")
# "peak_tau", "peak_tau_after_first" and friends: the larger of the two wheels' metrics
WHEEL_PAIRS = {n[:-2] + tail: (n + tail, n[:-1] + "l" + tail)
               for n in METRIC_NAMES for tail in ("", "_after_first")
               if n.endswith("_r") and n + tail in METRIC_NAMES
               and n[:-2] + tail not in METRIC_NAMES}  # "energy" is the total already
OBJECTIVE_NAMES = tuple(METRIC_NAMES) + tuple(WHEEL_PAIRS)


@dataclass(frozen=True)
class Param:
    """One searched gain: its scenario key (``controller.inner.kp``), range and scale."""

    key: str
    low: float
    high: float
    log: bool
    integer: bool
    default: float


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` (``sense`` "<=") or ``metric >= bound``, on every run."""

    metric: str
    sense: str
    bound: float

    def violation(self, worst: float) -> float:
        """≤ 0 when satisfied (Optuna's convention)."""
        return worst - self.bound if self.sense == "<=" else self.bound - worst

    @property
    def text(self) -> str:
        return f"{self.metric}{self.sense}{self.bound:g}"


@dataclass(frozen=True)
class RobustSpec:
    """A scenario field drawn uniformly from [low, high] per robust sample."""

    key: str
    low: float
    high: float


def _metric(name: str, option: str) -> str:
    name = name.strip()
    if name not in OBJECTIVE_NAMES:
        raise UserError(f"{option} {name!r}: unknown metric; use one of "
                        f"{', '.join(OBJECTIVE_NAMES)}")
    return name


def parse_objectives(text: str) -> tuple[str, ...]:
    """``"final_position_error,energy"`` -> the metric names (``UserError`` naming a bad one)."""
    names = tuple(_metric(n, "--objective") for n in text.split(","))
    if len(set(names)) != len(names):
        raise UserError(f"--objective {text!r}: a metric is given twice")
    return names


def parse_constraint(text: str) -> Constraint:
    """``"peak_tau<=1.5"`` -> Constraint."""
    match = _CONSTRAINT.match(text)
    if not match:
        raise UserError(f"--constraint {text!r}: expected METRIC<=BOUND or METRIC>=BOUND, e.g. "
                        f"peak_tau<=1.5")
    try:
        bound = float(match.group(3))
    except ValueError:
        bound = math.nan
    if not math.isfinite(bound):
        raise UserError(f"--constraint {text!r}: the bound must be a finite number")
    return Constraint(_metric(match.group(1), "--constraint"), match.group(2), bound)


def _range(text: str, option: str) -> tuple[str, float, float]:
    key, sep, rng = text.partition("=")
    low_s, colon, high_s = rng.partition(":")
    key = key.strip()
    if not sep or not colon or not key or any(not p for p in key.split(".")):
        raise UserError(f"{option} {text!r}: expected dotted.key=LOW:HIGH, e.g. "
                        f"initial.x=-1:1")
    try:
        low, high = float(low_s), float(high_s)
    except ValueError:
        raise UserError(f"{option} {text!r}: LOW and HIGH must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high)) or not low <= high:
        raise UserError(f"{option} {text!r}: needs finite LOW <= HIGH")
    return key, low, high


def parse_robust(text: str) -> RobustSpec:
    """``"robot.m_c=5:7"`` -> RobustSpec."""
    key, low, high = _range(text, "--robust")
    if key.startswith("controller.") or key == "seed":
        raise UserError(f"--robust {text!r}: robust samples vary the plant and its conditions, "
                        f"not the controller or the seed")
    return RobustSpec(key, low, high)


def _law_params(prefix: str, law, values: dict[str, Any]) -> dict[str, Param]:
    """``law``'s searched gains, keyed ``prefix + name`` (``controller.inner.kp``)."""
    params = {}
    for g in law.gains:
        if g.search is None or g.choices:
            continue
        key = prefix + g.name
        params[key] = Param(key, float(g.search[0]), float(g.search[1]), g.scale == "log",
                            g.integer is not None, float(values[g.name]))
    return params


def _bounded(params: dict[str, Param], laws: dict[str, tuple[Any, dict]], text: str) -> None:
    """Apply ``--bound`` ``text`` to ``params``; ``laws``: key prefix -> (law, its values)."""
    key, low, high = _range(text, "--bound")
    found = [(law, vals, key[len(prefix):]) for prefix, (law, vals) in laws.items()
             if key.startswith(prefix) and key[len(prefix):] in law.gain_names]
    if not found:
        raise UserError(f"--bound {text!r}: {key} is not a gain of this controller; use one of "
                        f"{', '.join(p + n for p, (v, _) in laws.items() for n in v.gain_names)}")
    law, values, name = found[0]
    g = law.gain(name)
    if g.choices or not low < high:
        raise UserError(f"--bound {text!r}: needs LOW < HIGH on a numeric gain")
    below = low < g.low or (g.low_open and low == g.low)
    above = high > g.high or (g.high_open and high == g.high)
    if below or above or (g.scale == "log" and low <= 0.0):
        raise UserError(f"--bound {text!r}: outside {key}'s valid values {g.bounds_text()}"
                        + (" (and a log-scale gain needs LOW > 0)" if g.scale == "log" else ""))
    default = params[key].default if key in params else float(values[name])
    params[key] = Param(key, low, high, g.scale == "log", g.integer is not None, default)


@dataclass(frozen=True)
class TunePlan:
    """Everything that determines a search's trials (its ``record`` is kept in the study)."""

    controller: str
    scenarios: tuple[Scenario, ...]
    params: tuple[Param, ...]
    objectives: tuple[str, ...]
    constraints: tuple[Constraint, ...] = ()
    robust: tuple[RobustSpec, ...] = ()
    samples: int = 1
    seed: int = 0
    aggregate: str = "cvar"

    @property
    def runs_per_trial(self) -> int:
        return len(self.scenarios) * self.samples

    def defaults(self) -> dict[str, float]:
        return {p.key: p.default for p in self.params}

    def sample(self, j: int) -> dict[str, Any]:
        """Robust sample ``j``: its drawn values and its ``"seed"`` (module docstring)."""
        seq = np.random.SeedSequence(self.seed, spawn_key=(j,))
        out: dict[str, Any] = {}
        if self.robust:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(j,)))
            out = {s.key: float(rng.uniform(s.low, s.high)) for s in self.robust}
        out["seed"] = seq
        return out

    def record(self) -> dict[str, Any]:
        """The plan as JSON-able data: a resumed search must have the same."""
        return {"controller": self.controller, "scenarios": [s.name for s in self.scenarios],
                "scenario_data": [s.model_dump(mode="json") for s in self.scenarios],
                "params": [[p.key, p.low, p.high, p.log, p.integer] for p in self.params],
                "objectives": list(self.objectives),
                "constraints": [c.text for c in self.constraints],
                "robust": [[r.key, r.low, r.high] for r in self.robust],
                "samples": self.samples, "seed": self.seed, "aggregate": self.aggregate}


def _with_controller(scenario: Scenario, name: str) -> Scenario:
    """``scenario`` driven by controller ``name`` (default gains; a cascade's torque limit,
    model and filters kept). ``"mpc"``: the scenario's own MPC when it has one, else the default
    ``MPCController`` with the scenario's finite torque limit and model."""
    old = scenario.controller
    if name == "mpc":
        if isinstance(old, MPCController):
            return scenario
        keep: dict[str, Any] = {"model": getattr(old, "model", None)}
        if math.isfinite(getattr(old, "torque_limit", math.inf)):
            keep["torque_limit"] = old.torque_limit
        new = MPCController(**keep)
    else:
        new = controller_config(name)
        if getattr(old, "type", None) == "cascade":
            new = old.model_copy(update={"outer": new.outer, "inner": new.inner})
    data = scenario.model_dump(mode="python")
    data["controller"] = new.model_dump(mode="python")
    return Scenario.model_validate(data)


def _searched(ctl: Any, search: tuple[str, ...]) -> tuple[dict, dict[str, Param]]:
    """(key prefix -> (law, its values) of every gain ``--bound`` may name, the params
    searched by default: those of the laws ``search`` names, or an MPC's ``MPC_GAINS``)."""
    if not search or not set(search) <= {"outer", "inner"}:
        raise UserError(f"--search {','.join(search)!r}: use outer, inner or outer,inner")
    if isinstance(ctl, MPCController):  # one table: its declared weights (--search: n/a)
        laws = {"controller.": (MPC_GAINS, ctl.model_dump())}
        return laws, _law_params("controller.", MPC_GAINS, ctl.model_dump())
    laws, params = {}, {}
    for kind, law in (("outer", outer_law(ctl.outer.law)), ("inner", inner_law(ctl.inner.law))):
        values = gain_values(law, law_model(law).model_validate(getattr(ctl, kind).model_dump()))
        laws[f"controller.{kind}."] = (law, values)
        if kind in search:
            params.update(_law_params(f"controller.{kind}.", law, values))
    return laws, params


def _no_drive_metrics(plan: TunePlan) -> None:
    """An MPC's runs (the Python loop) record no drive channels: refuse their metrics now,
    not after a batch of IPOPT runs."""
    wanted = [(o, "--objective") for o in plan.objectives] + [
        (c.metric, "--constraint") for c in plan.constraints]
    for name, option in wanted:
        if any(part not in BASE_METRICS for part in WHEEL_PAIRS.get(name, (name,))):
            raise UserError(f"{option} {name}: an MPC's runs do not measure the drive metrics "
                            f"(docs/mpc.md); choose another metric")


def make_plan(controller: str, scenarios: Sequence[Scenario], *, objectives: str,
              constraints: Iterable[str] = (), robust: Iterable[str] = (),
              bounds: Iterable[str] = (), samples: int = 1, seed: int = 0,
              aggregate: str = "cvar", search: Iterable[str] = ("outer", "inner")) -> TunePlan:
    """A ``TunePlan`` from option strings; ``UserError`` naming the option on any mistake.
    ``search``: whose declared ranges are searched ("outer", "inner"; --bound adds gains)."""
    from ddmr.config.variations import scenario_for

    if not scenarios:
        raise UserError("give at least one --scenario")
    if aggregate not in AGGREGATES:
        raise UserError(f"--aggregate {aggregate!r}: use one of {', '.join(AGGREGATES)}")
    if samples < 1:
        raise UserError(f"--samples must be at least 1, got {samples}")
    try:
        runs = tuple(_with_controller(s, controller) for s in scenarios)
    except ScenarioError as exc:
        raise UserError(f"CONTROLLER {controller!r}: {exc}") from None
    laws, params = _searched(runs[0].controller, tuple(search))
    for text in bounds:
        _bounded(params, laws, text)
    if not params:
        raise UserError(f"{controller}: its laws declare no search ranges; give --bound")
    plan = TunePlan(controller, runs, tuple(params.values()), parse_objectives(objectives),
                    tuple(parse_constraint(c) for c in constraints),
                    tuple(parse_robust(r) for r in robust), int(samples), int(seed), aggregate)
    if isinstance(runs[0].controller, MPCController):
        _no_drive_metrics(plan)
    ends = [{}] if not plan.robust else [{r.key: r.low for r in plan.robust},
                                         {r.key: r.high for r in plan.robust}]
    for sc in runs:
        for end in ends:
            try:
                scenario_for(sc, end)
            except ScenarioError as exc:
                raise UserError(f"--robust {end}: {exc}") from None
    return plan
