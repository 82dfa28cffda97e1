"""Fast mode's SIMD lanes (ddmr.sim.lanes, ddmr.vecmath): the vector math library's accuracy,
fast mode equal to exact mode bit for bit, and results that do not depend on the other runs of
the batch or on the thread count."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from ddmr import vecmath
from ddmr.config.registry import controller_config
from ddmr.config import load_scenario
from ddmr.sim import batch as batch_module
from ddmr.sim.batch import FAST_ATOL, FAST_RTOL, simulate_batch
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


def _assert_identical(fast, exact):
    assert FAST_RTOL == 0.0 and FAST_ATOL == 0.0  # the stated tolerance
    np.testing.assert_array_equal(fast.rows, exact.rows)
    np.testing.assert_array_equal(fast.bad_signal, exact.bad_signal)
    np.testing.assert_array_equal(fast.metrics, exact.metrics)  # NaN where NaN, else bitwise


@pytest.fixture
def lane_runs(monkeypatch):
    """Counts the runs that the lane kernels simulate (so a test can tell that fast mode used
    them rather than the exact loop)."""
    count = [0]
    for name in ("run_lane_groups", "run_lane_groups_serial"):
        kernel = getattr(batch_module.lanes, name)

        def counted(*args, _kernel=kernel):
            count[0] += int(np.sum(args[-1] != -99))  # every lane row of the output
            _kernel(*args)
        monkeypatch.setattr(batch_module.lanes, name, counted)
    return count


@pytest.mark.parametrize("scenario, extra", [
    ("thesis-circle", []),
    ("thesis-circle-omega2", []),
    ("thesis-disturbed", []),
    ("thesis-circle", ["controller.inner.variant=thesis-literal"]),
    ("thesis-circle", ["controller.torque_limit=150.0", "controller.model.m_c=7.2"]),
], ids=["circle", "omega2", "disturbed", "thesis-literal", "saturated-mismatched"])
def test_fast_mode_equals_exact_mode(scenario, extra, lane_runs):
    """Full 10 s runs from random starts with random robots, including runs that chatter hard and
    runs that lose the reference under saturation: bit for bit."""
    sc = load_scenario(scenario, extra)
    variations = _variations(32, seed=11)
    exact = simulate_batch(sc, variations, workers=2)
    fast = simulate_batch(sc, variations, mode="fast", workers=2)
    assert lane_runs[0] == 64  # the 32 runs (and 32 padding lanes) took the lanes
    _assert_identical(fast, exact)


def test_fast_turns_take_the_exact_rk4_step(lane_runs):
    """A spinning start with one RK4 substep per period makes the angle-addition shift
    h θ̇ / 2 exceed SERIES_SHIFT_LIMIT: those lane steps are redone with the exact step."""
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5", "sim.substeps=1",
                                         "initial.phi_r_dot=400", "initial.phi_l_dot=-400"])
    assert 0.5 * sc.sim.control_period * sc.robot.r * 800.0 / (2 * sc.robot.D) > 0.01
    exact = simulate_batch(sc, 12, workers=1)
    fast = simulate_batch(sc, 12, mode="fast", workers=1)
    assert lane_runs[0] == LANES
    _assert_identical(fast, exact)


def test_a_runs_fast_numbers_do_not_depend_on_its_batch_or_threads():
    sc = load_scenario("thesis-disturbed", SHORT + ["disturbance.external.t_on_right=0.5"])
    variations = _variations(LANES + 5, seed=3)  # two lane groups, the second padded
    together = simulate_batch(sc, variations, mode="fast", workers=2)
    serial = simulate_batch(sc, variations, mode="fast", workers=1)
    np.testing.assert_array_equal(together.metrics, serial.metrics)
    order = np.random.default_rng(0).permutation(len(variations))
    shuffled = simulate_batch(sc, [variations[j] for j in order], mode="fast", workers=2)
    np.testing.assert_array_equal(shuffled.metrics, together.metrics[order])
    for j in (0, LANES + 4):  # alone, a run takes the per-run loop: the same numbers
        alone = simulate_batch(sc, [variations[j]], mode="fast", workers=1)
        np.testing.assert_array_equal(alone.metrics[0], together.metrics[j])


def test_mixed_batch_keeps_order_and_sends_other_controllers_to_the_exact_loop(lane_runs):
    sc = load_scenario("thesis-circle", SHORT)
    other = controller_config("kanayama+pid").model_dump(mode="python")
    variations = [{}, {"controller": other}, {"initial.x": 0.3}, {"reference.omega": 2.0}]
    exact = simulate_batch(sc, variations, workers=2)
    fast = simulate_batch(sc, variations, mode="fast", workers=2)
    _assert_identical(fast, exact)
    # groups this small take the per-run loop (the same numbers, faster)
    assert lane_runs[0] == 0
    many = [{"initial.x": 0.01 * i} for i in range(12)] + variations
    fast = simulate_batch(sc, many, mode="fast", workers=2)
    np.testing.assert_array_equal(fast.metrics, simulate_batch(sc, many, workers=2).metrics)
    # 13 runs at Ω = 1 share a lane group (64 lanes); the two others took the exact loop
    assert lane_runs[0] == LANES


def test_diverging_lanes_stop_like_exact_mode(lane_runs):
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5"])
    variations = [{"initial.phi_r_dot": 2e10}, {}, {"initial.phi_l_dot": 9e9}] * 4
    with np.errstate(all="ignore"):
        exact = simulate_batch(sc, variations, workers=1)
        fast = simulate_batch(sc, variations, mode="fast", workers=1)
    assert exact.diverged.tolist() == [True, False, True] * 4
    _assert_identical(fast, exact)
    # the clockwise circle, which the thesis law cannot follow, diverges at the same sample
    cw = load_scenario("thesis-circle", ["reference.omega=-1.0"])
    exact = simulate_batch(cw, 12, workers=2)
    fast = simulate_batch(cw, 12, mode="fast", workers=2)
    assert exact.diverged.all() and np.all(exact.rows > 9000)
    _assert_identical(fast, exact)
    assert lane_runs[0] == 2 * LANES


# --- the single-run kernel's packed calls ------------------------------------------------------

def test_packed_pairs_equal_the_single_building_blocks():
    """gft_pair, gft_and_derivative_pair and reaching_term_pair (one vector call per pair of
    exps, powers, logs, tanhs) equal the per-value functions to within libmvec's rounding."""
    from ddmr.control.reaching import reaching_term, reaching_term_pair
    from ddmr.control.surfaces import gft, gft_and_derivative, gft_and_derivative_pair, gft_pair

    rot = np.array([5.0, 1.0, 1.2, 1.4, 1.0, 0.6])
    trans = np.array([10.0, 1.0, 1.2, 1.4, 1.0, 0.6])
    rp = np.array([2.0, 3.0, 0.5, 1.3, 0.5, 600.0, 400.0, 10.0, 0.5])
    values = (0.0, 5e-324, 1e-300, -1e-9, 5e-5, -0.01, 0.3, -0.999, 1.0, 1.05, -7.0, 1e3, 1e200)
    for a in values:
        for b in values[::-1]:
            ga, gb = gft_pair(a, trans, b, rot)
            assert ga == pytest.approx(gft(a, trans), rel=1e-14, abs=0.0)
            assert gb == pytest.approx(gft(b, rot), rel=1e-14, abs=0.0)
            pa, pb = gft_and_derivative_pair(a, b, rot, 1e-4)
            for got, x in ((pa, a), (pb, b)):
                want = gft_and_derivative(x, rot, 1e-4)
                assert got[2] == want[2]
                assert got[0] == pytest.approx(want[0], rel=1e-14, abs=0.0)
                assert got[1] == pytest.approx(want[1], rel=1e-14, abs=0.0)
            if abs(a) < 1e200 and abs(b) < 1e200:  # R overflows beyond |s| ≈ 1e236
                ra, rb = reaching_term_pair(a, b, rp)
                assert ra == pytest.approx(reaching_term(a, rp), rel=1e-13, abs=0.0)
                assert rb == pytest.approx(reaching_term(b, rp), rel=1e-13, abs=0.0)
