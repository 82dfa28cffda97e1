"""Actuators (docs/actuators.md): a single run with the DC motors and drivers against the ideal
run, alternated in one process; and, with every part off, the kernel's instruction count under
``valgrind --tool=callgrind`` against another checkout (the branch point).

    python benchmarks/bench_actuators.py                 # the time ratio
    python benchmarks/bench_actuators.py --callgrind DIR # instructions here and in checkout DIR

The instruction count of N runs is the count of a process running N + 1 runs less that of a
process running 1 (imports and the first call cancel out); callgrind repeats exactly.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
MOTOR = ["actuators.motor.inductance=1e-3", "actuators.driver.current_limit=20.0"]


def run(repeats: int, quick: bool) -> dict:
    from common import alternate, median

    from ddmr import load_scenario, simulate

    ideal = load_scenario("thesis-circle")
    motor = load_scenario("thesis-circle", MOTOR)
    simulate(motor)  # compile outside the timing
    off, on = alternate(lambda: simulate(ideal), lambda: simulate(motor), 5 if quick else 25)
    return {"motor_vs_ideal": {"ideal_median_s": median(off), "motor_median_s": median(on),
                               "ratio": median(on) / median(off)}}


def _child(n: int) -> None:
    from ddmr import load_scenario, simulate

    sc = load_scenario("thesis-circle")
    for _ in range(n):
        simulate(sc, record=None)


def _instructions(tree: Path, n: int) -> int:
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "PYTHONHASHSEED": "0",
           "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
                           sys.executable, __file__, "--child", str(n)],
                          env=env, capture_output=True, text=True, check=True)
    return int(re.search(r"Collected : (\d+)", proc.stderr).group(1))


def callgrind(base: Path, runs: int = 2) -> dict:
    """Instructions of ``runs`` ideal thesis-circle runs (metrics only) here and in ``base``."""
    out = {}
    for label, tree in (("here", HERE.parent), ("base", base)):
        subprocess.run([sys.executable, __file__, "--child", "1"], check=True,
                       env={**os.environ, "PYTHONPATH": str(tree / "src")})  # compile first
        out[label] = _instructions(tree, runs + 1) - _instructions(tree, 1)
    out["growth"] = out["here"] / out["base"] - 1.0
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    if sys.argv[1:2] == ["--child"]:
        _child(int(sys.argv[2]))
    elif sys.argv[1:2] == ["--callgrind"]:
        print(json.dumps(callgrind(Path(sys.argv[2]).resolve()), indent=2))
    else:
        print(json.dumps(run(5, quick="--quick" in sys.argv), indent=2))
