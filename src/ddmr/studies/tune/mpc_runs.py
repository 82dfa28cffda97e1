"""A tuning batch of MPC runs (docs/mpc.md): the Python loop of
``ddmr.analysis.mpc_batch.simulate_mpc_batch``, its runs shared out over worker processes.

An MPC has no fast mode and IPOPT holds one core per run, so the batch's runs are split into
``jobs`` contiguous chunks, one per process of a ``worker_pool`` (forked: CasADi and the
kernels already loaded). Each run builds its own solver and its own disturbance from its
variation's seed, so the metrics are those of the serial loop, bit for bit, in the same order,
whatever ``jobs`` is (tested). MPC runs record no drive channels: ``metric_names`` leaves the
drive metrics out, as ``simulate_batch`` does for a run without limits or motors.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ddmr.sim.batch import METRIC_NAMES as BASE_METRICS  # without the drive metrics
from ddmr.sim.batch import BatchResult

__all__ = ["mpc_batch", "mpc_jobs"]

_NOTE = ("controller type 'mpc': its tuning runs go through the Python loop (IPOPT), one run "
         "per process at a time, no fast mode (docs/mpc.md)")


def mpc_jobs(threads: int | None, runs: int) -> int:
    """Processes for ``runs`` MPC runs: ``threads`` (None: every CPU this process may use),
    at most one per run."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(runs, (cpus or 1) if threads is None else int(threads)))


_said: list[bool] = []  # whether this process has said _NOTE (the warnings module's own
# once-per-location registry is reset by every catch_warnings, which Optuna uses)


def _note_once() -> None:
    if not _said:
        _said.append(True)
        warnings.warn(_NOTE, RuntimeWarning, stacklevel=3)


def _chunk(scenario: Any, variations: Sequence[Mapping[str, Any]]) -> BatchResult:
    """Runs of the Python loop, without its warning (``_NOTE`` says it, once)."""
    from ddmr.analysis.mpc_batch import simulate_mpc_batch

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate_mpc_batch(scenario, variations, mode="exact")


def _joined(parts: list[BatchResult]) -> BatchResult:
    first = parts[0]
    return replace(first, metrics=np.concatenate([p.metrics for p in parts]),
                   rows=np.concatenate([p.rows for p in parts]),
                   bad_signal=np.concatenate([p.bad_signal for p in parts]),
                   final=np.concatenate([p.final for p in parts]),
                   seed_spawn_keys=[k for p in parts for k in p.seed_spawn_keys])


def mpc_batch(scenario: Any, variations: Sequence[Mapping[str, Any]], *,
              threads: int | None = None) -> BatchResult:
    """Every variation of ``scenario`` (an MPC's) on ``mpc_jobs(threads, …)`` processes."""
    from ddmr.studies.processes import worker_pool

    variations = list(variations)
    jobs = mpc_jobs(threads, len(variations))
    _note_once()
    if jobs == 1:
        batch = _chunk(scenario, variations)
    else:
        edges = np.linspace(0, len(variations), jobs + 1).round().astype(int)
        chunks = [variations[a:b] for a, b in zip(edges[:-1], edges[1:])]
        with worker_pool(jobs) as pool:
            batch = _joined(list(pool.map(_chunk, [scenario] * jobs, chunks)))
    return replace(batch, metric_names=BASE_METRICS,
                   metrics=batch.metrics[:, :len(BASE_METRICS)])
