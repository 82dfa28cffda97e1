"""The sampled-data kernel against closed forms, conservation laws and an adaptive solver.

The second formulation used throughout is ``_body_rhs``: the body form (eqs 3.52-3.53) written
here in numpy from the base parameters, integrated by scipy's DOP853. It shares no code with the
kernel (which integrates the wheel form by fixed-step RK4), so agreement checks both.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ddmr.kernel.model.dynamics import STATE_NAMES, kinetic_energy
from ddmr.config.params import RobotParams
from ddmr.config import load_scenario
from ddmr.config.schema import (InitialState, OpenLoopController, Scenario, SimSettings,
                                   TorqueStep)
from ddmr.kernel.checks import STATE_LIMIT, TORQUE_LIMIT, first_bad
from ddmr.sim.inputs import build_inputs
from ddmr.sim.simulate import simulate, simulate_inputs

TABLE_5_1 = RobotParams()
LIGHT = RobotParams(m_c=0.01, m_w=0.001, I_w=1e-6)  # 12 g: 1e6 N m spins its wheels past 1e10 rad/s


def _body_rhs(robot: RobotParams, tau_r: float, tau_l: float, coriolis_sign: float = 1.0):
    """Ẋ for X = (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l) from the body form; coriolis_sign = −1 gives the
    thesis's printed eq 3.53 ("− m_c a ω v")."""
    p = robot
    m_v = p.m_c + 2 * p.m_w + 2 * p.I_w / p.r**2  # [kg]
    I_om = 2 * p.m_w * p.D**2 + p.m_c * p.a**2 + 2 * p.I_m + p.I_c + 2 * p.I_w * p.D**2 / p.r**2
    mca = p.m_c * p.a  # [kg m]

    def rhs(t, X):
        v = p.r * (X[5] + X[6]) / 2
        w = p.r * (X[5] - X[6]) / (2 * p.D)
        v_dot = ((tau_r + tau_l) / p.r + mca * w * w) / m_v
        w_dot = (p.D * (tau_r - tau_l) / p.r - coriolis_sign * mca * w * v) / I_om
        return [v * math.cos(X[2]), v * math.sin(X[2]), w, X[5], X[6],
                (v_dot + p.D * w_dot) / p.r, (v_dot - p.D * w_dot) / p.r]

    return rhs


def _energy_body(robot: RobotParams, X: np.ndarray) -> np.ndarray:
    """½ m_v v² + ½ I_ω ω² [J] (the kinetic energy in body coordinates)."""
    p = robot
    m_v = p.m_c + 2 * p.m_w + 2 * p.I_w / p.r**2
    I_om = 2 * p.m_w * p.D**2 + p.m_c * p.a**2 + 2 * p.I_m + p.I_c + 2 * p.I_w * p.D**2 / p.r**2
    v = p.r * (X[..., 5] + X[..., 6]) / 2
    w = p.r * (X[..., 5] - X[..., 6]) / (2 * p.D)
    return 0.5 * m_v * v**2 + 0.5 * I_om * w**2


def _open_loop(tau_r, tau_l, *, t_final=10.0, T=1e-3, substeps=4, initial=None, robot=TABLE_5_1):
    return Scenario(robot=robot, initial=initial or InitialState(),
                    sim=SimSettings(t_final=t_final, control_period=T, substeps=substeps),
                    controller=OpenLoopController(torque_right=tau_r, torque_left=tau_l))


# --- conservation of energy ----------------------------------------------------------------------

SPINNING = InitialState(theta=0.3, phi_r_dot=20.0, phi_l_dot=5.0)  # v = 0.625 m/s, ω = 1.5 rad/s


def test_zero_torque_conserves_kinetic_energy_through_the_engine():
    """a ≠ 0, the robot turns, Coriolis terms act, no torque: T = ½ηᵀM̄η is constant. RK4 is not
    symplectic, so the drift is O(h⁴): ≤ 1e-9 relative over 10 s at h = 0.25 ms."""
    res = simulate(_open_loop(0.0, 0.0, initial=SPINNING))
    assert res.divergence is None
    P = TABLE_5_1.as_array()
    E = np.array([kinetic_energy(P, wr, wl) for wr, wl in res.states[:, 5:7]])
    drift = np.abs(E / E[0] - 1.0).max()
    assert drift <= 1e-9, drift
    # the Coriolis coupling really acts: ω decays and v grows (energy moves between them)
    assert res.omega[-1] < 0.5 * res.omega[0] and res.v[-1] > 1.2 * res.v[0]
    # the two energy expressions agree (M̄ in wheel space vs m_v, I_ω in body space)
    np.testing.assert_allclose(E, _energy_body(TABLE_5_1, res.states), rtol=1e-13)


def test_thesis_coriolis_sign_would_violate_energy_conservation():
    """The test above can fail: with eq 3.53's printed sign the same start gains energy, while
    the corrected sign conserves it in the same adaptive integration."""
    drift = {}
    for sign in (+1.0, -1.0):
        sol = solve_ivp(_body_rhs(TABLE_5_1, 0.0, 0.0, sign), (0.0, 10.0), SPINNING.as_tuple(),
                        method="DOP853", rtol=1e-12, atol=1e-12, dense_output=False)
        E = _energy_body(TABLE_5_1, sol.y.T)
        drift[sign] = np.abs(E / E[0] - 1.0).max()
    assert drift[+1.0] <= 1e-9
    assert drift[-1.0] > 1e-2, drift


# --- open-loop runs against closed forms ------------------------------------------------------

def _straight_line_acceleration(robot: RobotParams, tau: float) -> float:
    """v̇ = 2τ / (r (m + 2 I_w / r²)) [m/s²] for equal torques τ [N m] (eq 3.52 with ω = 0)."""
    m = robot.m_c + 2 * robot.m_w
    return 2 * tau / (robot.r * (m + 2 * robot.I_w / robot.r**2))


@pytest.mark.parametrize("name, sign", [("open-loop-forward", 1.0), ("open-loop-backward", -1.0)])
def test_straight_runs_match_constant_acceleration(name, sign):
    scenario = load_scenario(name)
    ctrl = scenario.controller
    assert ctrl.torque_right == ctrl.torque_left == pytest.approx(sign * 0.78)
    res = simulate(scenario)
    acc = _straight_line_acceleration(scenario.robot, ctrl.torque_right)
    t = res.t
    assert t[-1] == pytest.approx(10.0)
    # RK4 integrates the quadratic x(t) exactly; only rounding remains
    np.testing.assert_allclose(res.states[:, 0], 0.5 * acc * t**2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.v, acc * t, rtol=1e-9, atol=1e-12)
    assert res.states[-1, 0] == pytest.approx(sign * 70.909090909, rel=1e-9)
    assert np.all(res.states[:, 1] == 0.0) and np.all(res.states[:, 2] == 0.0)
    np.testing.assert_array_equal(res.states[:, 5], res.states[:, 6])


@pytest.mark.parametrize("name, turn", [("open-loop-ccw", +1.0), ("open-loop-cw", -1.0)])
def test_one_wheel_turns_and_matches_an_adaptive_solver(name, turn):
    """Right wheel only -> counter-clockwise (θ > 0); left only -> clockwise. The trajectory
    equals DOP853 on the body form to ~1e-8 (the torque is constant, so the plant is smooth)."""
    scenario = load_scenario(name)
    ctrl = scenario.controller
    assert (ctrl.torque_right != 0.0) != (ctrl.torque_left != 0.0)
    assert (ctrl.torque_right != 0.0) == (turn > 0)
    res = simulate(scenario)
    assert res.divergence is None
    theta = res.states[:, 2]
    assert np.all(turn * theta[1:] > 0)
    assert turn * theta[-1] > 1.0  # it really turns: more than a radian
    sol = solve_ivp(_body_rhs(scenario.robot, ctrl.torque_right, ctrl.torque_left),
                    (0.0, scenario.sim.t_final), scenario.initial.as_tuple(), method="DOP853",
                    rtol=1e-13, atol=1e-12, t_eval=res.t[::500])
    ref = sol.y.T
    got = res.states[::500]
    scale = np.abs(ref).max(axis=0) + 1.0
    err = (np.abs(got - ref) / scale).max()
    assert err <= 1e-8, err


# --- order of convergence -----------------------------------------------------------------------

def test_rk4_order_of_convergence():
    """Final-state error vs substeps 1, 2, 4, 8, 16 at a fixed control period of 0.2 s (constant
    torques, so the zero-order hold is exact and only the RK4 step h = T/substeps varies).
    Reference: DOP853 at rtol 1e-13 on the independent body form. Its error (≲1e-12) is two
    orders below the finest RK4 error (~2e-10), so it does not bias the measured order, and
    unlike a finer RK4 run it shares no code with what is measured. Measured: 3.98, 3.99, 3.99,
    4.00."""
    robot = RobotParams(a=0.1)
    tau_r, tau_l = 0.5, -0.2  # [N m], different: the robot turns and accelerates
    t_final = 2.0
    sol = solve_ivp(_body_rhs(robot, tau_r, tau_l), (0.0, t_final), SPINNING.as_tuple(),
                    method="DOP853", rtol=1e-13, atol=1e-13)
    ref = sol.y[:, -1]
    errors = []
    for substeps in (1, 2, 4, 8, 16):
        res = simulate(_open_loop(tau_r, tau_l, t_final=t_final, T=0.2, substeps=substeps,
                                  initial=SPINNING, robot=robot))
        errors.append(np.abs(res.states[-1] - ref).max())
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(orders - 4.0) <= 0.2), orders
    assert errors[-1] > 1e2 * 1e-12  # still above the reference's own error


def test_heading_trig_carried_through_a_control_period_matches_the_heading():
    """``rk4_step`` returns cos θ, sin θ of the new heading by angle addition from those it was
    given, so a control period calls the library once. Over four substeps,
    for slow turns (series shift) and fast ones (|Δθ| > SERIES_SHIFT_LIMIT: library shift), the
    carried values stay within 2e-15 of math.cos/sin of the integrated θ."""
    from ddmr.kernel.model.dynamics import SERIES_SHIFT_LIMIT
    from ddmr.kernel.plant import rk4_step

    P = RobotParams(a=0.1).as_array()
    for theta0, wr, wl, h in ((0.3, 20.0, 5.0, 2.5e-4), (-2.9, -3.0, 4.0, 2.5e-4),
                              (3.1, 300.0, -300.0, 1e-3), (1.0, 150.0, -100.0, 5e-3)):
        X = np.array([0.0, 0.0, theta0, 0.0, 0.0, wr, wl])
        c, s = math.cos(theta0), math.sin(theta0)
        shifts = []
        for _ in range(4):
            before = X[2]
            c, s = rk4_step(P, X, c, s, 0.4, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, h)
            shifts.append(abs(X[2] - before))
            assert abs(c - math.cos(X[2])) <= 2e-15 and abs(s - math.sin(X[2])) <= 2e-15
        fast = max(shifts) > SERIES_SHIFT_LIMIT
        assert fast == (h >= 1e-3)  # both branches of the shift are exercised


# --- determinism ---------------------------------------------------------------------------------

def _assert_identical(a, b):
    for field in ("t", "states", "tau", "tau_ext", "reports"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.shape == y.shape and np.array_equal(x, y, equal_nan=False), field
    assert a.divergence == b.divergence


def test_same_scenario_twice_gives_bit_identical_traces():
    scenario = _open_loop(0.3, -0.1, t_final=3.0, initial=SPINNING)
    _assert_identical(simulate(scenario), simulate(scenario))


def test_disturbed_cascade_is_bit_identical_and_seeded():
    """Thesis cascade with matched amplitude 1 and external variance 10 (seeded noise)."""
    scenario = load_scenario("thesis-disturbed", ["sim.t_final=6.0"])
    assert scenario.disturbance.matched.amplitude == 1.0
    assert scenario.disturbance.external.variance == 10.0
    first, second = simulate(scenario), simulate(scenario)
    _assert_identical(first, second)
    assert first.divergence is None
    # the external torque really acts (from 3 s on the right wheel, from 5 s on the left)
    t = first.t
    assert np.all(first.tau_ext[t < 3.0] == 0.0)
    assert np.any(first.tau_ext[t >= 3.0, 0] != 0.0) and np.any(first.tau_ext[t >= 5.0, 1] != 0)
    other = simulate(scenario, seed=scenario.seed + 1)
    assert not np.array_equal(other.tau_ext, first.tau_ext)


# --- divergence handling -------------------------------------------------------------------------

def test_injected_nan_torque_stops_the_run_cleanly():
    scenario = _open_loop(0.78, 0.78, t_final=2.0, initial=SPINNING)
    clean = simulate(scenario)
    inputs = build_inputs(scenario)
    schedule = np.vstack([inputs.schedule, [0.5, math.nan, 0.78]])
    res = simulate_inputs(dataclasses.replace(inputs, schedule=schedule), scenario)
    assert res.divergence is not None
    assert res.divergence.signal == "tau_r"
    assert res.divergence.time == 0.5 and math.isnan(res.divergence.value)
    k = int(round(0.5 / scenario.sim.control_period))
    assert res.t.shape == (k + 1,) and res.states.shape == (k + 1, 7)
    assert res.t[-1] == 0.5
    # everything before the bad sample is finite and equal to the undisturbed run
    assert np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.tau[:k]))
    np.testing.assert_array_equal(res.states, clean.states[:k + 1])
    np.testing.assert_array_equal(res.tau[:k], clean.tau[:k])
    assert math.isnan(res.tau[k, 0]) and res.tau[k, 1] == 0.78


def test_state_above_limit_is_caught_with_its_name():
    """Enormous equal torques: pure translation (θ̇ = 0, so no Coriolis), constant wheel
    acceleration α = τ / (M̄₁₁ + M̄₁₂). The first sample where a state exceeds 1e10, and which
    state that is, follow from the closed form φ̇ = α t, φ = α t²/2, x = r α t²/2."""
    tau = 1e6  # [N m], the largest a scenario takes, on a 12 g robot
    scenario = _open_loop(tau, tau, t_final=1.0, robot=LIGHT)
    res = simulate(scenario)
    assert res.divergence is not None
    r = LIGHT.r
    alpha = _straight_line_acceleration(LIGHT, tau) / r  # [rad/s²]
    t = np.arange(scenario.sim.n_steps + 1) * scenario.sim.control_period
    closed = {"x": r * alpha * t**2 / 2, "phi_r": alpha * t**2 / 2, "phi_r_dot": alpha * t}
    first = {name: int(np.argmax(np.abs(v) > STATE_LIMIT)) for name, v in closed.items()
             if np.any(np.abs(v) > STATE_LIMIT)}
    k = min(first.values())
    expected = [n for n in STATE_NAMES if first.get(n) == k][0]
    assert expected == "phi_r_dot"
    assert res.divergence.signal == expected
    assert res.divergence.time == pytest.approx(t[k], abs=1e-12)
    assert abs(res.divergence.value) > STATE_LIMIT
    assert np.all(np.abs(res.states[:-1]) <= STATE_LIMIT)


def test_a_torque_beyond_its_bound_is_named_before_the_state_it_would_ruin():
    """A finite torque of 1e300 N m would make the state NaN one period later; the check names
    the torque, at the sample it is applied, with the bound it broke."""
    scenario = _open_loop(0.78, 0.78, t_final=1.0)
    inputs = build_inputs(scenario)
    for tau, bad in ((1e300, True), (2 * TORQUE_LIMIT, True), (TORQUE_LIMIT, False)):
        schedule = np.vstack([inputs.schedule, [0.25, 0.78, -tau]])
        res = simulate_inputs(dataclasses.replace(inputs, schedule=schedule), scenario)
        if not bad:
            assert res.divergence is None
            continue
        assert (res.divergence.signal, res.divergence.time, res.divergence.value) == (
            "tau_l", 0.25, -tau)
        assert "N m, beyond the 1e+06 N m bound at t = 0.25 s" in res.divergence.message()
        assert np.all(np.isfinite(res.states))


def test_the_check_names_inputs_then_the_state_then_torques_then_channels():
    nan = math.nan
    X = (0.0,) * 7
    bad_x = (0.0, 0.0, nan, 0.0, 0.0, 0.0, 2e10)  # θ is not finite, φ̇_l beyond 1e10
    cases = [((bad_x, nan, nan, nan, 0.0, (nan,)), 0), ((bad_x, nan, nan, 0.0, -2e6, (nan,)), 1),
             ((bad_x, 2e6, nan, 0.0, 0.0, (nan,)), 4), ((X[:6] + (-2e10,), 2e6, 0.0, 0.0, 0.0, (nan,)), 8),
             ((X, 2e6, nan, 0.0, 0.0, (nan,)), 9), ((X, 0.0, -2e6, 0.0, 0.0, (nan,)), 10),
             ((X, 1e6, -1e6, 1e6, -1e6, (0.0, nan)), 12), ((X, 0.0, 0.0, 0.0, 0.0, (1.0,)), -1)]
    for args, want in cases:
        assert first_bad(*args) == want, args


def test_a_diverging_cascade_stops_at_its_first_torque_beyond_the_bound():
    """The clockwise circle drives the thesis cascade away after about 9 s. Independently of
    the check: the run must stop at the first recorded sample whose torque leaves ±1e6 N m,
    with every earlier torque and state sound."""
    scenario = load_scenario("thesis-circle", ["reference.omega=-1.0"])
    res = simulate(scenario)
    assert res.divergence is not None and res.divergence.signal in ("tau_r", "tau_l")
    beyond = np.flatnonzero(np.any(~(np.abs(res.tau) <= TORQUE_LIMIT), axis=1))
    assert beyond.tolist() == [res.t.size - 1]
    assert res.divergence.time == res.t[-1] and 8.0 < res.t[-1] < 10.0
    assert np.all(np.abs(res.states) <= STATE_LIMIT)


def test_open_loop_torque_steps_are_held_from_their_sample():
    """A TorqueStep at t = 1 s: the recorded torque switches exactly at that sample."""
    scenario = Scenario(
        sim=SimSettings(t_final=2.0), initial=SPINNING,
        controller=OpenLoopController(torque_right=0.2, torque_left=0.1,
                                      steps=[TorqueStep(t=1.0, torque_right=-0.3)]))
    res = simulate(scenario)
    before, after = res.t < 1.0 - 1e-12, res.t >= 1.0 - 1e-12
    assert np.all(res.tau[before] == [0.2, 0.1]) and np.all(res.tau[after] == [-0.3, 0.0])


# --- the recording policy ------------------------------------------------------------------------

@pytest.mark.parametrize("every", [1, 7, 10, None])
def test_recording_every_kth_sample_keeps_those_rows_and_the_same_metrics(every):
    """Every k-th sample of a run equals the rows of the full recording, the final state is the
    last sample's whether recorded or not, and the metrics (accumulated in the loop from every
    sample) equal those computed from the full traces, bit for bit."""
    from ddmr.analysis.metrics import METRIC_NAMES, compute_metrics
    from ddmr.sim.results import Record

    scenario = load_scenario("thesis-disturbed", ["sim.t_final=2.0"])
    full = simulate(scenario)
    part = simulate(scenario, record=Record(every=every))
    step = every or 1
    kept = 0 if every is None else (full.samples - 1) // every + 1
    assert part.samples == full.samples and part.states.shape == (kept, 7)
    np.testing.assert_array_equal(part.states, full.states[::step][:kept])
    np.testing.assert_array_equal(part.tau, full.tau[::step][:kept])
    np.testing.assert_array_equal(part.reports, full.reports[::step][:kept])
    np.testing.assert_array_equal(part.t, full.t[::step][:kept])
    assert part.final_state() == full.final_state()
    a, b = compute_metrics(full), compute_metrics(part)
    for name in METRIC_NAMES:
        assert a[name] == b[name], name
    if every is not None and every > 1:
        assert b["recorded_every"] == every and "recorded_every" not in a
        with pytest.raises(ValueError, match="thresholds"):
            compute_metrics(part, pos_tol=0.05)


def test_recording_a_diverging_run_every_kth_sample():
    tau = 1e6  # the run of test_state_above_limit_is_caught_with_its_name
    scenario = _open_loop(tau, tau, t_final=1.0, robot=LIGHT)
    full = simulate(scenario)
    part = simulate(scenario, record=3)
    assert part.divergence == full.divergence and part.samples == full.samples
    np.testing.assert_array_equal(part.states, full.states[::3])
    np.testing.assert_array_equal(part.final, full.states[-1])


def test_decimated_recording_of_a_long_run_needs_a_tenth_of_the_memory():
    """The traces are the memory: a 200 s run recorded every 10th sample keeps a tenth of the
    rows (the issue's target is ≤ 1/8 of full recording), and the arrays are views of the
    loop's output, not copies."""
    import tracemalloc

    scenario = load_scenario("thesis-circle", ["sim.t_final=200.0"])
    simulate(load_scenario("thesis-circle", ["sim.t_final=0.01"]), record=10)  # compile first
    peaks = {}
    for every in (1, 10):
        tracemalloc.start()
        res = simulate(scenario, record=every)
        peaks[every] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del res
    assert peaks[10] <= peaks[1] / 8, peaks
