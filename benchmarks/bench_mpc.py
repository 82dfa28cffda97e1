"""The MPC's cost per solve (docs/mpc.md, docs/performance.md): the thesis circle for 5 s with
the default 50 ms period, 100 solves per run, at several horizons N, with CasADi's functions
interpreted (its virtual machine, the default) and compiled by its JIT through the system C
compiler (``controller.jit = true``). Reports the median and worst solve time and IPOPT's
iterations per solve, and the largest horizon whose median and whose worst solve fit a 10 ms
period.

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


def run(horizons=HORIZONS) -> dict:
    rows = [_case(n, jit) for n in horizons for jit in (False, True)]
    return {"rows": rows,
            "fits_10ms": {("jit" if jit else "interpreted"): {
                "median": _fits(rows, jit, "median_s"), "worst": _fits(rows, jit, "worst_s")}
                for jit in (False, True)}}


if __name__ == "__main__":
    result = run((5, 10) if "--quick" in sys.argv else HORIZONS)
    for r in result["rows"]:
        print(f"N = {r['horizon']:3d} {'jit' if r['jit'] else 'vm ':3s}: median "
              f"{1e3 * r['median_s']:.2f} ms, worst {1e3 * r['worst_s']:.2f} ms, "
              f"{r['median_iterations']:.0f} iterations, run {r['run_wall_s']:.1f} s")
    print(json.dumps(result["fits_10ms"], indent=2))
