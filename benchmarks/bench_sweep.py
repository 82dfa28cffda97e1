"""A 10,000-run sweep end to end (`ddmr sweep`, a child process, warm cache) against
`simulate_batch` in fast mode on the same runs in this process."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from common import DDMR, run_timed, timed

VARY = ("initial.x=-1:1", "initial.y=-1:1")


def _sweep_runs(n: int, seed: int):
    """The variations `ddmr sweep --seed seed --vary …` draws (ddmr.studies.sweep's plan)."""
    from ddmr import load_scenario
    from ddmr.studies.sweep import plan_from_options

    plan = plan_from_options(load_scenario("thesis-disturbed"), runs=n, seed=seed,
                             vary=VARY, grid=(), chunk_size=256, mode="fast")
    return plan.scenario, [plan.inputs(i) | {"seed": plan.seed_sequence(i)} for i in range(n)]


def run(repeats: int, quick: bool) -> dict:
    repeats = max(3, repeats) if not quick else 1
    from ddmr import simulate_batch

    n = 1000 if quick else 10000
    tmp = Path(tempfile.mkdtemp(prefix="ddmr-bench-sweep-"))
    try:
        args = [*DDMR, "sweep", "thesis-disturbed", "--runs", str(n), "--seed", "1",
                *[a for v in VARY for a in ("--vary", v)], "--no-progress"]
        run_timed(args[:5] + ["64"] + args[6:] + ["--out", str(tmp / "warm")])  # compile/load
        scenario, variations = _sweep_runs(n, 1)
        simulate_batch(scenario, variations[:256], mode="fast")  # load the loop here too
        sweeps, batches = [], []
        for k in range(repeats):  # alternated: both see the same state of the machine
            r = run_timed(args + ["--out", str(tmp / f"s{k}")])
            if r["returncode"] != 0:
                raise RuntimeError(r["stderr"])
            sweeps.append(r["wall_s"])
            batches.append(timed(lambda: simulate_batch(scenario, variations, mode="fast"), 1,
                                 warmup=0)["median_s"])
        batch = {"median_s": float(np.median(batches))}
        import pandas as pd

        table = pd.read_parquet(tmp / "s0" / "runs.parquet")
        direct = simulate_batch(scenario, variations, mode="fast")
        same = bool(np.array_equal(table["final_position_error"].to_numpy(),
                                   direct.metric("final_position_error"), equal_nan=True))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    sweep_s = float(np.median(sweeps))
    return {"runs": n, "sweep_median_s": sweep_s, "sweep_runs_per_s": n / sweep_s,
            "batch_median_s": batch["median_s"], "batch_runs_per_s": n / batch["median_s"],
            "ratio": batch["median_s"] / sweep_s, "same_numbers": same, "repeats": repeats}


def render(r: dict) -> list[str]:
    return ["## Sweeps", "",
            f"`ddmr sweep thesis-disturbed --runs {r['runs']} --seed 1 --vary initial.x=-1:1 "
            f"--vary initial.y=-1:1` end to end (a child process, warm cache, median of "
            f"{r['repeats']}): {r['sweep_median_s']:.2f} s, {r['sweep_runs_per_s']:.0f} runs/s. "
            f"`simulate_batch(mode=\"fast\")` on the same {r['runs']} runs in one process: "
            f"{r['batch_median_s']:.2f} s, {r['batch_runs_per_s']:.0f} runs/s. Sweep throughput "
            f"/ batch throughput: **{r['ratio']:.2f}** (target ≥ 0.9); the sweep's table equals "
            f"the batch's metrics: {'yes' if r['same_numbers'] else 'NO'}.", ""]
