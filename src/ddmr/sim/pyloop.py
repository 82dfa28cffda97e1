"""The sampled-data loop in Python, for controllers the compiled loop cannot call: the MPC of
``ddmr.sim.mpc`` (docs/mpc.md).

The same steps as ``ddmr.kernel.loop``, with the kernel's own functions: every control period T
the reference (``tracking_reference``) and, every ``period`` of the MPC, a new solve, its torque
held in between; the torque limit; with ``[actuators]`` the drivers (``drive_sample``); the
external torque and ρ(t); the plant by ``substeps`` RK4 steps (``rk4_increments``, or with
``[traction]`` ``traction_increments`` on the state with the body's velocities). It records
every sample. A NaN, an Inf, a torque beyond 1e6 N m or a state beyond 1e10 stops the run.
"""

from __future__ import annotations

import math

import numpy as np

from ddmr.config.actuators import motor_vector
from ddmr.config.schema import Scenario
from ddmr.config.traction import plant_substeps, traction_vector
from ddmr.kernel.actuators import DRIVE_CHANNELS, drive_sample
from ddmr.kernel.checks import first_bad, signal_value
from ddmr.kernel.disturbances import external_torque, matched_term
from ddmr.kernel.plant import rk4_increments
from ddmr.kernel.references import REFERENCE_KINDS, tracking_reference
from ddmr.kernel.traction import initial_traction, traction_constants, traction_increments
from ddmr.sim.disturbances import external_torque_samples, matched_vector
from ddmr.sim.inputs import with_rotor
from ddmr.sim.mpc import MPCLimits, MPCSolver
from ddmr.sim.results import Divergence, SimResult
from ddmr.sim.simulate import checked_signals

__all__ = ["simulate_mpc", "MPC_CHANNELS", "mpc_limits"]

MPC_CHANNELS = (("x_d", "m"), ("y_d", "m"), ("theta_d", "rad"), ("v_d", "m/s"),
                ("omega_d", "rad/s"), ("tau_r_cmd", "N m"), ("tau_l_cmd", "N m"),
                ("mpc_solve_time", "s"), ("mpc_iterations", "1"), ("mpc_ok", "1"),
                ("mpc_slack", "1"))


def mpc_limits(scenario: Scenario) -> MPCLimits:
    """The constraints the MPC keeps: its torque limit or the scenario's, ``[limits]``' speed
    and acceleration, and with ``[actuators]`` the supply voltage of its motor."""
    ctrl, lim, act = scenario.controller, scenario.limits, scenario.actuators
    motor = None
    if act is not None:
        m = act.motor
        motor = (m.resistance, m.torque_constant, m.gear_ratio, m.efficiency,
                 act.driver.supply_voltage)
    return MPCLimits(torque=ctrl.torque_limit,
                     speed=lim.wheel_speed if lim is not None else math.inf,
                     acceleration=lim.wheel_acceleration if lim is not None else math.inf,
                     motor=motor)


def _horizon_reference(kind, refp, t, h, n, model) -> np.ndarray:
    """(x_d, y_d, θ_d, φ̇_rd, φ̇_ld) at t + k h, k = 0…n, as a (5, n + 1) array."""
    out = np.empty((5, n + 1))
    for k in range(n + 1):
        x_d, y_d, th, v, w = tracking_reference(kind, refp, t + k * h)[:5]
        out[:, k] = (x_d, y_d, th, (v + model.D * w) / model.r, (v - model.D * w) / model.r)
    return out


def simulate_mpc(scenario: Scenario, seed=None) -> SimResult:
    """One run of ``scenario``, whose controller is an ``MPCController`` (``seed``: an int or
    ``SeedSequence`` in place of the scenario's, for the external torque)."""
    sim, act, ctrl = scenario.sim, scenario.actuators, scenario.controller
    T, n_steps, tr = sim.control_period, sim.n_steps, scenario.traction
    substeps = plant_substeps(sim, tr)
    every = int(round(ctrl.period / T))  # a whole multiple: the scenario checked it
    plant = with_rotor(scenario.robot, act)
    model = with_rotor(scenario.controller_model, act)
    P = plant.as_array()
    solver = MPCSolver(ctrl, model, mpc_limits(scenario), ctrl.rk4_steps)
    kind, refp = REFERENCE_KINDS[scenario.reference.type], np.asarray(
        scenario.reference.as_vector(), dtype=np.float64)
    ext = scenario.disturbance.external
    samples = external_torque_samples(ext.variance, ext.mean, ext.hold_time, sim.t_final,
                                      scenario.seed if seed is None else seed)
    ext_cfg = np.array([ext.hold_time, ext.t_on_right, ext.t_on_left])
    matched = matched_vector(scenario.disturbance.matched.amplitude,
                             scenario.disturbance.matched.frequency)
    M = tuple(motor_vector(act, T, substeps)) if act is not None else None
    names = MPC_CHANNELS + (DRIVE_CHANNELS if act is not None else ())
    X = np.array(scenario.initial.as_tuple(), dtype=np.float64)
    TP = None if tr is None else traction_constants(P, traction_vector(tr))
    if TP is not None:  # the state gains the body's velocities u, w, ω
        X = initial_traction(P, X)
    rows = n_steps + 1
    states, taus = np.full((rows, 7), np.nan), np.full((rows, 2), np.nan)
    exts, chans = np.full((rows, 2), np.nan), np.full((rows, len(names)), np.nan)
    held, cur = (0.0, 0.0), (0.0, 0.0)
    divergence, h = None, T / substeps
    for k in range(rows):
        t = k * T
        solved = (math.nan,) * 4  # the solve's time, iterations, success, slack: at a solve
        if k % every == 0:
            z0 = np.array([X[0], X[1], X[2], X[5], X[6]])
            report = solver.solve(z0, _horizon_reference(kind, refp, t, ctrl.period,
                                                         ctrl.horizon, model))
            held = report.tau
            solved = (report.seconds, report.iterations, float(report.ok), report.slack)
        limit = ctrl.torque_limit
        tau = (min(max(held[0], -limit), limit), min(max(held[1], -limit), limit))
        e = ((external_torque(samples, ext_cfg, 0, t), external_torque(samples, ext_cfg, 1, t))
             if samples.shape[1] else (0.0, 0.0))
        ref = tracking_reference(kind, refp, t)[:5]
        drive_row = ()
        drive = None
        if M is not None:
            channels, _ = drive_sample(M, tau[0], tau[1], X[5], X[6], cur[0], cur[1])
            drive_row = channels
            drive = (M, channels[0], channels[1], cur[0], cur[1], e[0], e[1])
        states[k], taus[k], exts[k] = X[:7], tau, e
        chans[k] = ref + held + solved + tuple(drive_row)
        # the kernel's divergence check, without the channels (NaN between solves by design)
        bad = first_bad(tuple(X[:7]), tau[0], tau[1], e[0], e[1], ())
        if bad >= 0:
            value = signal_value(tuple(X[:7]), tau[0], tau[1], e[0], e[1], (), bad)
            divergence = Divergence(signal=checked_signals(())[bad], time=t, value=float(value))
            rows = k + 1
            break
        if k == n_steps:
            break
        X, cur = _plant_period(P, X, tau, e, matched, t, h, substeps, drive, cur, TP)
    t_axis = np.arange(rows) * T
    return SimResult(scenario=scenario, t=t_axis, states=states[:rows], tau=taus[:rows],
                     tau_ext=exts[:rows], reports=chans[:rows],
                     report_names=tuple(n for n, _ in names),
                     report_units=tuple(u for _, u in names), divergence=divergence,
                     every=1, samples=rows)


def _plant_period(P, X, tau, e, matched, t, h, substeps, drive, cur, TP=None):
    """The plant over one control period: ``substeps`` RK4 steps under the held torques (with
    a traction vector TP, of the slipping plant)."""
    X = X.copy()
    for j in range(substeps):
        tj = t + j * h
        rho = (matched_term(matched, 0, tj), matched_term(matched, 1, tj),
               matched_term(matched, 0, tj + h / 2), matched_term(matched, 1, tj + h / 2),
               matched_term(matched, 0, tj + h), matched_term(matched, 1, tj + h))
        if drive is not None:
            drive = drive[:3] + cur + drive[5:]
        if TP is not None:
            Z, _, _, i_r, i_l = traction_increments(P, TP, math.cos(X[2]), math.sin(X[2]),
                                                    tuple(X), tau[0] + e[0], tau[1] + e[1],
                                                    rho, h, drive)
            X, cur = np.array(Z), (i_r, i_l)
            continue
        inc = rk4_increments(P, math.cos(X[2]), math.sin(X[2]), X[5], X[6],
                             tau[0] + e[0], tau[1] + e[1], *rho, h, False, drive)
        X[:7] += np.asarray(inc[:7])
        cur = (inc[8], inc[9])
    return X, cur
