"""The Gymnasium environments against the batch kernel and a bare control period, as ratios
measured in one process (medians of several runs): ``python benchmarks/bench_gym.py``.

* vector: 256 ideal robots of ``thesis-circle`` in ``TrackingResidualVectorEnv`` (the same
  controller as the batch, zero residual) vs ``simulate_batch(mode="fast")`` on the same 256
  robots, in robot-steps per second (runs × control periods);
* single: ``TrackingEnv.step`` per second, and its cost over one control period of the
  compiled single-run loop (``simulate`` with metrics only, divided by its periods).
"""

from __future__ import annotations

import json
import statistics
import time

import numpy as np


def _median_s(fn, repeats: int) -> float:
    fn()  # compile, warm caches
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _vector(n: int, steps: int, residual: bool):
    import ddmr.gym as dgym

    cls = dgym.TrackingResidualVectorEnv if residual else dgym.TrackingVectorEnv
    env = cls(n, "thesis-circle")
    zero = np.zeros((n, 2))

    def go():
        env.reset(seed=0)
        for _ in range(steps):
            env.step(zero)
    return go


def _single(steps: int, residual: bool):
    import ddmr.gym as dgym

    env = (dgym.TrackingResidualEnv if residual else dgym.TrackingEnv)("thesis-circle")
    zero = np.zeros(2)

    def go():
        env.reset(seed=0)
        for _ in range(steps):
            env.step(zero)
    return go


def run(repeats: int = 5) -> dict:
    from ddmr import load_scenario, simulate, simulate_batch

    scenario = load_scenario("thesis-circle")
    n, periods = 256, scenario.sim.n_steps
    variations = [{"initial.x": 0.001 * i} for i in range(n)]
    batch_s = _median_s(lambda: simulate_batch(scenario, variations, mode="fast"), repeats)
    vec_steps = 2000
    out = {"batch_robot_steps_per_s": n * periods / batch_s}
    for residual in (True, False):
        key = "residual" if residual else "tracking"
        vec_s = _median_s(_vector(n, vec_steps, residual), repeats)
        out[f"vector_{key}_robot_steps_per_s"] = n * vec_steps / vec_s
        single_s = _median_s(_single(vec_steps, residual), repeats)
        out[f"single_{key}_steps_per_s"] = vec_steps / single_s
    period_s = _median_s(lambda: simulate(scenario, record=None), repeats) / periods
    out["bare_period_s"] = period_s
    out["vector_over_batch"] = out["vector_residual_robot_steps_per_s"] / out[
        "batch_robot_steps_per_s"]
    out["single_step_over_bare_period"] = 1.0 / out["single_residual_steps_per_s"] / period_s
    return out


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
