"""`ddmr tune` against the kernel alone, in one process: runs/s of a search (sampler, SQLite
storage, heartbeats, aggregation included) over runs/s of `simulate_batch(mode="fast")` on the
very same runs, and the trial overhead (batch wall time not in the kernel) over kernel time.
Medians of ``repeats`` alternated repetitions.

    python benchmarks/bench_tune.py [--repeats 3] [--trials 24] [--samples 32]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time


def _case(trials: int, samples: int):
    import ddmr
    from ddmr.studies.tune import make_plan

    sc = ddmr.load_scenario("thesis-circle")
    return make_plan("thesis", [sc], objectives="final_position_error,energy",
                     constraints=["peak_tau_after_first<=50"], robust=["initial.x=-0.2:0.2",
                                                                        "robot.m_c=5:7"],
                     samples=samples, seed=0)


def _tune_once(plan, trials: int, batch: int):
    from ddmr.studies.tune import open_study, run_search

    with tempfile.TemporaryDirectory() as d:
        url = f"sqlite:///{d}/study.db"
        start = time.perf_counter()
        stats = run_search(plan, url, trials, heartbeat=10.0, batch=batch)
        wall = time.perf_counter() - start
        gains = [t.params for t in open_study(plan, url, heartbeat=10.0,
                                               population=batch).trials]
    return wall, stats, gains


def _kernel_once(plan, gains, batch: int) -> float:
    from ddmr.sim.batch import simulate_batch

    drawn = [plan.sample(j) for j in range(plan.samples)]
    start = time.perf_counter()
    for i in range(0, len(gains), batch):
        variations = [{**g, **s} for g in gains[i:i + batch] for s in drawn]
        simulate_batch(plan.scenarios[0], variations, mode="fast")
    return time.perf_counter() - start


def run(repeats: int = 3, trials: int = 24, samples: int = 32, batch: int = 8) -> dict:
    plan = _case(trials, samples)
    _tune_once(plan, batch, batch)  # compile and warm up
    tune_s, kernel_s, overhead = [], [], []
    for _ in range(repeats):
        wall, stats, gains = _tune_once(plan, trials, batch)
        tune_s.append(wall)
        kernel_s.append(_kernel_once(plan, gains, batch))
        overhead.append((stats.batch_s - stats.kernel_s) / stats.kernel_s)
    runs = trials * plan.runs_per_trial
    t, k = statistics.median(tune_s), statistics.median(kernel_s)
    return {"runs": runs, "tune_median_s": t, "kernel_median_s": k,
            "tune_runs_per_s": runs / t, "kernel_runs_per_s": runs / k,
            "throughput_ratio": k / t, "overhead_median": statistics.median(overhead),
            "gains": len(plan.params)}


def render(r: dict) -> list[str]:
    return ["## Tuning (thesis, thesis-circle 10 s runs, fast mode, all cores)", "",
            "| runs | tune runs/s | simulate_batch runs/s | ratio (≥ 0.8) | overhead (≤ 20 %) |",
            "|---|---|---|---|---|",
            f"| {r['runs']} | {r['tune_runs_per_s']:.0f} | {r['kernel_runs_per_s']:.0f} | "
            f"{r['throughput_ratio']:.2f} | {100 * r['overhead_median']:.1f} % |"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--trials", type=int, default=24)
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--batch", type=int, default=8)
    a = parser.parse_args()
    result = run(a.repeats, a.trials, a.samples, a.batch)
    print("\n".join(render(result)))
    print(result)
