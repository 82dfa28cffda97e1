"""The nonlinear MPC baseline (docs/mpc.md): against the LQR of its linearised error dynamics,
its constraints at the applied input, an infeasible start reported, bad values refused."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("casadi", reason="the MPC needs CasADi (pip install casadi)")

from scipy.linalg import solve_discrete_are  # noqa: E402

from ddmr.analysis.metrics import compute_metrics  # noqa: E402
from ddmr.config import load_scenario  # noqa: E402
from ddmr.config.mpc import MPCController  # noqa: E402
from ddmr.config.params import RobotParams  # noqa: E402
from ddmr.sim.mpc import MPCLimits, MPCSolver  # noqa: E402
from ddmr.sim.simulate import simulate  # noqa: E402


def _line(*extra: str):
    return load_scenario("thesis-circle", [
        "reference={type='line', speed=0.5}", "controller.type=mpc",
        "initial.x=0", "initial.y=0.01", "initial.theta=0", "initial.phi_r_dot=10",
        "initial.phi_l_dot=10", "sim.t_final=2", *extra])


def _linearised(solver: MPCSolver, z_nom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A, B of the MPC's own discrete model about the straight-line motion z_nom, u = 0
    (central differences; the error dynamics do not depend on x along the line)."""
    import casadi as ca  # noqa: F401 - the solver's model is a CasADi function
    F = solver.model_step
    def f(z, u):
        return np.asarray(F(z, u)).ravel()
    eps = 1e-6
    A = np.column_stack([(f(z_nom + eps * e, np.zeros(2)) - f(z_nom - eps * e, np.zeros(2)))
                         / (2 * eps) for e in np.eye(5)])
    B = np.column_stack([(f(z_nom, eps * e) - f(z_nom, -eps * e)) / (2 * eps)
                         for e in np.eye(2)])
    return A, B


def test_unconstrained_mpc_acts_as_the_lqr_of_its_linearisation():
    """A long horizon, no constraint active, a 1 cm offset from a straight line: the MPC's
    first torque equals −K e₀ of the discrete LQR with the same weights (the DARE's P as
    the terminal weight is approximated by the long horizon)."""
    cfg = MPCController(horizon=150, period=0.02, q_pos=100.0, q_theta=10.0, q_speed=0.01,
                        r_tau=0.01, terminal=1.0, max_iter=200)
    robot = RobotParams()
    solver = MPCSolver(cfg, robot, MPCLimits(), 2)
    v, w_nom = 0.5, 0.5 / robot.r
    z_nom = np.array([0.0, 0.0, 0.0, w_nom, w_nom])
    A, B = _linearised(solver, z_nom)
    # the position error of the line's point moving at v: remove the nominal advance
    Q = np.diag([100.0, 100.0, 10.0, 0.01, 0.01])
    R = 0.01 * np.eye(2)
    P = solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    e0 = np.array([0.0, 0.01, 0.0, 0.0, 0.0])
    ref = np.array([[v * cfg.period * k, 0.0, 0.0, w_nom, w_nom] for k in range(151)]).T
    report = solver.solve(z_nom + e0, ref)
    assert report.ok
    lqr = -K @ e0
    assert np.allclose(report.tau, lqr, rtol=0.02, atol=1e-3 * np.abs(lqr).max()), (
        report.tau, lqr)


def test_the_torque_limit_holds_at_the_applied_input():
    sc = load_scenario("thesis-circle", ["controller.type=mpc", "controller.torque_limit=5",
                                         "sim.t_final=2"])
    r = simulate(sc)
    assert np.abs(r.tau).max() <= 5.0 + 1e-9
    m = compute_metrics(r)
    assert m["mpc_failures"] == 0 and m["peak_tau_r"] <= 5.0 + 1e-9
    assert m["final_position_error"] < m["rms_position_error"] * 2  # it is closing in


def test_an_infeasible_start_is_reported_not_hidden():
    """Wheels already beyond the speed limit, which the acceleration limit lets them leave only
    in four periods: the soft limit's slack is reported (> 0) at the first solve, and the run
    recovers within the limit."""
    r = simulate(_line("reference.speed=0.2", "limits.wheel_speed=5",
                       "limits.wheel_acceleration=50", "initial.phi_r_dot=9",
                       "initial.phi_l_dot=9", "controller.period=0.02",
                       "controller.horizon=20"))
    slack = r.signal("mpc_slack")
    assert slack[0] > 1.0
    m = compute_metrics(r)
    assert m["mpc_max_slack"] == pytest.approx(np.nanmax(slack))
    speeds = np.abs(r.states[r.t >= 1.0][:, 5:7])
    assert speeds.max() <= 5.0 * 1.02


def test_a_run_tracks_a_line():
    m = compute_metrics(simulate(_line("sim.t_final=5")))
    assert m["final_position_error"] < 1e-3
    assert m["mpc_failures"] == 0 and m["mpc_solve_time_median"] > 0.0


@pytest.mark.parametrize("field, value", [
    ("controller.horizon", "1"), ("controller.horizon", "1000"), ("controller.r_tau", "0"),
    ("controller.q_pos", "-1"), ("controller.period", "0.0015"), ("controller.rk4_steps", "0"),
])
def test_bad_values_exit_2_naming_the_field(field, value):
    proc = subprocess.run([sys.executable, "-m", "ddmr", "run", "thesis-circle", "--no-figures",
                           "--set", "controller.type=mpc", "--set", f"{field}={value}"],
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert field in proc.stderr and "Traceback" not in proc.stderr


def test_the_jit_compiled_solver_gives_the_interpreted_one():
    """``controller.jit``: the same problem as C through the system compiler; IPOPT takes the
    same steps, so the closed loop agrees to the solver's tolerance."""
    base = ["controller.type='mpc'", "sim.t_final=0.3"]
    vm = simulate(load_scenario("thesis-circle", base))
    jit = simulate(load_scenario("thesis-circle", base + ["controller.jit=true"]))
    np.testing.assert_allclose(jit.tau, vm.tau, rtol=0, atol=1e-6)
    np.testing.assert_allclose(jit.states, vm.states, rtol=0, atol=1e-9)
    assert np.array_equal(np.isfinite(jit.signal("mpc_solve_time")),
                          np.isfinite(vm.signal("mpc_solve_time")))
