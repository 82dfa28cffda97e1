"""The search loop: ask a batch of trials, run them in one kernel call per scenario, tell.

Several workers (processes here, or on other machines against one PostgreSQL study) run the
same loop; each stops when the study holds ``trials`` trials that are finished, failed by
divergence, running elsewhere or waiting for a retry. Ask-and-tell is sequential within a
worker, so with one worker the same seed gives the same sequence of trials.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import time
from dataclasses import dataclass, field

import numpy as np

from ddmr.errors import UserError
from ddmr.studies.tune.mirror import Asked, Mirror
from ddmr.studies.tune.objectives import evaluate
from ddmr.studies.tune.plan import Param, TunePlan
from ddmr.studies.tune.storage import Heartbeat, open_study

__all__ = ["SearchStats", "run_search", "work", "distributions", "batch_size"]

_COUNTED = ("COMPLETE", "RUNNING", "WAITING", "PRUNED")
_LANE_RUNS = 256  # runs per scenario a batch aims at: four of fast mode's 64-lane groups


@dataclass
class SearchStats:
    """What one worker did: trials told, runs, wall time of its batches and of their kernel
    calls [s]."""

    trials: int = 0
    runs: int = 0
    batch_s: float = 0.0
    kernel_s: float = 0.0
    batches: list[tuple[float, float]] = field(default_factory=list)  # (batch, kernel) [s]


def distributions(plan: TunePlan) -> dict:
    import optuna

    def dist(p: Param):
        if p.integer:
            return optuna.distributions.IntDistribution(int(np.ceil(p.low)), int(p.high),
                                                        log=p.log)
        return optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)

    return {p.key: dist(p) for p in plan.params}


def batch_size(plan: TunePlan) -> int:
    """Trials per kernel call: enough for ``_LANE_RUNS`` runs per scenario, at least 8."""
    return max(8, -(-_LANE_RUNS // plan.samples))


def _counted(study) -> tuple[int, int, int]:
    """(trials that count towards the budget, trials running in some worker, trials waiting
    for a retry), from one read of the study."""
    n = running = waiting = 0
    for t in study.get_trials(deepcopy=False):
        state = t.state.name
        running += state == "RUNNING"
        waiting += state == "WAITING"
        n += state in _COUNTED or (state == "FAIL" and "diverged" in t.user_attrs)
    return n, running, waiting


def _tell(mirror: Mirror, plan: TunePlan, asked: list[Asked], ev, worker: str) -> None:
    results = []
    for i, a in enumerate(asked):
        values = ev.objectives[i]
        failed = bool(ev.diverged[i]) or not bool(np.all(np.isfinite(values)))
        attrs = {"worker": worker}
        if failed:
            attrs["diverged"] = int(ev.diverged[i])
        constraints = {c.text: float(v) for c, v in zip(plan.constraints, ev.constraints[i])
                       if np.isfinite(v)}
        results.append((a, None if failed else [float(v) for v in values], attrs,
                        constraints))
    mirror.tell(results)


def work(plan: TunePlan, url: str, trials: int, *, threads: int | None, heartbeat: float,
         batch: int | None = None, progress=None, study=None) -> SearchStats:
    """One worker's loop until the study holds ``trials`` trials (module docstring); ``study``:
    the search's study already opened by this process (else opened here)."""
    import optuna

    batch = batch or batch_size(plan)
    if study is None:
        study = open_study(plan, url, heartbeat=heartbeat, population=batch)
    mirror = Mirror(study)
    dists = distributions(plan)
    worker = f"{socket.gethostname()}:{os.getpid()}"
    stats = SearchStats()
    while True:
        optuna.storages.fail_stale_trials(study)
        counted, running, waiting = _counted(study)
        n = min(batch, trials - counted + waiting)
        if n <= 0:
            if running == 0:
                return stats
            time.sleep(min(1.0, heartbeat))  # another worker's trials: done, or stale soon
            continue
        start = time.perf_counter()
        mirror.sync()
        asked = mirror.ask(n, dists)
        with Heartbeat(study, [a.trial_id for a in asked], heartbeat):
            ev = evaluate(plan, [a.params for a in asked], threads=threads)
            _tell(mirror, plan, asked, ev, worker)
        elapsed = time.perf_counter() - start
        stats.trials += n
        stats.runs += n * plan.runs_per_trial
        stats.batch_s += elapsed
        stats.kernel_s += ev.kernel_s
        stats.batches.append((elapsed, ev.kernel_s))
        if progress is not None:
            progress("tuning", min(counted + n, trials), trials)


def _worker_main(plan, url, trials, heartbeat, batch) -> None:
    work(plan, url, trials, threads=1, heartbeat=heartbeat, batch=batch)


def run_search(plan: TunePlan, url: str, trials: int, *, workers: int = 1,
               heartbeat: float = 10.0, batch: int | None = None,
               progress=None) -> SearchStats:
    """Run the search with ``workers`` local processes (1: in this process, on every thread;
    more: each process runs the serial kernel), then return this process's statistics."""
    if trials < 1:
        raise UserError(f"--trials must be at least 1, got {trials}")
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    if heartbeat <= 0:
        raise UserError(f"--heartbeat must be > 0 s, got {heartbeat}")
    study = open_study(plan, url, heartbeat=heartbeat, population=batch or batch_size(plan))
    if workers == 1:  # the study opened above (opening one costs ~0.1 s of schema checks)
        return work(plan, url, trials, threads=None, heartbeat=heartbeat, batch=batch,
                    progress=progress, study=study)
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_worker_main, args=(plan, url, trials, heartbeat, batch))
             for _ in range(workers)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    bad = [p.exitcode for p in procs if p.exitcode]
    if bad:
        raise UserError(f"--workers: {len(bad)} worker process(es) failed (exit {bad[0]})")
    return SearchStats()
