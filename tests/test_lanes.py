"""Fast mode's SIMD lanes (ddmr.sim.lanes, ddmr.vecmath): the vector math library's accuracy,
agreement with exact mode within the stated tolerance, and results that do not depend on the
other runs of the batch or on the thread count."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from ddmr import vecmath
from ddmr.control.registry import controller_config
from ddmr.metrics import METRIC_NAMES
from ddmr.scenarios import load_scenario
from ddmr.sim.batch import FAST_TRACKING_LIMIT, simulate_batch, within_fast_tolerance
from ddmr.sim.lanes import LANES

SHORT = ["sim.t_final=2.0"]


# --- vecmath -----------------------------------------------------------------------------------

@njit(cache=True)
def _apply(name_id, x, y):
    n = x.shape[0]
    buf = np.empty(3 * n)
    buf[:n] = x
    buf[n:2 * n] = y
    if name_id == 0:
        vecmath.vsin(buf, 0, 2 * n, n)
    elif name_id == 1:
        vecmath.vcos(buf, 0, 2 * n, n)
    elif name_id == 2:
        vecmath.vexp(buf, 0, 2 * n, n)
    elif name_id == 3:
        vecmath.vlog(buf, 0, 2 * n, n)
    elif name_id == 4:
        vecmath.vtanh(buf, 0, 2 * n, n)
    else:
        vecmath.vpow(buf, 0, n, 2 * n, n)
    return buf[2 * n:]


def _ulps(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.where(a == b, 0.0, np.abs(a - b) / np.spacing(np.maximum(np.abs(a), np.abs(b))))


@pytest.mark.parametrize("name_id, reference, low, high", [
    (0, np.sin, -10.0, 10.0), (1, np.cos, -10.0, 10.0), (2, np.exp, -60.0, 3.0),
    (3, np.log, 1e-12, 1e3), (4, np.tanh, 0.0, 40.0), (5, np.power, 0.0, 50.0)])
def test_vector_functions_within_4_ulp(name_id, reference, low, high):
    rng = np.random.default_rng(name_id)
    n = 64 * vecmath.WIDTH
    x = rng.uniform(low, high, n)
    y = rng.uniform(0.0, 2.0, n)
    got = _apply(name_id, x, y)
    want = reference(x, y) if name_id == 5 else reference(x)
    assert _ulps(got, want).max() <= 4.0


@pytest.mark.parametrize("scalar_fn, reference", [
    (math.sin, np.sin), (math.exp, np.exp), (vecmath._log, np.log), (math.tanh, np.tanh)])
def test_scalar_fallback_without_libmvec(scalar_fn, reference):
    """What a machine without libmvec or AVX2 runs (WIDTH = 1): plain libm loops."""
    apply = vecmath._lanewise_unary(None, scalar_fn, width=1)
    x = np.linspace(0.0, 3.0, 13)
    buf = np.concatenate([x, np.zeros(13)])
    apply(buf, 0, 13, 13)
    with np.errstate(divide="ignore"):  # log 0 = −inf on both sides
        np.testing.assert_allclose(buf[13:], reference(x), rtol=1e-15, atol=0)


def test_vector_functions_at_the_kernels_edge_values():
    n = vecmath.WIDTH
    zeros = np.zeros(n)
    # exp(−inf) = 0 (u^g at u = 0), log 0 = −inf, 0^δ = 0, tanh of the clamp 40 = 1
    assert np.all(_apply(2, np.full(n, -math.inf), zeros) == 0.0)
    assert np.all(_apply(3, zeros, zeros) == -math.inf)
    assert np.all(_apply(5, zeros, np.full(n, 0.6)) == 0.0)
    assert np.all(_apply(4, np.full(n, 40.0), zeros) == 1.0)
    assert vecmath.padded_length(1) == vecmath.WIDTH and LANES % vecmath.WIDTH == 0


# --- fast mode against exact mode --------------------------------------------------------------

def _variations(n, seed):
    rng = np.random.default_rng(seed)
    return [{"initial.x": float(rng.uniform(-1.0, 2.0)), "initial.y": float(rng.uniform(-1.0, 2.0)),
             "initial.theta": float(rng.uniform(-3.0, 3.0)),
             "robot.m_c": float(rng.uniform(5.0, 7.5)), "robot.a": float(rng.uniform(0.0, 0.2)),
             "seed": np.random.SeedSequence(7, spawn_key=(i,))} for i in range(n)]


def _assert_within_tolerance(fast, exact):
    np.testing.assert_array_equal(fast.rows, exact.rows)
    np.testing.assert_array_equal(fast.bad_signal, exact.bad_signal)
    np.testing.assert_array_equal(np.isnan(fast.metrics), np.isnan(exact.metrics))
    # the stated tolerance holds for the runs that track; the others are lost in both modes
    lost = exact.metric("final_position_error") >= FAST_TRACKING_LIMIT
    np.testing.assert_array_equal(fast.metric("final_position_error") >= FAST_TRACKING_LIMIT, lost)
    ok = within_fast_tolerance(fast.metrics, exact.metrics)
    bad = [(i, METRIC_NAMES[j], fast.metrics[i, j], exact.metrics[i, j])
           for i, j in zip(*np.nonzero(~ok)) if not lost[i]]
    assert not bad, bad[:5]


@pytest.mark.parametrize("scenario, extra", [
    ("thesis-circle", []),
    ("thesis-circle-omega2", []),
    ("thesis-disturbed", []),
    ("thesis-circle", ["controller.inner.variant=thesis-literal"]),
    ("thesis-circle", ["controller.torque_limit=150.0", "controller.model.m_c=7.2"]),
], ids=["circle", "omega2", "disturbed", "thesis-literal", "saturated-mismatched"])
def test_fast_mode_agrees_with_exact_mode(scenario, extra):
    """Full 10 s runs from random starts with random robots: the sample that FAST_TOLERANCE is
    stated on (docs/performance.md lists the measured differences)."""
    sc = load_scenario(scenario, extra)
    variations = _variations(32, seed=11)
    exact = simulate_batch(sc, variations, workers=2)
    fast = simulate_batch(sc, variations, mode="fast", workers=2)
    _assert_within_tolerance(fast, exact)
    assert not np.array_equal(fast.metrics, exact.metrics)  # the lanes, not the exact loop, ran
    # where the run converges, the agreement is far inside the stated tolerance
    col = METRIC_NAMES.index("iae_position")
    converged = exact.metric("final_position_error") < 0.02  # [m]
    assert converged.sum() >= 8
    assert np.max(np.abs(fast.metrics[converged, col] / exact.metrics[converged, col] - 1)) < 1e-6


def test_fast_turns_take_the_exact_rk4_step():
    """A spinning start with one RK4 substep per period makes the angle-addition shift
    h θ̇ / 2 exceed SERIES_SHIFT_LIMIT: those lane steps are redone with the exact step."""
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5", "sim.substeps=1",
                                         "initial.phi_r_dot=400", "initial.phi_l_dot=-400"])
    assert 0.5 * sc.sim.control_period * sc.robot.r * 800.0 / (2 * sc.robot.D) > 0.01
    exact = simulate_batch(sc, 3, workers=1)
    fast = simulate_batch(sc, 3, mode="fast", workers=1)
    _assert_within_tolerance(fast, exact)


def test_a_runs_fast_numbers_do_not_depend_on_its_batch_or_threads():
    sc = load_scenario("thesis-disturbed", SHORT + ["disturbance.external.t_on_right=0.5"])
    variations = _variations(LANES + 5, seed=3)  # two lane groups, the second padded
    together = simulate_batch(sc, variations, mode="fast", workers=2)
    serial = simulate_batch(sc, variations, mode="fast", workers=1)
    np.testing.assert_array_equal(together.metrics, serial.metrics)
    order = np.random.default_rng(0).permutation(len(variations))
    shuffled = simulate_batch(sc, [variations[j] for j in order], mode="fast", workers=2)
    np.testing.assert_array_equal(shuffled.metrics, together.metrics[order])
    for j in (0, LANES + 4):
        alone = simulate_batch(sc, [variations[j]], mode="fast", workers=1)
        np.testing.assert_array_equal(alone.metrics[0], together.metrics[j])


def test_mixed_batch_keeps_order_and_sends_other_controllers_to_the_exact_loop():
    sc = load_scenario("thesis-circle", SHORT)
    other = controller_config("kanayama+pid").model_dump(mode="python")
    variations = [{}, {"controller": other}, {"initial.x": 0.3}, {"reference.omega": 2.0}]
    exact = simulate_batch(sc, variations, workers=2)
    fast = simulate_batch(sc, variations, mode="fast", workers=2)
    _assert_within_tolerance(fast, exact)
    np.testing.assert_array_equal(fast.metrics[1], exact.metrics[1])  # no lanes: exact loop
    for j in (0, 2, 3):  # lanes (the Ω = 2 run in a group of its own)
        assert not np.array_equal(fast.metrics[j], exact.metrics[j])


def test_diverging_lanes_stop_like_exact_mode():
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5"])
    variations = [{"initial.phi_r_dot": 2e10}, {}, {"initial.phi_l_dot": 9e9}]
    with np.errstate(all="ignore"):
        exact = simulate_batch(sc, variations, workers=1)
        fast = simulate_batch(sc, variations, mode="fast", workers=1)
    assert exact.diverged.tolist() == [True, False, True]
    _assert_within_tolerance(fast, exact)
    # the clockwise circle, which the thesis law cannot follow, diverges in both modes, within
    # 10 ms of each other after ~9.1 s of growing error (a diverging run is ill-conditioned)
    cw = load_scenario("thesis-circle", ["reference.omega=-1.0"])
    exact = simulate_batch(cw, 2, workers=1)
    fast = simulate_batch(cw, 2, mode="fast", workers=1)
    assert exact.diverged.all() and fast.diverged.all()
    assert np.all(exact.rows > 9000) and np.all(np.abs(fast.rows - exact.rows) <= 10)
