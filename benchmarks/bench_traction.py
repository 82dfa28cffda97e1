"""Wheel slip (docs/traction.md): a single run with the traction plant at the default stiffness
against the same run on the ideal (rolling) plant, alternated in one process; the ratio of the
medians must stay ≤ 2. Two pairs: the thesis circle (``thesis-circle-slip`` against
``thesis-circle``, the wheels sliding nearly throughout) and the TurtleBot3 Burger's
(``turtlebot3-burger-slip`` against ``turtlebot3-burger-circle``, motors and limits in both).
Also the fast-mode batch (lanes) against the exact loop on the same 256 slipping runs.

    python benchmarks/bench_traction.py [--quick]
"""

from __future__ import annotations

import json
import sys
import time

PAIRS = (("thesis-circle", "thesis-circle-slip"),
         ("turtlebot3-burger-circle", "turtlebot3-burger-slip"))


def _batch(repeats: int) -> dict:
    import numpy as np

    from common import median

    from ddmr import load_scenario
    from ddmr.sim.batch import simulate_batch

    sc = load_scenario("thesis-circle-slip")
    var = [{"initial.x": float(x)} for x in np.linspace(-1.0, 1.0, 256)]
    times = {"exact": [], "fast": []}
    simulate_batch(sc, var[:64], mode="fast")  # compile outside the timing
    simulate_batch(sc, var[:1], mode="exact")
    for _ in range(repeats):
        for mode in ("exact", "fast"):
            start = time.perf_counter()
            simulate_batch(sc, var, mode=mode)
            times[mode].append(time.perf_counter() - start)
    return {"runs": len(var), "exact_median_s": median(times["exact"]),
            "fast_median_s": median(times["fast"]),
            "exact_over_fast": median(times["exact"]) / median(times["fast"])}


def run(repeats: int) -> dict:
    from common import alternate, median

    from ddmr import load_scenario, simulate

    out = {}
    for ideal_name, slip_name in PAIRS:
        ideal, slip = load_scenario(ideal_name), load_scenario(slip_name)
        simulate(slip)  # compile outside the timing
        simulate(ideal)
        off, on = alternate(lambda: simulate(ideal), lambda: simulate(slip), repeats)
        out[slip_name] = {"ideal_median_s": median(off), "slip_median_s": median(on),
                          "ratio": median(on) / median(off)}
    out["batch"] = _batch(3 if repeats < 25 else 5)
    return out


if __name__ == "__main__":
    result = run(5 if "--quick" in sys.argv else 25)
    print(json.dumps(result, indent=2))
    if any(r["ratio"] > 2.0 for name, r in result.items() if name != "batch"):
        sys.exit(1)
