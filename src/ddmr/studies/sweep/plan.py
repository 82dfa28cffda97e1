"""A sweep's plan: which runs there are and what each one gets.

* ``grid`` axes (``key=v1,v2,…``) span a cartesian product of *grid points*, the last axis
  varying fastest; without a grid there is one point.
* ``runs_per_point`` runs per grid point. Run ``i`` (0 ≤ i < N, N = points × runs) is run
  ``i % runs`` of grid point ``i // runs``.
* Run ``i``'s random stream is the i-th child of ``SeedSequence(seed)``, i.e.
  ``SeedSequence(seed, spawn_key=(i,))`` = ``SeedSequence(seed).spawn(N)[i]``. It draws the
  run's ``vary`` values (``key=LOW:HIGH``, uniform, in the order given) from
  ``default_rng(child)`` and seeds the scenario's disturbance, so run ``i`` is reproducible
  alone from (seed, i) and does not depend on N.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ddmr.config.loader import parse_literal
from ddmr.config.schema import Scenario
from ddmr.errors import ScenarioError
from ddmr.studies.sweep.errors import SweepError

__all__ = ["VarySpec", "GridSpec", "SweepPlan", "parse_vary", "parse_grid", "plan_from_options",
           "validate_plan", "DEFAULT_CHUNK_SIZE"]

DEFAULT_CHUNK_SIZE = 256  # a multiple of the fast mode's lane group (64 runs)
# the final merge holds the whole table in memory, about 250 bytes per run: 10⁷ runs ≈ 2.5 GB
MAX_RUNS = 10_000_000
MAX_CHUNK_SIZE = 1_000_000
_VALIDATED_CASES = 64  # validate_plan checks about this many input combinations at most


@dataclass(frozen=True)
class VarySpec:
    """A scenario field drawn uniformly from [low, high) for every run."""

    key: str
    low: float
    high: float


@dataclass(frozen=True)
class GridSpec:
    """A scenario field stepped through ``values`` (one grid axis)."""

    key: str
    values: tuple[Any, ...]


def _check_key(key: str, param: str, text: str) -> str:
    key = key.strip()
    if not key or any(not p for p in key.split(".")) or key == "seed":
        raise SweepError(param, f"expected dotted.key=…, e.g. initial.x (and not 'seed', which "
                                f"the sweep's seed sets), got {text!r}")
    return key


def parse_vary(text: str) -> VarySpec:
    """``"initial.x=-0.5:0.5"`` -> VarySpec (``SweepError`` when malformed)."""
    key, sep, rng = text.partition("=")
    key = _check_key(key, "vary", text)
    low_s, colon, high_s = rng.partition(":")
    if not sep or not colon:
        raise SweepError("vary", f"expected dotted.key=LOW:HIGH, e.g. initial.x=-0.5:0.5, got "
                                 f"{text!r}")
    try:
        low, high = float(low_s), float(high_s)
    except ValueError:
        raise SweepError("vary", f"LOW and HIGH must be numbers, got {text!r}") from None
    if not (math.isfinite(low) and math.isfinite(high)) or not low <= high:
        raise SweepError("vary", f"needs finite LOW <= HIGH, got {text!r}")
    return VarySpec(key, low, high)


def parse_grid(text: str) -> GridSpec:
    """``"robot.m_c=5,6,7"`` -> GridSpec (values are TOML literals; ``SweepError`` if
    malformed). Numbers that are not all integers become floats."""
    key, sep, vals = text.partition("=")
    key = _check_key(key, "grid", text)
    items = vals.split(",")
    if not sep or not vals.strip() or any(not v.strip() for v in items):
        raise SweepError("grid", f"expected dotted.key=v1,v2,…, e.g. robot.m_c=5,6,7, got "
                                 f"{text!r}")
    values = tuple(parse_literal(v) for v in items)
    numbers = [isinstance(v, (int, float)) and not isinstance(v, bool) for v in values]
    if all(numbers):
        if not all(isinstance(v, int) for v in values):
            values = tuple(float(v) for v in values)
    elif len({type(v) for v in values}) > 1:
        raise SweepError("grid", f"values must all be numbers or all of one kind, got {text!r}")
    return GridSpec(key, values)


@dataclass(frozen=True)
class SweepPlan:
    """Everything that determines a sweep's table (``ddmr.studies.sweep.store.record`` is what
    ``sweep.json`` keeps of it)."""

    scenario: Scenario
    runs_per_point: int
    seed: int
    vary: tuple[VarySpec, ...] = ()
    grid: tuple[GridSpec, ...] = ()
    chunk_size: int = DEFAULT_CHUNK_SIZE
    mode: str = "fast"

    def __post_init__(self) -> None:
        from ddmr.sim.batch import MODES

        if self.runs_per_point < 1:
            raise SweepError("runs", f"must be at least 1, got {self.runs_per_point}")
        if self.seed < 0:
            raise SweepError("seed", f"must be a non-negative integer, got {self.seed}")
        if not 1 <= self.chunk_size <= MAX_CHUNK_SIZE:
            raise SweepError("chunk_size", f"must be between 1 and {MAX_CHUNK_SIZE:,}, got "
                                           f"{self.chunk_size}")
        if self.n_runs > MAX_RUNS:
            raise SweepError("runs", f"{self.n_points:,} grid point(s) × {self.runs_per_point:,} "
                                     f"runs is over the limit of {MAX_RUNS:,} runs in one sweep "
                                     f"(its table is merged in memory): split it into sweeps")
        if self.mode not in MODES:
            raise SweepError("mode", f"must be one of {', '.join(MODES)}, got {self.mode!r}")
        keys = [v.key for v in self.vary] + [g.key for g in self.grid]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            param = "grid" if any(g.key == dup[0] for g in self.grid) else "vary"
            raise SweepError(param, f"{dup[0]} is given more than once (as a vary or grid key)")

    @property
    def n_points(self) -> int:
        return math.prod(len(g.values) for g in self.grid)

    @property
    def n_runs(self) -> int:
        return self.n_points * self.runs_per_point

    @property
    def n_chunks(self) -> int:
        return -(-self.n_runs // self.chunk_size)

    @property
    def input_keys(self) -> list[str]:
        """The varied keys: grid keys, then vary keys (the table's input columns)."""
        return [g.key for g in self.grid] + [v.key for v in self.vary]

    def chunk_runs(self, chunk: int) -> range:
        return range(chunk * self.chunk_size, min((chunk + 1) * self.chunk_size, self.n_runs))

    def seed_sequence(self, run_id: int) -> np.random.SeedSequence:
        """Run ``run_id``'s stream: the ``run_id``-th child of ``SeedSequence(seed)``."""
        return np.random.SeedSequence(self.seed, spawn_key=(run_id,))

    def point(self, index: int) -> dict[str, Any]:
        """Grid point ``index``'s values by key (empty without a grid)."""
        values = []
        for g in reversed(self.grid):
            index, j = divmod(index, len(g.values))
            values.append(g.values[j])
        return {g.key: v for g, v in zip(self.grid, reversed(values))}

    def inputs(self, run_id: int) -> dict[str, Any]:
        """The varied inputs of run ``run_id`` (grid values, then drawn values)."""
        out = self.point(run_id // self.runs_per_point)
        if self.vary:
            rng = np.random.default_rng(self.seed_sequence(run_id))
            for spec in self.vary:
                out[spec.key] = float(rng.uniform(spec.low, spec.high))
        return out


def validate_plan(plan: SweepPlan) -> None:
    """Fail early, with one line, on keys or values the scenario rejects: the first run of
    every grid point and each vary range's two ends (``ScenarioError``)."""
    from ddmr.config.variations import scenario_for

    base = plan.scenario.model_dump(mode="python")
    ends: tuple[dict[str, Any], ...] = ({},)
    if plan.vary:
        ends = ({v.key: v.low for v in plan.vary}, {v.key: v.high for v in plan.vary})
    checks: list[dict[str, Any]] = []
    for p in range(plan.n_points):
        checks += [{**plan.point(p), **end} for end in ends]
        if len(checks) > _VALIDATED_CASES:
            break
    for overrides in checks:
        try:
            scenario_for(plan.scenario, overrides, base)
        except ScenarioError as exc:
            raise ScenarioError(f"sweep inputs {overrides}: {exc}") from None


def plan_from_options(scenario: Scenario, *, runs: int | None, seed: int,
                      vary: Iterable[str] = (), grid: Iterable[str] = (),
                      chunk_size: int = DEFAULT_CHUNK_SIZE, mode: str = "fast") -> SweepPlan:
    """A ``SweepPlan`` from option strings (``vary``: ``key=LOW:HIGH``, ``grid``:
    ``key=v1,v2,…``); ``runs`` may be None with a grid (one run per point). ``SweepError`` on
    any mistake."""
    vary_specs = tuple(parse_vary(v) for v in vary)
    grid_specs = tuple(parse_grid(g) for g in grid)
    if runs is None:
        if not grid_specs:
            raise SweepError("runs", "the number of runs is required without a grid")
        runs = 1
    return SweepPlan(scenario=scenario, runs_per_point=int(runs), seed=int(seed),
                     vary=vary_specs, grid=grid_specs, chunk_size=int(chunk_size), mode=mode)
