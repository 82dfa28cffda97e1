"""Batches: `simulate_batch` throughput by size and mode (all cores, metrics only), and the
memory a metrics-only batch keeps per run."""

from __future__ import annotations

import tracemalloc

from common import timed


def run(repeats: int, quick: bool) -> dict:
    from ddmr import load_scenario, simulate_batch

    out = {}
    sizes = (1, 100, 1000) if quick else (1, 100, 1000, 10000)
    for name in ("thesis-circle", "thesis-disturbed"):
        sc = load_scenario(name)
        for mode in ("exact", "fast"):
            for n in sizes:
                if name == "thesis-disturbed" and n not in (1000,):
                    continue
                variations = [{"initial.x": 0.001 * i, "seed": i} for i in range(n)]
                reps = 1 if n >= 10000 else repeats
                t = timed(lambda: simulate_batch(sc, variations, mode=mode), reps)
                t.update(runs=n, runs_per_s=n / t["median_s"], cpu_per_run_s=t["cpu_median_s"] / n)
                if n == 1000:
                    tracemalloc.start()
                    simulate_batch(sc, variations, mode=mode)
                    t["tracemalloc_peak_per_run_B"] = tracemalloc.get_traced_memory()[1] / n
                    tracemalloc.stop()
                out[f"{name} {mode} N={n}"] = t
    return out


def render(r: dict) -> list[str]:
    lines = ["## Batches (10 s runs, metrics only, all cores)", "",
             "| case | timed runs | median wall | runs/s | CPU per run | tracemalloc peak per run |",
             "|---|---|---|---|---|---|"]
    for key, v in r.items():
        peak = v.get("tracemalloc_peak_per_run_B")
        lines.append(f"| `{key}` | {v['n']} | {v['median_s']:.3g} s | {v['runs_per_s']:.0f} | "
                     f"{v['cpu_per_run_s'] * 1e3:.2f} ms | "
                     f"{'' if peak is None else f'{peak:.0f} B'} |")
    return lines + [""]
