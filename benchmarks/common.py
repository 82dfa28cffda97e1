"""Shared helpers of the benchmarks: the machine, timing, alternation, child processes."""

from __future__ import annotations

import gc
import os
import platform
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

DDMR = [sys.executable, "-m", "ddmr"]


def machine() -> dict[str, str]:
    import numba

    model = "unknown"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    from ddmr.kernel import mvec

    return {"cpu": model, "cores": str(os.cpu_count()), "python": platform.python_version(),
            "numba": numba.__version__, "numpy": np.__version__,
            "numba_threads": str(numba.config.NUMBA_NUM_THREADS), "vector_math": mvec.BACKEND,
            "load_average_1_5_15": " ".join(f"{x:.2f}" for x in os.getloadavg())}


def cpu_seconds() -> float:
    """CPU seconds of this process (all threads) plus its finished child processes."""
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


def timed(fn, repeats: int, warmup: int = 1) -> dict[str, float]:
    """Median wall and CPU time of ``fn()`` over ``repeats`` calls after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    walls, cpus = [], []
    for _ in range(repeats):
        gc.collect()
        c0, w0 = cpu_seconds(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(cpu_seconds() - c0)
    return {"median_s": statistics.median(walls), "min_s": min(walls),
            "cpu_median_s": statistics.median(cpus), "n": repeats}


def alternate(a, b, rounds: int) -> tuple[list[float], list[float]]:
    """Wall times of ``a()`` and ``b()`` called alternately ``rounds`` times each (after one
    untimed call of each), so that both see the same state of the machine."""
    a()
    b()
    ta, tb = [], []
    for _ in range(rounds):
        gc.collect()
        t0 = time.perf_counter()
        a()
        ta.append(time.perf_counter() - t0)
        gc.collect()
        t0 = time.perf_counter()
        b()
        tb.append(time.perf_counter() - t0)
    return ta, tb


def run_timed(cmd: list[str], *, env: dict | None = None, cwd=None,
              timeout: float = 3600) -> dict:
    """Wall time, exit status and peak resident memory [kB] of a child process (GNU time)."""
    t0 = time.perf_counter()
    out = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], capture_output=True, text=True,
                         env=env, cwd=cwd, timeout=timeout)
    wall = time.perf_counter() - t0
    lines = out.stderr.strip().splitlines()
    rss = int(lines[-1]) if lines and lines[-1].isdigit() else -1
    return {"wall_s": wall, "returncode": out.returncode, "max_rss_kb": rss,
            "stdout": out.stdout[-2000:], "stderr": "\n".join(lines[:-1])[-2000:]}


def median(values):
    return statistics.median(values)
