"""One control period of many robots per compiled call, each robot on its own clock.

The loop (``ddmr.kernel.loop``) runs a whole simulation per call, every lane on one time axis.
A learning environment needs the opposite: one period per call, with an action from outside,
and robots that restart at different times. ``step`` advances every robot of a *bank* (groups
of ``LANES`` robots, each group in a buffer ``W`` of the loop's layout, filled by the loop's
``pack_lane``) by one control period, running per robot the loop's own operations in its order:

1. the controller (the loop's ``cascade_step``, or its open-loop schedule) on the sampled state
   at t_k = k T, when the bank is residual; the action torque [N m] is added to its output and
   the sum clipped to the torque limit (a bank that is not residual applies the action alone);
2. the external torque sample at t_k and the divergence check (``first_bad``);
3. the plant: ``substeps`` RK4 steps under the held torques, ρ(t) at each robot's stage times;
4. the observation at t_{k+1}: posture error (x_e, y_e, θ_e) [m, m, rad], wheel speeds
   (φ̇_r, φ̇_l) [rad/s] and the reference (x_d, y_d, θ_d, v_d, ω_d) [m, m, rad, m/s, rad/s];
   the reward, termination (divergence, or a position error beyond ``max_error``) and
   truncation (k + 1 = n_steps);
5. robots flagged in ``reset`` restart from their initial state instead (Gymnasium's next-step
   autoreset: their observation at t = 0, reward 0, neither terminated nor truncated).

With a zero action, a residual robot takes exactly the loop's values (tested bit for bit
against ``ddmr.simulate``). Like the loop, this module is a template: ``ddmr.kernel.stepping``
writes one copy per composed loop with the composition block naming that loop module.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ddmr.kernel.jit import kernel_function

# --- composition: begin
from ddmr.kernel import loop as LOOP
# --- composition: end

from ddmr.kernel import mvec  # noqa: E402
from ddmr.kernel.cascade import clip_torque, open_loop_torque  # noqa: E402
from ddmr.kernel.checks import TORQUE_LIMIT, first_bad, suspect  # noqa: E402
from ddmr.kernel.disturbances import external_torque, matched_term  # noqa: E402
from ddmr.kernel.model.dynamics import N_STATE, SERIES_SHIFT_LIMIT  # noqa: E402
from ddmr.kernel.model.kinematics import posture_error  # noqa: E402
from ddmr.kernel.model.parameters import N_PARAMS  # noqa: E402
from ddmr.kernel.references import tracking_reference  # noqa: E402
from ddmr.kernel.rows import load_rows, store_rows  # noqa: E402

L = LOOP.LANES
OPEN_LOOP = LOOP.OPEN_LOOP
cascade_step = LOOP.cascade_step
lane_step = LOOP._lane_step  # one RK4 step of a lane, as the loop takes it
N_OG, N_OK, N_IG, N_IK, N_CFG = LOOP.N_OG, LOOP.N_OK, LOOP.N_IG, LOOP.N_IK, LOOP.N_CFG
N_CM, N_OM, N_IM, N_CH = LOOP.N_CM, LOOP.N_OM, LOOP.N_IM, LOOP.N_CH
W_P, W_PN, W_X0, W_X, W_XN = LOOP.W_P, LOOP.W_PN, LOOP.W_X0, LOOP.W_X, LOOP.W_XN
W_OG, W_OK, W_IG, W_IK, W_CFG = LOOP.W_OG, LOOP.W_OK, LOOP.W_IG, LOOP.W_IK, LOOP.W_CFG
W_CM, W_OM, W_IM, W_CH = LOOP.W_CM, LOOP.W_OM, LOOP.W_IM, LOOP.W_CH
W_TAU, W_EXT, W_TRIG, W_TRIG_NEXT = LOOP.W_TAU, LOOP.W_EXT, LOOP.W_TRIG, LOOP.W_TRIG_NEXT
W_SUSPECT, W_BIG = LOOP.W_SUSPECT, LOOP.W_BIG

# the memory blocks follow each other in the loop's layout: one zeroing loop restarts them
assert W_OM == W_CM + N_CM * L and LOOP.W_IM == W_OM + N_OM * L
N_MEMORY = N_CM + N_OM + N_IM

N_OBS = 10  # x_e, y_e, θ_e, φ̇_r, φ̇_l, x_d, y_d, θ_d, v_d, ω_d
OBS_BOUND = 1e10  # [obs units] observations are clipped to ±this (NaN reads 0)
N_CONFIG = 8  # residual (0/1), torque scale b [N m], weights (position, heading, effort,
#               chattering), max position error [m], divergence penalty
# the bank's own rows, beside W: the period index k, the reference at t_k, the action torques,
# the torques applied last period, the divergence flag, ρ(t) at one substep's stage times
S_K, S_REF, S_ACT, S_PREV, S_BAD, S_RHO = 0, L, 10 * L, 12 * L, 14 * L, 15 * L
N_S = 21 * L


@kernel_function
def _control(W, S, T, residual, schedule, n_sched):
    """Stage 1 for every robot of the group: the applied torques and the suspect flag."""
    for i in range(L):
        X = load_rows(W, W_X + i, N_STATE, L)
        cos_theta, sin_theta = mvec.cos_sin(X[2])
        W[W_TRIG + i] = cos_theta
        W[W_TRIG + L + i] = sin_theta
        t = S[S_K + i] * T
        tau_r = 0.0
        tau_l = 0.0
        flag = 0.0
        if residual and OPEN_LOOP:
            tau_r, tau_l = open_loop_torque(schedule[i], n_sched[i], t)
        elif residual:
            tau_r, tau_l, channels, cm, om, im, _ = cascade_step(
                t, X, cos_theta, sin_theta, load_rows(S, S_REF + i, 9, L),
                load_rows(W, W_PN + i, N_PARAMS, L), load_rows(W, W_OG + i, N_OG, L),
                load_rows(W, W_OK + i, N_OK, L), load_rows(W, W_IG + i, N_IG, L),
                load_rows(W, W_IK + i, N_IK, L), load_rows(W, W_CFG + i, N_CFG, L),
                load_rows(W, W_CM + i, N_CM, L), load_rows(W, W_OM + i, N_OM, L),
                load_rows(W, W_IM + i, N_IM, L), T, ())
            store_rows(W, W_CM + i, cm, L)
            store_rows(W, W_OM + i, om, L)
            store_rows(W, W_IM + i, im, L)
            store_rows(W, W_CH + i, channels, L)
            flag = suspect(X, tau_r, tau_l, channels)
        limit = W[W_CFG + L + i]
        W[W_TAU + i] = clip_torque(tau_r + S[S_ACT + i], limit)
        W[W_TAU + L + i] = clip_torque(tau_l + S[S_ACT + L + i], limit)
        W[W_SUSPECT + i] = flag


@kernel_function
def _inputs(W, S, T, ext_samples, ext_cfg):
    """Stage 2: the external torque samples at t_k and the divergence flag of every robot."""
    for i in range(L):
        t = S[S_K + i] * T
        ext_r = external_torque(ext_samples[i], ext_cfg[i], 0, t)
        ext_l = external_torque(ext_samples[i], ext_cfg[i], 1, t)
        W[W_EXT + i] = ext_r
        W[W_EXT + L + i] = ext_l
        bad = 0.0
        if W[W_SUSPECT + i] != 0.0 or not max(abs(ext_r), abs(ext_l)) <= TORQUE_LIMIT:
            X = load_rows(W, W_X + i, N_STATE, L)
            channels = load_rows(W, W_CH + i, N_CH, L)
            if first_bad(X, W[W_TAU + i], W[W_TAU + L + i], ext_r, ext_l, channels) >= 0:
                bad = 1.0
        S[S_BAD + i] = bad


@kernel_function
def _advance(W, S, i, h, series_only):
    """One RK4 substep of robot i into the next-state rows (the loop's ``_lane_step``, with ρ
    of this robot's own clock); returns the largest angle shift."""
    return lane_step(W, i, series_only, W_XN, W_TRIG_NEXT, load_rows(S, S_RHO + i, 6, L), h,
                     W_TAU)


@kernel_function
def _plant(W, S, T, substeps, matched):
    """Stage 3: the loop's RK4 substeps (series angle additions across lanes, a lane with a large
    shift redone exactly; one lane: exact), each robot's ρ(t) at its own stage times."""
    h = T / substeps
    for j in range(substeps):
        for i in range(L):
            tj = S[S_K + i] * T + j * h
            store_rows(S, S_RHO + i, (matched_term(matched, 0, tj), matched_term(matched, 1, tj),
                                      matched_term(matched, 0, tj + 0.5 * h),
                                      matched_term(matched, 1, tj + 0.5 * h),
                                      matched_term(matched, 0, tj + h),
                                      matched_term(matched, 1, tj + h)), L)
        for i in range(L):
            shift = _advance(W, S, i, h, L > 1)
            W[W_BIG + i] = 1.0 if L > 1 and shift > SERIES_SHIFT_LIMIT else 0.0
        for i in range(L):
            if W[W_BIG + i] != 0.0:  # a fast turn: redo this lane's step as exact arithmetic
                _advance(W, S, i, h, False)
        for i in range((N_STATE + 2) * L):  # the next state and its heading trig take over
            if i < N_STATE * L:
                W[W_X + i] = W[W_XN + i]
            else:
                W[W_TRIG + i - N_STATE * L] = W[W_TRIG_NEXT + i - N_STATE * L]


@kernel_function
def _bounded(value):
    return 0.0 if value != value else min(max(value, -OBS_BOUND), OBS_BOUND)


@kernel_function
def _observe(W, S, i, t, ref_kind, refp, obs):
    """Observation row of robot i at t [s]; stores the reference at t for the next controller.
    Returns the squared position error [m²] and the heading error [rad]."""
    ref = tracking_reference(ref_kind, refp, t)
    store_rows(S, S_REF + i, ref, L)
    X = load_rows(W, W_X + i, N_STATE, L)
    cos_theta, sin_theta = mvec.cos_sin(X[2])
    x_e, y_e, theta_e, _, _ = posture_error(X[0], X[1], X[2], cos_theta, sin_theta, ref[0],
                                            ref[1], ref[2], ref[5], ref[6])
    values = (x_e, y_e, theta_e, X[5], X[6], ref[0], ref[1], ref[2], ref[3], ref[4])
    for j in range(N_OBS):
        obs[i, j] = _bounded(values[j])
    return x_e * x_e + y_e * y_e, theta_e


@kernel_function
def _restart(W, S, i, shared, obs):
    """Robot i back to its initial state and the controller's initial memory, at k = 0."""
    store_rows(W, W_X + i, load_rows(W, W_X0 + i, N_STATE, L), L)
    LOOP.rolling_start(W, i)  # with traction: the body's velocities too
    for j in range(N_MEMORY):  # the cascade's, the outer and the inner law's memory rows
        W[W_CM + j * L + i] = 0.0
    S[S_K + i] = 0.0
    S[S_PREV + i] = 0.0
    S[S_PREV + L + i] = 0.0
    _observe(W, S, i, 0.0, shared[3], shared[4], obs)


@kernel_function
def _outcome(W, S, i, shared, config, obs, reward, terminated, truncated, tau_out):
    """Stage 4 for robot i: k advances, the observation, reward and end-of-episode flags."""
    T, n_steps = shared[0], shared[2]
    k = S[S_K + i] + 1.0
    S[S_K + i] = k
    e2, theta_e = _observe(W, S, i, k * T, shared[3], shared[4], obs)
    scale = config[1]
    tau_r, tau_l = W[W_TAU + i], W[W_TAU + L + i]
    d_r = (tau_r - S[S_PREV + i]) / scale if k > 1.0 else 0.0
    d_l = (tau_l - S[S_PREV + L + i]) / scale if k > 1.0 else 0.0
    cost = (config[2] * e2 + config[3] * theta_e * theta_e
            + config[4] * ((tau_r / scale) ** 2 + (tau_l / scale) ** 2)
            + config[5] * (d_r * d_r + d_l * d_l))
    S[S_PREV + i] = tau_r
    S[S_PREV + L + i] = tau_l
    diverged = S[S_BAD + i] != 0.0 or not cost <= 1e300
    reward[i] = -config[7] if diverged else -cost
    terminated[i] = diverged or not math.sqrt(e2) <= config[6]
    truncated[i] = k >= n_steps
    tau_out[i, 0] = tau_r
    tau_out[i, 1] = tau_l


@kernel_function
def step_group(W, S, actions, reset, shared, lanes, config, out):
    """One control period for the group in ``W``/``S`` (see the module docstring)."""
    T, substeps, matched = shared[0], shared[1], shared[5]
    ext_samples, ext_cfg, schedule, n_sched = lanes
    obs, reward, terminated, truncated, tau_out = out
    for i in range(L):
        S[S_ACT + i] = min(max(actions[i, 0], -1.0), 1.0) * config[1]
        S[S_ACT + L + i] = min(max(actions[i, 1], -1.0), 1.0) * config[1]
    _control(W, S, T, config[0] != 0.0, schedule, n_sched)
    _inputs(W, S, T, ext_samples, ext_cfg)
    _plant(W, S, T, substeps, matched)
    for i in range(L):
        _outcome(W, S, i, shared, config, obs, reward, terminated, truncated, tau_out)
    for i in range(L):
        if reset[i]:
            _restart(W, S, i, shared, obs)
            reward[i] = 0.0
            terminated[i] = False
            truncated[i] = False


def _make_step(parallel: bool):
    groups = prange if parallel else range

    def step(W, S, actions, reset, shared, lanes, config, out):
        """Every group of the bank (``W``: (groups, N_W), ``S``: (groups, N_S)); the per-robot
        arrays (leading axis: groups × LANES robots) are sliced per group: actions (·, 2) in
        units of the torque scale, reset (·,) bool, lanes = (external torque samples (·, 2, n),
        their configuration (·, 3), schedules (·, rows, 3), row counts (·,)), out = (obs
        (·, N_OBS), reward (·,), terminated (·,), truncated (·,), applied torques (·, 2))."""
        ext_samples, ext_cfg, schedule, n_sched = lanes
        obs, reward, terminated, truncated, tau_out = out
        for g in groups(W.shape[0]):
            a = g * L
            b = a + L
            step_group(W[g], S[g], actions[a:b], reset[a:b], shared,
                       (ext_samples[a:b], ext_cfg[a:b], schedule[a:b], n_sched[a:b]), config,
                       (obs[a:b], reward[a:b], terminated[a:b], truncated[a:b], tau_out[a:b]))

    return step


step_serial = njit(cache=True, error_model="numpy")(_make_step(False))
step_parallel = njit(cache=True, parallel=True, error_model="numpy")(_make_step(True))
