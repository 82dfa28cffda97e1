"""Fast mode: the loop compiled with many lanes, vectorised by LLVM (``ddmr.kernel.loop``,
``ddmr.kernel.mvec``). libmvec's accuracy, fast mode equal to exact mode bit for bit for every
law, and results that depend neither on the other runs of a batch nor on the thread count."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from numba import njit

from ddmr.config import load_scenario
from ddmr.config.registry import controller_config
from ddmr.kernel import mvec
from ddmr.sim.batch import FAST_LANES, MIN_LANE_RUNS, simulate_batch

SHORT = ["sim.t_final=2.0"]


# --- libmvec -----------------------------------------------------------------------------------

@njit
def _apply(name_id, x, y):
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        if name_id == 0:
            out[i] = mvec.sin(x[i])
        elif name_id == 1:
            out[i] = mvec.cos(x[i])
        elif name_id == 2:
            out[i] = mvec.exp(x[i])
        elif name_id == 3:
            out[i] = mvec.log(x[i])
        elif name_id == 4:
            out[i] = mvec.tanh(x[i])
        else:
            out[i] = mvec.pow(x[i], y[i])
    return out


def _ulps(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.where(a == b, 0.0, np.abs(a - b) / np.spacing(np.maximum(np.abs(a), np.abs(b))))


@pytest.mark.parametrize("name_id, reference, low, high", [
    (0, np.sin, -10.0, 10.0), (1, np.cos, -10.0, 10.0), (2, np.exp, -60.0, 3.0),
    (3, np.log, 1e-12, 1e3), (4, np.tanh, 0.0, 40.0), (5, np.power, 0.0, 50.0)])
def test_vector_functions_within_4_ulp(name_id, reference, low, high):
    rng = np.random.default_rng(name_id)
    x = rng.uniform(low, high, 256)
    y = rng.uniform(0.0, 2.0, 256)
    got = _apply(name_id, x, y)
    want = reference(x, y) if name_id == 5 else reference(x)
    assert _ulps(got, want).max() <= 4.0


def test_vector_functions_at_the_kernels_edge_values():
    # exp(−inf) = 0 (u^g at u = 0), log 0 = −inf, 0^δ = 0, tanh of the clamp 40 = 1
    assert _apply(2, np.array([-math.inf]), np.zeros(1))[0] == 0.0
    assert _apply(3, np.zeros(1), np.zeros(1))[0] == -math.inf
    assert _apply(5, np.zeros(1), np.array([0.6]))[0] == 0.0
    assert _apply(4, np.array([40.0]), np.zeros(1))[0] == 1.0


def test_packed_calls_equal_single_calls():
    """``each_exp`` & co. in a single run pack values into one libmvec call; lane by lane they
    call it once per value: the same bits (libmvec's lanes are independent)."""
    @njit
    def both(values):
        return (mvec.each_exp(mvec.PACKED, values), mvec.each_exp(mvec.LANEWISE, values),
                mvec.each_pow(mvec.PACKED, values, values), mvec.each_pow(mvec.LANEWISE, values,
                                                                            values))
    values = (0.1, -2.0, 3.5, 1e-300, 0.0, 7.0)
    e_p, e_l, p_p, p_l = both(values)
    assert e_p == e_l and p_p == p_l
    np.testing.assert_allclose(e_p, np.exp(values), rtol=1e-15)
    np.testing.assert_allclose(p_p, np.power(values, values), rtol=1e-15)


# --- fast mode against exact mode --------------------------------------------------------------

def _variations(n, seed):
    rng = np.random.default_rng(seed)
    return [{"initial.x": float(rng.uniform(-1.0, 2.0)), "initial.y": float(rng.uniform(-1.0, 2.0)),
             "initial.theta": float(rng.uniform(-3.0, 3.0)),
             "robot.m_c": float(rng.uniform(5.0, 7.5)), "robot.a": float(rng.uniform(0.0, 0.2)),
             "seed": np.random.SeedSequence(7, spawn_key=(i,))} for i in range(n)]


def _assert_identical(fast, exact):
    np.testing.assert_array_equal(fast.rows, exact.rows)
    np.testing.assert_array_equal(fast.bad_signal, exact.bad_signal)
    np.testing.assert_array_equal(fast.metrics, exact.metrics)  # NaN where NaN, else bitwise
    np.testing.assert_array_equal(fast.final, exact.final)


@pytest.mark.parametrize("scenario, extra", [
    ("thesis-circle", []),
    ("thesis-circle-omega2", []),
    ("thesis-disturbed", []),
    ("thesis-circle", ["controller.inner.variant=thesis-literal"]),
    ("thesis-circle", ["controller.torque_limit=150.0", "controller.model.m_c=7.2"]),
], ids=["circle", "omega2", "disturbed", "thesis-literal", "saturated-mismatched"])
def test_fast_mode_equals_exact_mode(scenario, extra):
    """Full 10 s runs from random starts with random robots, including runs that chatter hard and
    runs that lose the reference under saturation: bit for bit."""
    sc = load_scenario(scenario, extra)
    variations = _variations(32, seed=11)
    exact = simulate_batch(sc, variations, workers=2)
    fast = simulate_batch(sc, variations, mode="fast", workers=2)
    assert fast.lane_runs == 32  # the 32 runs (and 32 padding lanes) took the lanes
    _assert_identical(fast, exact)


# every law at least once, each pairing under the disturbances of Table 5.4
EVERY_LAW = ["kanayama+pid", "smc+smc", "gftsm-any+tsmc", "thesis-gftsm+ntsmc",
             "kanayama+gft-exp", "smc+super-twisting", "gftsm-any+backstepping",
             "kanayama+computed-torque", "smc+smc-sign"]


@pytest.mark.parametrize("name", EVERY_LAW)
def test_every_law_runs_in_fast_mode_bit_for_bit(name):
    sc = load_scenario("thesis-disturbed", SHORT + ["controller.torque_limit=60.0"])
    sc = sc.model_copy(update={"controller": controller_config(name, torque_limit=60.0)})
    variations = _variations(MIN_LANE_RUNS + 1, seed=5)
    exact = simulate_batch(sc, variations, workers=1)
    fast = simulate_batch(sc, variations, mode="fast", workers=1)
    assert fast.lane_runs == len(variations)
    _assert_identical(fast, exact)


def test_fast_turns_take_the_exact_rk4_step():
    """A spinning start with one RK4 substep per period makes the angle-addition shift
    h θ̇ / 2 exceed SERIES_SHIFT_LIMIT: those lane steps are redone with the exact step."""
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5", "sim.substeps=1",
                                         "initial.phi_r_dot=400", "initial.phi_l_dot=-400"])
    assert 0.5 * sc.sim.control_period * sc.robot.r * 800.0 / (2 * sc.robot.D) > 0.01
    exact = simulate_batch(sc, MIN_LANE_RUNS, workers=1)
    fast = simulate_batch(sc, MIN_LANE_RUNS, mode="fast", workers=1)
    assert fast.lane_runs == MIN_LANE_RUNS
    _assert_identical(fast, exact)


def test_a_runs_fast_numbers_do_not_depend_on_its_batch_or_threads():
    sc = load_scenario("thesis-disturbed", SHORT + ["disturbance.external.t_on_right=0.5"])
    variations = _variations(FAST_LANES + 5, seed=3)  # two lane groups, the second padded
    together = simulate_batch(sc, variations, mode="fast", workers=2)
    serial = simulate_batch(sc, variations, mode="fast", workers=1)
    np.testing.assert_array_equal(together.metrics, serial.metrics)
    order = np.random.default_rng(0).permutation(len(variations))
    shuffled = simulate_batch(sc, [variations[j] for j in order], mode="fast", workers=2)
    np.testing.assert_array_equal(shuffled.metrics, together.metrics[order])
    for j in (0, FAST_LANES + 4):  # alone, a run takes the exact loop: the same numbers
        alone = simulate_batch(sc, [variations[j]], mode="fast", workers=1)
        assert alone.lane_runs == 0
        np.testing.assert_array_equal(alone.metrics[0], together.metrics[j])


def test_mixed_batch_keeps_order_and_groups_by_controller_and_reference():
    sc = load_scenario("thesis-circle", SHORT)
    other = controller_config("kanayama+pid").model_dump(mode="python")
    variations = [{}, {"controller": other}, {"initial.x": 0.3}, {"reference.omega": 2.0}]
    exact = simulate_batch(sc, variations, workers=2)
    fast = simulate_batch(sc, variations, mode="fast", workers=2)
    _assert_identical(fast, exact)
    assert fast.lane_runs == 0  # groups this small take the exact loop (same numbers, faster)
    many = [{"initial.x": 0.01 * i} for i in range(MIN_LANE_RUNS)] + variations
    fast = simulate_batch(sc, many, mode="fast", workers=2)
    np.testing.assert_array_equal(fast.metrics, simulate_batch(sc, many, workers=2).metrics)
    # the runs at Ω = 1 with the thesis controller share a lane group; the others took the loop
    assert fast.lane_runs == MIN_LANE_RUNS + 2


def test_diverging_lanes_stop_like_exact_mode():
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5"])
    variations = [{"initial.phi_r_dot": 2e10}, {}, {"initial.phi_l_dot": 9e9}] * 4
    with np.errstate(all="ignore"):
        exact = simulate_batch(sc, variations, workers=1)
        fast = simulate_batch(sc, variations, mode="fast", workers=1)
    assert exact.diverged.tolist() == [True, False, True] * 4
    _assert_identical(fast, exact)
    # the clockwise circle, which the thesis law cannot follow, diverges at the same sample
    cw = load_scenario("thesis-circle", ["reference.omega=-1.0"])
    exact = simulate_batch(cw, MIN_LANE_RUNS, workers=2)
    fast = simulate_batch(cw, MIN_LANE_RUNS, mode="fast", workers=2)
    assert exact.diverged.all() and np.all(exact.rows > 9000)
    _assert_identical(fast, exact)
    assert fast.lane_runs == MIN_LANE_RUNS


def test_without_libmvec_fast_mode_is_still_exact(tmp_path):
    """Code compiled for another CPU (``NUMBA_CPU_NAME``) cannot assume libmvec's vector ABI: the
    laws then take libm's values on both paths, and fast mode still equals exact mode."""
    script = textwrap.dedent("""
        import numpy as np
        from ddmr.config import load_scenario
        from ddmr.kernel import mvec
        from ddmr.sim.batch import MIN_LANE_RUNS, simulate_batch
        assert mvec.WIDTH == 1, mvec.WIDTH
        sc = load_scenario("thesis-disturbed", ["sim.t_final=0.3"])
        v = [{"initial.x": 0.05 * i} for i in range(MIN_LANE_RUNS)]
        e = simulate_batch(sc, v, workers=1)
        f = simulate_batch(sc, v, mode="fast", workers=1)
        assert f.lane_runs == MIN_LANE_RUNS
        assert np.array_equal(e.metrics, f.metrics, equal_nan=True)
        print("ok")
    """)
    env = dict(os.environ, NUMBA_CPU_NAME="generic", NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "ok"
