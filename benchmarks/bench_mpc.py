"""The MPC's cost per solve (docs/mpc.md, docs/performance.md): the thesis circle for 5 s with
the default 50 ms period, 100 solves per run, at several horizons N, with CasADi's functions
interpreted (its virtual machine, the default) and compiled by its JIT through the system C
compiler (``controller.jit = true``). Reports the median and worst solve time and IPOPT's
iterations per solve, and the largest horizon whose median and whose worst solve fit a 10 ms
period. A section of ``benchmarks/run_all.py`` (``--only mpc``), which writes it into
docs/performance.md.

    python benchmarks/bench_mpc.py [--quick]
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

HORIZONS = (5, 10, 20, 40)
BUDGET_S = 0.010  # the control period a solve must fit


def _case(horizon: int, jit: bool) -> dict:
    from ddmr import load_scenario, simulate

    sc = load_scenario("thesis-circle", ["controller.type='mpc'", f"controller.horizon={horizon}",
                                         f"controller.jit={str(jit).lower()}", "sim.t_final=5"])
    start = time.perf_counter()
    result = simulate(sc)
    wall = time.perf_counter() - start
    solve = result.signal("mpc_solve_time")
    iters = result.signal("mpc_iterations")
    solve, iters = solve[np.isfinite(solve)], iters[np.isfinite(iters)]
    return {"horizon": horizon, "jit": jit, "solves": int(solve.size),
            "median_s": float(np.median(solve)), "worst_s": float(np.max(solve)),
            "median_iterations": float(np.median(iters)), "run_wall_s": wall}


def _fits(rows: list[dict], jit: bool, key: str) -> int | None:
    ok = [r["horizon"] for r in rows if r["jit"] == jit and r[key] <= BUDGET_S]
    return max(ok) if ok else None


def run(repeats: int = 1, quick: bool = False) -> dict:
    """One run per case (``repeats`` is run_all's and unused: each run is 100 solves)."""
    horizons = HORIZONS[:2] if quick else HORIZONS
    rows = [_case(n, jit) for n in horizons for jit in (False, True)]
    return {"rows": rows,
            "fits_10ms": {("jit" if jit else "interpreted"): {
                "median": _fits(rows, jit, "median_s"), "worst": _fits(rows, jit, "worst_s")}
                for jit in (False, True)}}


def _ms(x: float) -> str:
    return f"{1e3 * x:.1f} ms"


def render(res: dict) -> list[str]:
    rows = {(r["horizon"], r["jit"]): r for r in res["rows"]}
    lines = ["## The MPC's solves", "",
             "`python benchmarks/bench_mpc.py`: the MPC baseline (docs/mpc.md) on the thesis circle "
             "for 5 s at its default 50 ms period (100 solves per run), with CasADi's functions "
             "interpreted (its virtual machine, the default) and compiled (`controller.jit = true`: "
             "CasADi writes the problem's functions as C and the system compiler builds them when "
             "the run starts). One run per case; the compile time is the compiled run's wall time "
             "less its solves.", "",
             "| horizon N | median solve | worst solve | median, JIT | worst, JIT | IPOPT iterations "
             "(median) | JIT compile at the start |", "|---|---|---|---|---|---|---|"]
    for n in sorted({r["horizon"] for r in res["rows"]}):
        vm, jit = rows[(n, False)], rows[(n, True)]
        compile_s = jit["run_wall_s"] - jit["solves"] * jit["median_s"]
        lines.append(f"| {n} | {_ms(vm['median_s'])} | {_ms(vm['worst_s'])} | "
                     f"{_ms(jit['median_s'])} | {_ms(jit['worst_s'])} | "
                     f"{vm['median_iterations']:.0f} | {compile_s:.0f} s |")
    fits = res["fits_10ms"]

    def largest(v):
        return f"N = {v}" if v is not None else "no horizon measured"

    lines += ["", f"The largest horizon whose solves fit a 10 ms period: interpreted, "
              f"{largest(fits['interpreted']['median'])} for the median and "
              f"{largest(fits['interpreted']['worst'])} for the worst; compiled, "
              f"{largest(fits['jit']['median'])} and {largest(fits['jit']['worst'])}. One control "
              f"step of the thesis cascade costs 0.5–1.1 µs here (docs/mpc.md).", ""]
    return lines


if __name__ == "__main__":
    result = run(quick="--quick" in sys.argv)
    for r in result["rows"]:
        print(f"N = {r['horizon']:3d} {'jit' if r['jit'] else 'vm ':3s}: median "
              f"{1e3 * r['median_s']:.2f} ms, worst {1e3 * r['worst_s']:.2f} ms, "
              f"{r['median_iterations']:.0f} iterations, run {r['run_wall_s']:.1f} s")
    print(json.dumps(result["fits_10ms"], indent=2))
