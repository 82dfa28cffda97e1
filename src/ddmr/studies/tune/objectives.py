"""A batch of trials evaluated in one kernel call per scenario, and their aggregated objectives.

Every trial of the batch runs every robust sample of every scenario; the runs of one scenario
share one ``simulate_batch(..., mode="fast")`` call, so fast mode fills its lanes with several
trials at once (the sampler's and the storage's cost is paid once per batch). An MPC's runs go
through ``ddmr.analysis.mpc_batch.simulate_mpc_batch`` instead (``run_batch``): IPOPT in the
Python loop, shared out over processes, the metrics ``ddmr run`` gives.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ddmr.errors import UserError
from ddmr.sim.batch import ALL_METRICS as METRIC_NAMES  # the drive metrics too
from ddmr.sim.batch import BatchResult, simulate_batch
from ddmr.studies.tune.mpc_runs import mpc_batch
from ddmr.studies.tune.plan import WHEEL_PAIRS, CVAR_ALPHA, TunePlan

__all__ = ["Evaluation", "evaluate", "aggregate", "metric_columns", "run_batch"]


@dataclass(frozen=True)
class Evaluation:
    """Aggregated values of a batch of trials (rows) and the time spent in the kernel [s]."""

    objectives: np.ndarray   # (trials, objectives), NaN where any run diverged
    constraints: np.ndarray  # (trials, constraints): violation, ≤ 0 when satisfied
    diverged: np.ndarray     # (trials,) runs that diverged
    metrics: np.ndarray      # (trials, runs, len(METRIC_NAMES)) every run's metrics
    kernel_s: float


def metric_columns(metrics: np.ndarray, name: str) -> np.ndarray:
    """One objective metric over the last axis of ``metrics``; a wheel pair (``peak_tau``) is
    the larger of its right and left values."""
    if name in WHEEL_PAIRS:
        r, left = WHEEL_PAIRS[name]
        return np.maximum(metrics[..., METRIC_NAMES.index(r)],
                          metrics[..., METRIC_NAMES.index(left)])
    return metrics[..., METRIC_NAMES.index(name)]


def aggregate(values: np.ndarray, how: str) -> np.ndarray:
    """Aggregate over the last axis: "mean", "worst" (the maximum) or "cvar" (the mean of the
    worst ⌈α n⌉ values, α = ``CVAR_ALPHA``)."""
    if how == "mean":
        return values.mean(axis=-1)
    if how == "worst":
        return values.max(axis=-1)
    n = values.shape[-1]
    k = max(1, int(np.ceil(CVAR_ALPHA * n)))
    return np.sort(values, axis=-1)[..., n - k:].mean(axis=-1)


def run_batch(scenario, variations: Sequence[dict[str, Any]], *,
              threads: int | None = None) -> BatchResult:
    """The metrics of every variation of ``scenario``: fast mode on ``threads`` threads, or for
    an MPC the Python loop on ``threads`` processes (``ddmr.studies.tune.mpc_runs``)."""
    if getattr(scenario.controller, "type", None) == "mpc":
        return mpc_batch(scenario, variations, threads=threads)
    return simulate_batch(scenario, variations, mode="fast", workers=threads)


def _variations(plan: TunePlan, gain_sets: Sequence[dict[str, Any]],
                samples: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**gains, **sample} for gains in gain_sets for sample in samples]


def _check_drive_metrics(plan: TunePlan, names: Sequence[str], scenario: str) -> None:
    """A drive metric (``peak_current``) as an objective or constraint needs limits or motors."""
    wanted = set(plan.objectives) | {c.metric for c in plan.constraints}
    missing = sorted(n for n in wanted
                     if any(part not in names for part in WHEEL_PAIRS.get(n, (n,))))
    if missing:
        raise UserError(f"{', '.join(missing)}: scenario {scenario!r} has no [actuators] or "
                        f"[limits] to measure it (add them, or choose another metric)")


def evaluate(plan: TunePlan, gain_sets: Sequence[dict[str, Any]], *, threads: int | None = None,
             samples: Sequence[int] | None = None) -> Evaluation:
    """Run every gain set (scenario key -> value) on every scenario × robust sample (indices
    ``samples``, default the search's ``range(plan.samples)``)."""
    idx = range(plan.samples) if samples is None else samples
    drawn = [plan.sample(j) for j in idx]
    n_t, n_s = len(gain_sets), len(drawn)
    parts = []
    kernel_s = 0.0
    for scenario in plan.scenarios:
        start = time.perf_counter()
        batch = run_batch(scenario, _variations(plan, gain_sets, drawn), threads=threads)
        kernel_s += time.perf_counter() - start
        m = np.full((batch.metrics.shape[0], len(METRIC_NAMES)), np.nan)
        m[:, :batch.metrics.shape[1]] = batch.metrics
        m[batch.diverged] = np.nan
        _check_drive_metrics(plan, batch.metric_names, scenario.name)
        parts.append(m.reshape(n_t, n_s, -1))
    metrics = np.concatenate(parts, axis=1)
    diverged = np.isnan(metrics[..., METRIC_NAMES.index("duration")]).sum(axis=1)
    objectives = np.stack([aggregate(metric_columns(metrics, o), plan.aggregate)
                           for o in plan.objectives], axis=-1)
    constraints = np.stack([[c.violation(w) for w in metric_columns(metrics, c.metric).max(1)]
                            for c in plan.constraints], axis=-1) if plan.constraints else (
        np.zeros((n_t, 0)))
    return Evaluation(objectives, constraints, diverged, metrics, kernel_s)
