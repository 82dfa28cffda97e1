"""The sampled-data loop: one definition for single runs, batches and fast mode.

Every control period T, at t_k = k T, for each run of a *lane group* of ``LANES`` runs: the
reference at t_k; the controller (``controller_step``: a cascade or an open-loop schedule) and,
with ``LIMITS``, the drive's limits, anti-windup and governor (``ddmr.kernel.saturation``),
with ``ACTUATORS``, the drivers' voltages (``ddmr.kernel.actuators``); the external torque,
the divergence check, the metrics accumulator and the recording policy; the plant over the
period in ``substeps`` RK4 steps (with ``DELAY`` or ``JITTER``, docs/timing.md, it holds the
torques of sample k − DELAY from a jittered substep on). Signals live structure-of-arrays in one
float64 buffer ``W`` (``ddmr.kernel.rows``). ``LANES = 1`` is a single run or one run of an
exact batch; ``LANES = 64`` is fast mode, where LLVM vectorises the loops over lanes, bit-equal
to exact mode (docs/architecture.md).

This module is also a template: ``ddmr.kernel.assemble`` writes one copy per *composition*
(outer and inner law, open loop or not, lanes, actuators, limits, timing, sensing) with the lines
between the two ``composition`` markers replaced. As it stands it is the thesis cascade with one lane.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ddmr.kernel.jit import kernel_function

# --- composition: begin
from ddmr.kernel.laws.outer.thesis_gftsm import LAW as OUTER
from ddmr.kernel.laws.inner.gftsmc_qr import LAW as INNER
OPEN_LOOP = False
LANES = 1
ACTUATORS = ANALYTIC = LIMITS = False  # motors, drivers; φ̈_d from the rates; limits
DELAY, JITTER = 0, False  # timing: computation delay [control periods]; jittered instants
SENSING, FIX_LAG = 0, 0  # 1: odometry, 2: EKF (docs/sensing.md); a pose fix's latency [periods]
TRACTION = False  # the wheels may slip (docs/traction.md)
# --- composition: end

from ddmr.kernel import mvec  # noqa: E402
from ddmr.kernel.actuators import DRIVE_CHANNELS, N_MOTOR, drive_sample, no_drive  # noqa: E402
from ddmr.kernel.accumulator import (METRIC_NAMES, N_ACC, metrics_finalize_into,  # noqa: E402
                                     metrics_initial, metrics_step, tracking_error_sample)
from ddmr.kernel.cascade import (clip_torque, computed_torque, no_rates,  # noqa: E402
                                 open_loop_torque, wheel_commands, wheel_references)
from ddmr.kernel.checks import TORQUE_LIMIT, first_bad, signal_value, suspect  # noqa: E402
from ddmr.kernel.disturbances import external_torque, matched_term  # noqa: E402
from ddmr.kernel.model.dynamics import (N_STATE, SERIES_SHIFT_LIMIT,  # noqa: E402
                                        sincos_shift, sincos_shift_series)
from ddmr.kernel.model.kinematics import body_velocity, posture_error, wheel_speeds  # noqa: E402
from ddmr.kernel.model.parameters import D, N_PARAMS, R  # noqa: E402
from ddmr.kernel.plant import rk4_increments  # noqa: E402
from ddmr.kernel.references import tracking_reference  # noqa: E402
from ddmr.kernel.rows import load_rows, store_rows  # noqa: E402
from ddmr.kernel.sensing import (EKF_CHANNELS, N_SENSE_MEM, ODOMETRY_CHANNELS,  # noqa: E402
                                 sense_step)
from ddmr.kernel.saturation import (LIMIT_CHANNELS, N_LIMITS, governed_reference,  # noqa: E402
                                    governor_rate, limit_commands, slew, unmet_share,
                                    windup_correction)
from ddmr.kernel.spending import (DRIVE_METRIC_NAMES, LIMIT_FLAGS, N_DRIVE_ACC,  # noqa: E402
                                  drive_finalize_into, drive_initial, drive_step)
from ddmr.kernel.traction import (N_TRACTION, TRACTION_CHANNELS, body_channels,  # noqa: E402
                                  traction_increments)

DRIVE_METRICS = LIMITS or ACTUATORS  # what the drive spends, and the share at each limit
METRICS = METRIC_NAMES + (DRIVE_METRIC_NAMES if DRIVE_METRICS else ())
N_METRICS = len(METRIC_NAMES)


@kernel_function
def _nothing(g, c):
    return ()


# --- the composition's sizes, from the law declarations --------------------------------------
outer_step = OUTER.step
inner_step = INNER.step
outer_prepare = OUTER.prepare if OUTER.prepare is not None else _nothing
outer_rates = OUTER.rates if OUTER.rates is not None else no_rates
inner_prepare = INNER.prepare if INNER.prepare is not None else _nothing
N_OG, N_OK, N_OM, N_OO = (len(OUTER.gains), OUTER.n_prepared, len(OUTER.memory),
                          len(OUTER.outputs))
N_IG, N_IK, N_IM, N_IO = (len(INNER.gains), INNER.n_prepared, len(INNER.memory),
                          len(INNER.outputs))
ACCELERATION = INNER.commands == "acceleration"
N_CM = 8  # cascade memory: φ_rd, φ_ld, φ̇_rd and φ̇_ld of the last step, φ̈_rd, φ̈_ld, started, guard
N_CFG = 4  # guard floor [rad], torque limit [N m], derivative filter [s], analytic φ̈_d (0/1)

# report channels (name, unit) of the cascade, the laws' outputs inserted where they belong
_REFERENCE_CHANNELS = (("x_d", "m"), ("y_d", "m"), ("theta_d", "rad"), ("v_d", "m/s"),
                       ("omega_d", "rad/s"), ("x_e", "m"), ("y_e", "m"), ("theta_e", "rad"),
                       ("v_c", "m/s"), ("omega_c", "rad/s"))
_WHEEL_CHANNELS = (("phi_r_d", "rad"), ("phi_l_d", "rad"), ("phi_r_d_dot", "rad/s"),
                   ("phi_l_d_dot", "rad/s"), ("phi_r_d_ddot", "rad/s^2"),
                   ("phi_l_d_ddot", "rad/s^2"), ("e_r", "rad"), ("e_l", "rad"))
_COMMAND_CHANNELS = (("tau_r_cmd", "N m"), ("tau_l_cmd", "N m"), ("guard_count", "1"))
if OPEN_LOOP:
    CHANNELS: tuple[tuple[str, str], ...] = ()
else:
    CHANNELS = (_REFERENCE_CHANNELS + tuple((o.name, o.unit) for o in OUTER.outputs)
                + _WHEEL_CHANNELS + tuple((o.name, o.unit) for o in INNER.outputs)
                + _COMMAND_CHANNELS)
N_CC = len(CHANNELS)  # the controller's channels; then the limits', the drivers', limit_torque
CHANNELS += ((LIMIT_CHANNELS if LIMITS else ()) + (DRIVE_CHANNELS if ACTUATORS else ())
             + ((("limit_torque", "1"),) if DRIVE_METRICS else ()))
CH_LIMIT_TORQUE = len(CHANNELS) - 1  # with DRIVE_METRICS
_SENSE_CHANNELS = EKF_CHANNELS if SENSING == 2 else ODOMETRY_CHANNELS if SENSING else ()
CH_SENSE = len(CHANNELS)
CHANNELS += _SENSE_CHANNELS  # the estimate and its error
N_SCH = len(_SENSE_CHANNELS)
CH_BODY = len(CHANNELS)
CHANNELS += TRACTION_CHANNELS if TRACTION else ()  # the body's velocities and the slip, last
N_TP = N_TRACTION if TRACTION else 0
N_CH = len(CHANNELS)
N_MOT, N_DRV = (N_MOTOR, 2) if ACTUATORS else (0, 0)  # motor constants; V or i of both wheels
N_LIM, N_LST = (N_LIMITS, 1) if LIMITS else (0, 0)  # limits' constants; σ [s]
N_DACC = N_DRIVE_ACC if DRIVE_METRICS else 0
N_LCH = len(LIMIT_CHANNELS) if LIMITS else 0
TIMING = DELAY > 0 or JITTER  # the plant holds HOLD (τ_r, τ_l, then V_r, V_l with motors)
N_HOLD = 2 + N_DRV if TIMING else 0
N_TIMING = N_HOLD * (1 + JITTER + DELAY)  # HOLD, PREV (the last period's) and the ring
N_SCFG, N_SEN = (8, N_SENSE_MEM) if SENSING else (0, 0)  # sensing constants; memory
_CHANNEL_INDEX = {name: j for j, (name, _) in enumerate(CHANNELS)}
# channels the metrics read (−1: none): the reference pose, the inner law's sliding pair, guard
CH_X_D = _CHANNEL_INDEX.get("x_d", -1)
CH_SLIDING_R = _CHANNEL_INDEX[INNER.sliding[0]] if INNER.sliding and not OPEN_LOOP else -1
CH_SLIDING_L = _CHANNEL_INDEX[INNER.sliding[1]] if INNER.sliding and not OPEN_LOOP else -1
CH_GUARD = _CHANNEL_INDEX.get("guard_count", -1)
CH_TAU_CMD = _CHANNEL_INDEX.get("tau_r_cmd", -1)  # then tau_l_cmd; and e_r, e_l; φ̇_rd, φ̇_ld
CH_E, CH_RD_DOT = _CHANNEL_INDEX.get("e_r", -1), _CHANNEL_INDEX.get("phi_r_d_dot", -1)
CH_FLAGS = tuple(_CHANNEL_INDEX.get(name, -1) for name in LIMIT_FLAGS)
CH_DRIVE = tuple(_CHANNEL_INDEX.get(name, -1) for name in ("i_r", "i_l", "V_r", "V_l"))

# --- the lane buffer: blocks of rows, each row LANES floats ------------------------------------
L = LANES
VM = mvec.PACKED if L == 1 else mvec.LANEWISE  # how the laws evaluate their transcendentals


def _layout(*blocks):
    out, row = {}, 0
    for name, size in blocks:
        out[name] = row * L
        row += size
    return out, row


_OFFSETS, N_ROWS = _layout(
    ("P", N_PARAMS), ("PN", N_PARAMS), ("X0", N_STATE), ("X", N_STATE), ("XN", N_STATE),
    ("OG", N_OG), ("OK", N_OK), ("IG", N_IG), ("IK", N_IK), ("CFG", N_CFG), ("CM", N_CM),
    ("OM", N_OM), ("IM", N_IM), ("ACC", N_ACC), ("TAU", 2), ("EXT", 2), ("CH", N_CH),
    ("TRIG", 2), ("TRIG_NEXT", 2), ("FLAGS", 3), ("MOT", N_MOT), ("VOLT", N_DRV),
    ("CUR", N_DRV), ("CUR_NEXT", N_DRV), ("LIM", N_LIM), ("LST", N_LST), ("DACC", N_DACC),
    ("HOLD", N_HOLD), ("PREV", N_HOLD if JITTER else 0), ("RING", DELAY * N_HOLD),
    ("SCFG", N_SCFG), ("SEN", N_SEN), ("FRING", 3 * FIX_LAG), ("TP", N_TP),
    ("BODY", 3 if TRACTION else 0))
# restarting a lane relies on CM-OM-IM, TAU-EXT being adjacent
W_P, W_PN, W_X0, W_X, W_XN = (_OFFSETS[k] for k in ("P", "PN", "X0", "X", "XN"))
W_OG, W_OK, W_IG, W_IK, W_CFG = (_OFFSETS[k] for k in ("OG", "OK", "IG", "IK", "CFG"))
W_CM, W_OM, W_IM, W_ACC = (_OFFSETS[k] for k in ("CM", "OM", "IM", "ACC"))
W_TAU, W_EXT, W_CH, W_TRIG, W_TRIG_NEXT = (_OFFSETS[k] for k in
                                          ("TAU", "EXT", "CH", "TRIG", "TRIG_NEXT"))
W_SUSPECT, W_BIG, W_ALIVE = _OFFSETS["FLAGS"], _OFFSETS["FLAGS"] + L, _OFFSETS["FLAGS"] + 2 * L
W_MOT, W_VOLT, W_CUR, W_CUR_NEXT = (_OFFSETS[k] for k in ("MOT", "VOLT", "CUR", "CUR_NEXT"))
W_LIM, W_LST, W_DACC = _OFFSETS["LIM"], _OFFSETS["LST"], _OFFSETS["DACC"]
W_HOLD, W_PREV, W_RING = _OFFSETS["HOLD"], _OFFSETS["PREV"], _OFFSETS["RING"]
W_SCFG, W_SEN, W_FRING = _OFFSETS["SCFG"], _OFFSETS["SEN"], _OFFSETS["FRING"]
W_TP, W_BODY = _OFFSETS["TP"], _OFFSETS["BODY"]  # traction constants; u, w, ω
W_APPLIED = W_HOLD if TIMING else W_TAU  # the torques the plant holds, and records
V_SHIFT = 2 * L if TIMING else W_VOLT - W_TAU  # from them to the voltages the motors hold
N_W = N_ROWS * L


# --- the cascade ------------------------------------------------------------------------------

@kernel_function
def cascade_step(t, X, cos_theta, sin_theta, ref, Pn, og, ok, ig, ik, cfg, cm, om, im, T, lim):
    """The cascade at sample time t [s] on state X (heading trig cos θ, sin θ), reference ref
    = (x_d, y_d, θ_d, v_d, ω_d, cos θ_d, sin θ_d, v̇_d, ω̇_d): reference → posture error →
    outer law (v_c, ω_c) → wheel-speed commands and desired angles, φ̈_d filtered or (cfg[3] ≠ 0)
    from the outer law's ``rates`` → inner law → torques, clipped to the torque limit. With
    ``LIMITS`` the commands φ̇_d keep the speed and acceleration limits of ``lim``. Returns
    (τ_r, τ_l, channels, cascade memory′, outer memory′, inner memory′, (speed limited,
    acceleration limited))."""
    x_d, y_d, theta_d, v_d, omega_d, cos_d, sin_d, v_d_dot, omega_d_dot = ref
    floor, limit, tau_f, _ = cfg  # cfg[3]: analytic φ̈_d, compiled in as ANALYTIC
    v, omega = body_velocity(Pn[R], Pn[D], X[5], X[6])
    x_e, y_e, theta_e, cos_e, sin_e = posture_error(X[0], X[1], X[2], cos_theta, sin_theta,
                                                    x_d, y_d, theta_d, cos_d, sin_d)
    outer_x = (x_e, y_e, theta_e, cos_e, sin_e, v_d, omega_d, v, omega)
    v_c, omega_c, outer_out, om_next = outer_step(VM, og, ok, outer_x, om, (t, T))
    rd_dot, ld_dot = wheel_commands(Pn, v_c, omega_c)
    flags = (0.0, 0.0)
    if LIMITS:  # from the last commands, or at the start from the wheels' speeds
        started = cm[6] != 0.0
        rd_dot, ld_dot, speed, accel = limit_commands(rd_dot, ld_dot, cm[2] if started else X[5],
                                                      cm[3] if started else X[6], lim, T)
        flags = (speed, accel)
    wheels, rd_dot, ld_dot, e_r, e_l, e_r_dot, e_l_dot = wheel_references(
        (cm[0], cm[1], cm[2], cm[3], cm[4], cm[5], cm[6]), X[3], X[4], X[5], X[6], T, tau_f,
        rd_dot, ld_dot)
    acc_rd = wheels[4]
    acc_ld = wheels[5]
    if ANALYTIC and flags[0] + flags[1] == 0.0:  # a limited command's rate is the filtered one
        v_c_dot, omega_c_dot = outer_rates(VM, og, ok, outer_x, (v_d_dot, omega_d_dot), om,
                                           (t, T, floor))
        acc_rd, acc_ld = wheel_speeds(Pn[R], Pn[D], v_c_dot, omega_c_dot)
    om = om_next
    cmd_r, cmd_l, inner_out, im, acts = inner_step(
        VM, ig, ik, (e_r, e_l, e_r_dot, e_l_dot, acc_rd, acc_ld, X[5], X[6], v_c, omega_c), im,
        (t, T, floor, limit), Pn)
    if ACCELERATION:
        tau_r, tau_l = computed_torque(Pn, cmd_r, cmd_l, X[5], X[6])
    else:
        tau_r, tau_l = cmd_r, cmd_l
    guard = cm[7] + acts
    channels = ((x_d, y_d, theta_d, v_d, omega_d, x_e, y_e, theta_e, v_c, omega_c) + outer_out
                + (wheels[0], wheels[1], rd_dot, ld_dot, acc_rd, acc_ld, e_r, e_l) + inner_out
                + (tau_r, tau_l, guard))
    cm = (wheels[0] + T * rd_dot, wheels[1] + T * ld_dot, wheels[2], wheels[3], acc_rd, acc_ld,
          wheels[6], guard)
    return clip_torque(tau_r, limit), clip_torque(tau_l, limit), channels, cm, om, im, flags


# --- the group loop ---------------------------------------------------------------------------

@kernel_function
def _controller_stage(W, t, T, ref, schedule, n_sched, ref_kind, refp, k, sense):
    """Stage 2 for every lane: the controller, its report channels and the suspect flag; with
    ``SENSING`` the controller sees the estimate X̂ (``_sense``), the plant the truth X."""
    for i in range(L):
        X = load_rows(W, W_X + i, N_STATE, L)
        cos_theta, sin_theta = mvec.cos_sin(X[2])
        W[W_TRIG + i] = cos_theta
        W[W_TRIG + L + i] = sin_theta
        Xc, cos_c, sin_c = X, cos_theta, sin_theta
        if SENSING:
            Xc = _sense(W, i, k, T, X, sense[i, k])
            cos_c, sin_c = mvec.cos_sin(Xc[2])
        lim = load_rows(W, W_LIM + i, N_LIM, L)
        flags = (0.0, 0.0)
        rate = 1.0
        if OPEN_LOOP:
            tau_r, tau_l = open_loop_torque(schedule[i], n_sched[i], t)
            channels = ()
        else:
            seen = ref
            if LIMITS and lim[5] != 0.0:  # the reference at this lane's virtual time σ
                at = tracking_reference(ref_kind, refp, W[W_LST + i])
                rate = governor_rate(lim, t, W[W_LST + i], Xc[0], Xc[1], at[0], at[1])
                seen = governed_reference(at, rate)
            tau_r, tau_l, channels, cm, om, im, flags = cascade_step(
                t, Xc, cos_c, sin_c, seen, load_rows(W, W_PN + i, N_PARAMS, L),
                load_rows(W, W_OG + i, N_OG, L), load_rows(W, W_OK + i, N_OK, L),
                load_rows(W, W_IG + i, N_IG, L), load_rows(W, W_IK + i, N_IK, L),
                load_rows(W, W_CFG + i, N_CFG, L), load_rows(W, W_CM + i, N_CM, L),
                load_rows(W, W_OM + i, N_OM, L), load_rows(W, W_IM + i, N_IM, L), T, lim)
            store_rows(W, W_CM + i, cm, L)
            store_rows(W, W_OM + i, om, L)
            store_rows(W, W_IM + i, im, L)
            store_rows(W, W_CH + i, channels, L)
            if LIMITS:  # channels and metrics are of the true reference
                store_rows(W, W_CH + i, ref[:5], L)
        slewed = 0.0
        if LIMITS:  # the drive slews the torque from the one it held
            tau_r, slew_r = slew(tau_r, W[W_TAU + i], lim, T)
            tau_l, slew_l = slew(tau_l, W[W_TAU + L + i], lim, T)
            slewed = max(slew_r, slew_l)
        delivered = (tau_r, tau_l)
        if ACTUATORS:  # the driver's voltages for these torques, and the currents
            drive, delivered = drive_sample(load_rows(W, W_MOT + i, N_MOT, L), tau_r, tau_l,
                                            X[5], X[6], W[W_CUR + i], W[W_CUR + L + i])
            store_rows(W, W_VOLT + i, drive[:2], L)
            store_rows(W, W_CH + (N_CC + N_LCH) * L + i, drive, L)
        if LIMITS:
            _windup(W, i, t, T, rate, lim, channels, Xc, delivered, (slewed,) + flags)
        if DRIVE_METRICS:  # a torque command beyond the cascade's limit
            W[W_CH + CH_LIMIT_TORQUE * L + i] = _torque_cut(channels, W[W_CFG + L + i])
        W[W_TAU + i] = tau_r
        W[W_TAU + L + i] = tau_l
        W[W_SUSPECT + i] = suspect(X, tau_r, tau_l, channels)
        if TRACTION:
            store_rows(W, W_CH + CH_BODY * L + i, body_channels(
                load_rows(W, W_P + i, N_PARAMS, L), load_rows(W, W_TP + i, N_TP, L), X,
                W[W_BODY + i], W[W_BODY + L + i], W[W_BODY + 2 * L + i]), L)


@kernel_function
def _sense(W, i, k, T, X, noise):
    """Lane i's sensors and estimator at sample k (``ddmr.kernel.sensing.sense_step``): the
    estimate's channels, and X̂. The fix arriving now measured the true pose FIX_LAG samples
    ago, kept in a ring."""
    then = (X[0], X[1], X[2])
    if FIX_LAG > 0:
        slot = W_FRING + (k % max(FIX_LAG, 1)) * 3 * L + i
        if k >= FIX_LAG:
            then = (W[slot], W[slot + L], W[slot + 2 * L])
        store_rows(W, slot, (X[0], X[1], X[2]), L)
    Xc, mem, channels = sense_step(load_rows(W, W_SEN + i, N_SEN, L), X, k, T, noise,
                                   load_rows(W, W_SCFG + i, N_SCFG, L), W[W_PN + R * L + i],
                                   W[W_PN + D * L + i], then)
    store_rows(W, W_SEN + i, mem, L)
    store_rows(W, W_CH + CH_SENSE * L + i, channels[:N_SCH], L)
    return Xc


if CH_TAU_CMD >= 0:
    @kernel_function
    def _torque_cut(channels, limit):
        """1 when a wheel's torque command is beyond the cascade's limit [N m], else 0."""
        cut = max(abs(channels[CH_TAU_CMD]), abs(channels[CH_TAU_CMD + 1])) > limit
        return 1.0 if cut else 0.0
else:
    @kernel_function
    def _torque_cut(channels, limit):
        return 0.0


@kernel_function
def _windup(W, i, t, T, rate, lim, channels, X, delivered, flags):
    """Lane i's anti-windup on its next desired wheel angles, its governor's σ, and the limits'
    report channels (σ, undelivered shares u_r, u_l, torque rate, speed, acceleration)."""
    u_r = unmet_share(channels[CH_TAU_CMD], delivered[0])
    u_l = unmet_share(channels[CH_TAU_CMD + 1], delivered[1])
    W[W_CM + i] += windup_correction(lim, T, channels[CH_TAU_CMD], delivered[0],
                                     channels[CH_E], channels[CH_RD_DOT] - X[5])
    W[W_CM + L + i] += windup_correction(lim, T, channels[CH_TAU_CMD + 1], delivered[1],
                                         channels[CH_E + 1], channels[CH_RD_DOT + 1] - X[6])
    sigma = W[W_LST + i] if lim[5] != 0.0 else t  # without a governor, σ is t
    store_rows(W, W_CH + N_CC * L + i, (sigma, u_r, u_l) + flags, L)
    W[W_LST + i] = sigma + T * rate


@kernel_function
def _metrics_stage(W, k, t, T, ref, mcfg):
    """Stage 3b for every lane still running: fold this sample into the accumulator."""
    for i in range(L):
        X = load_rows(W, W_X + i, N_STATE, L)
        if OPEN_LOOP:
            pos = math.nan
            head = math.nan
        else:
            pos, head = tracking_error_sample(X[0], X[1], X[2], ref[0], ref[1], ref[2])
        s_r = W[W_CH + CH_SLIDING_R * L + i] if CH_SLIDING_R >= 0 else math.nan
        s_l = W[W_CH + CH_SLIDING_L * L + i] if CH_SLIDING_L >= 0 else math.nan
        guard = W[W_CH + CH_GUARD * L + i] if CH_GUARD >= 0 else math.nan
        old = load_rows(W, W_ACC + i, N_ACC, L)
        new = metrics_step(old, k, t, T, pos, head, W[W_APPLIED + i], W[W_APPLIED + L + i], X[5],
                           X[6], s_r, s_l, guard, mcfg)
        store_rows(W, W_ACC + i, new if W[W_ALIVE + i] != 0.0 else old, L)
        if DRIVE_METRICS:
            old = load_rows(W, W_DACC + i, N_DACC, L)
            flags = (_channel(W, i, CH_FLAGS[0]), _channel(W, i, CH_FLAGS[1]),
                     _channel(W, i, CH_FLAGS[2]), _channel(W, i, CH_FLAGS[3]),
                     _channel(W, i, CH_FLAGS[4]), _channel(W, i, CH_FLAGS[5]))
            new = drive_step(old, k, T, flags, _channel(W, i, CH_DRIVE[0]),
                             _channel(W, i, CH_DRIVE[1]), _channel(W, i, CH_DRIVE[2]),
                             _channel(W, i, CH_DRIVE[3]), _resistance(W, i))
            store_rows(W, W_DACC + i, new if W[W_ALIVE + i] != 0.0 else old, L)


@kernel_function
def _channel(W, i, j):
    """Lane i's channel j, NaN for j = −1 (a channel this composition has not)."""
    return W[W_CH + j * L + i] if j >= 0 else math.nan


if ACTUATORS:
    @kernel_function
    def _lane_drive(W, i, src):
        """Lane i's motors: constants, the voltages held with the torques at src, currents,
        external torques."""
        return (load_rows(W, W_MOT + i, N_MOT, L), W[src + V_SHIFT + i],
                W[src + V_SHIFT + L + i], W[W_CUR + i], W[W_CUR + L + i], W[W_EXT + i],
                W[W_EXT + L + i])

    @kernel_function
    def _resistance(W, i):
        return W[W_MOT + i]  # R [Ω], the first motor constant
else:
    @kernel_function
    def _lane_drive(W, i, src):
        return no_drive(W, i)

    @kernel_function
    def _resistance(W, i):
        return math.nan


@kernel_function
def _lane_step(W, i, series, dst, trig_dst, rho, h, src):
    """One RK4 step of lane i from its state and trig into the blocks at dst and trig_dst (the
    currents into CUR_NEXT) under the torques held at src (``W_APPLIED``, or ``W_PREV``);
    ``series``: angle additions by the series only. Returns |d|."""
    X = load_rows(W, W_X + i, N_STATE, L)
    c1 = W[W_TRIG + i]
    s1 = W[W_TRIG + L + i]
    if TRACTION:
        return _traction_lane_step(W, i, X, c1, s1, dst, trig_dst, rho, h, src)
    inc = rk4_increments(load_rows(W, W_P + i, N_PARAMS, L), c1, s1, X[5], X[6],
                         W[src + i] + W[W_EXT + i], W[src + L + i] + W[W_EXT + L + i],
                         rho[0], rho[1], rho[2], rho[3], rho[4], rho[5], h, series,
                         _lane_drive(W, i, src))
    store_rows(W, dst + i, (X[0] + inc[0], X[1] + inc[1], X[2] + inc[2], X[3] + inc[3],
                            X[4] + inc[4], X[5] + inc[5], X[6] + inc[6]), L)
    if series:
        c_next, s_next = sincos_shift_series(c1, s1, inc[2])
    else:
        c_next, s_next = sincos_shift(c1, s1, inc[2])
    W[trig_dst + i] = c_next
    W[trig_dst + L + i] = s_next
    if ACTUATORS:
        W[W_CUR_NEXT + i] = inc[8]
        W[W_CUR_NEXT + L + i] = inc[9]
    return inc[7]


@kernel_function
def _traction_lane_step(W, i, X, c1, s1, dst, trig_dst, rho, h, src):
    """``_lane_step`` of the slipping plant (``ddmr.kernel.traction``) on X and the body's
    velocities, which it updates in place; library trig for the stages (never redone: 0)."""
    Z, c_next, s_next, i_r, i_l = traction_increments(
        load_rows(W, W_P + i, N_PARAMS, L), load_rows(W, W_TP + i, N_TP, L), c1, s1,
        X + load_rows(W, W_BODY + i, 3, L), W[src + i] + W[W_EXT + i],
        W[src + L + i] + W[W_EXT + L + i], rho, h, _lane_drive(W, i, src))
    store_rows(W, dst + i, Z[:7], L)
    store_rows(W, W_BODY + i, Z[7:], L)
    W[trig_dst + i] = c_next
    W[trig_dst + L + i] = s_next
    if ACTUATORS:
        W[W_CUR_NEXT + i] = i_r
        W[W_CUR_NEXT + L + i] = i_l
    return 0.0


@kernel_function
def _plant_stage(W, t, h, substeps, matched, jitter, k):
    """Stage 4: RK4 substeps under the held torques (plus the external torque) for every lane;
    with ``JITTER`` lane i holds the last period's for the first jitter[i, k] substeps.

    The angle additions always take the series (``rk4_increments(…, True)``, which vectorises);
    a lane whose shift exceeded ``SERIES_SHIFT_LIMIT`` has its step redone with the library's
    cos and sin, as ``rk4_increments(…, False)`` takes them."""
    half = 0.5 * h
    for j in range(substeps):
        tj = t + j * h
        rho = (matched_term(matched, 0, tj), matched_term(matched, 1, tj),
               matched_term(matched, 0, tj + half), matched_term(matched, 1, tj + half),
               matched_term(matched, 0, tj + h), matched_term(matched, 1, tj + h))
        if L == 1:  # one run: no lanes to keep in step, take the library's trig where needed
            _lane_step(W, 0, False, W_X, W_TRIG, rho, h, _held(jitter, 0, k, j))
        else:
            for i in range(L):
                big = _lane_step(W, i, True, W_XN, W_TRIG_NEXT, rho, h, _held(jitter, i, k, j))
                W[W_BIG + i] = 1.0 if big > SERIES_SHIFT_LIMIT else 0.0
            for i in range(L):
                if W[W_BIG + i] != 0.0:  # a fast turn: redo this lane's step as exact arithmetic
                    _lane_step(W, i, False, W_XN, W_TRIG_NEXT, rho, h, _held(jitter, i, k, j))
            for i in range(N_STATE * L):
                W[W_X + i] = W[W_XN + i]
            for i in range(2 * L):
                W[W_TRIG + i] = W[W_TRIG_NEXT + i]
        for i in range(N_DRV * L):
            W[W_CUR + i] = W[W_CUR_NEXT + i]


@kernel_function
def _held(jitter, i, k, j):
    """Where lane i's plant finds its torques in substep j of period k: ``W_PREV`` before its
    jittered control instant (substep jitter[i, k]), else ``W_APPLIED``."""
    if JITTER and j < jitter[i, k]:
        return W_PREV
    return W_APPLIED


@kernel_function
def _timing_stage(W, k):
    """Stage 2b with ``TIMING``: the torques (and voltages) computed at sample k enter the ring
    of the last ``DELAY`` ones, and the plant holds those of sample k − DELAY (zero before the
    first); with ``JITTER`` the pair held over the last period is kept in PREV."""
    for i in range(L):
        for j in range(N_HOLD):
            if JITTER:
                W[W_PREV + j * L + i] = W[W_HOLD + j * L + i]
            new = W[W_TAU + j * L + i] if j < 2 else W[W_VOLT + (j - 2) * L + i]
            if DELAY > 0:
                slot = W_RING + ((k % max(DELAY, 1)) * N_HOLD + j) * L + i
                W[W_HOLD + j * L + i] = W[slot]
                W[slot] = new
            else:
                W[W_HOLD + j * L + i] = new


@kernel_function
def _restart_stopped(W):
    """A stopped lane restarts from its initial state so that it stays finite (it is no longer
    read)."""
    for i in range(L):
        if W[W_ALIVE + i] == 0.0:
            for j in range(N_STATE):
                W[W_X + j * L + i] = W[W_X0 + j * L + i]
            for j in range(N_CM + N_OM + N_IM):  # adjacent blocks: CM, OM, IM
                W[W_CM + j * L + i] = 0.0
            for j in range(4):  # TAU and EXT
                W[W_TAU + j * L + i] = 0.0
            W[W_TRIG + i] = 1.0
            W[W_TRIG + L + i] = 0.0
            for j in range(N_DRV):
                W[W_CUR + j * L + i] = 0.0
            rolling_start(W, i)
            for j in range(N_LST):  # σ
                W[W_LST + j * L + i] = 0.0
            for j in range(N_TIMING):  # adjacent blocks: HOLD, PREV, RING
                W[W_HOLD + j * L + i] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def run_group(W, shared, lanes, recording, out):
    """Run one lane group whose per-lane inputs are packed in ``W`` (``pack_lane``).

    ``shared`` = (T [s], substeps, n_steps, reference kind, reference vector, matched (4,)),
    ``lanes`` = (external torque samples (LANES, 2, n) [N m], their (LANES, 3) configuration,
    open-loop schedules (LANES, n, 3), their row counts (LANES,), with ``JITTER`` the substep of
    each lane's control instant in each period (LANES, n_steps + 1), else (LANES, 0), with
    ``SENSING`` the sensors' draws (LANES, n_steps + 1, 7), else (LANES, 0, 7)),
    ``recording`` = (decimate (0: no traces), accumulate metrics (bool), metrics configuration, and the trace arrays
    X (LANES, rows, 7), τ (LANES, rows, 2), τ_ext (LANES, rows, 2), channels (LANES, rows,
    N_CH)), ``out`` = (samples simulated (LANES,), bad signal (LANES,; −1: none; else its index
    in ``first_bad``'s order: inputs, state, torques, channels), the bad signal's value
    (LANES,), final state (LANES, 7), metrics (LANES, len(METRICS))). The loop allocates nothing (compiled without reference counting).
    """
    T, substeps, n_steps, ref_kind, refp, matched = shared
    ext_samples, ext_cfg, schedule, n_sched, jitter, sense = lanes
    decimate, accumulate, mcfg, rec_X, rec_tau, rec_ext, rec_ch = recording
    out_rows, out_bad, out_value, out_X, out_metrics = out
    has_ext = ext_samples.shape[2] > 0
    h = T / substeps
    ref = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    for k in range(n_steps + 1):
        t = k * T
        if not OPEN_LOOP:
            ref = tracking_reference(ref_kind, refp, t)
        _controller_stage(W, t, T, ref, schedule, n_sched, ref_kind, refp, k, sense)
        if TIMING:
            _timing_stage(W, k)
        n_alive = 0
        for i in range(L):
            if W[W_ALIVE + i] == 0.0:
                continue
            ext_r = external_torque(ext_samples[i], ext_cfg[i], 0, t) if has_ext else 0.0
            ext_l = external_torque(ext_samples[i], ext_cfg[i], 1, t) if has_ext else 0.0
            W[W_EXT + i] = ext_r
            W[W_EXT + L + i] = ext_l
            if decimate > 0 and k % decimate == 0:
                _record(W, i, k // decimate, ext_r, ext_l, rec_X, rec_tau, rec_ext, rec_ch)
            if W[W_SUSPECT + i] != 0.0 or not max(abs(ext_r), abs(ext_l)) <= TORQUE_LIMIT:
                X = load_rows(W, W_X + i, N_STATE, L)
                channels = load_rows(W, W_CH + i, N_CH, L)
                bad = first_bad(X, W[W_TAU + i], W[W_TAU + L + i], ext_r, ext_l, channels)
                if bad >= 0:
                    W[W_ALIVE + i] = 0.0
                    out_rows[i] = k + 1
                    out_bad[i] = bad
                    out_value[i] = signal_value(X, W[W_TAU + i], W[W_TAU + L + i], ext_r, ext_l,
                                                channels, bad)
                    for j in range(N_STATE):
                        out_X[i, j] = W[W_X + j * L + i]
                    continue
            n_alive += 1
        if accumulate:
            _metrics_stage(W, k, t, T, ref, mcfg)
        if k == n_steps or n_alive == 0:
            break
        _restart_stopped(W)
        _plant_stage(W, t, h, substeps, matched, jitter, k)
    for i in range(L):
        if W[W_ALIVE + i] != 0.0:
            out_rows[i] = n_steps + 1
            out_bad[i] = -1
            out_value[i] = 0.0
            for j in range(N_STATE):
                out_X[i, j] = W[W_X + j * L + i]
        if accumulate and W[W_ACC + i] > 0.0:  # samples accumulated
            metrics_finalize_into(load_rows(W, W_ACC + i, N_ACC, L), out_metrics[i])
            if DRIVE_METRICS:
                drive_finalize_into(load_rows(W, W_DACC + i, N_DACC, L), out_metrics[i, 0],
                                    out_metrics[i, N_METRICS:])
        else:
            for j in range(len(METRICS)):
                out_metrics[i, j] = math.nan


@kernel_function
def _record(W, i, row, ext_r, ext_l, rec_X, rec_tau, rec_ext, rec_ch):
    for j in range(N_STATE):
        rec_X[i, row, j] = W[W_X + j * L + i]
    rec_tau[i, row, 0] = W[W_APPLIED + i]
    rec_tau[i, row, 1] = W[W_APPLIED + L + i]
    rec_ext[i, row, 0] = ext_r
    rec_ext[i, row, 1] = ext_l
    for j in range(N_CH):
        rec_ch[i, row, j] = W[W_CH + j * L + i]


# --- packing the inputs of one lane -----------------------------------------------------------

@kernel_function
def rolling_start(W, i):
    """With ``TRACTION``, lane i's body velocities at its initial state: rolling, u and ω from
    the wheels' speeds, no sideways motion."""
    if TRACTION:
        r, d = W[W_P + R * L + i], W[W_P + D * L + i]
        wr, wl = W[W_X0 + 5 * L + i], W[W_X0 + 6 * L + i]
        store_rows(W, W_BODY + i, (0.5 * r * (wr + wl), 0.0, 0.5 * r * (wr - wl) / d), L)


@njit(cache=True)
def pack_lane(W, i, P, Pn, X0, og, ig, cfg, T):
    """Write run ``i``'s inputs into lane i of ``W`` (zeros elsewhere in its rows): parameters,
    initial state, gains and the constants the laws prepare from them, cascade options
    (guard floor, torque limit, filter, analytic φ̈_d) [rad, N m, s, 1]; T [s] is the control
    period."""
    for j in range(N_PARAMS):
        W[W_P + j * L + i] = P[j]
        W[W_PN + j * L + i] = Pn[j]
    for j in range(N_STATE):
        W[W_X0 + j * L + i] = X0[j]
        W[W_X + j * L + i] = X0[j]
    for j in range(N_OG):
        W[W_OG + j * L + i] = og[j]
    for j in range(N_IG):
        W[W_IG + j * L + i] = ig[j]
    for j in range(N_CFG):
        W[W_CFG + j * L + i] = cfg[j]
    if not OPEN_LOOP:
        context = (0.0, T)
        store_rows(W, W_OK + i, outer_prepare(load_rows(W, W_OG + i, N_OG, L), context), L)
        context = (0.0, T, cfg[0], cfg[1])
        store_rows(W, W_IK + i, inner_prepare(load_rows(W, W_IG + i, N_IG, L), context), L)
    store_rows(W, W_ACC + i, metrics_initial(), L)
    if DRIVE_METRICS:
        store_rows(W, W_DACC + i, drive_initial(), L)
    for j in range(N_MOT):  # the motor constants follow the cascade's in cfg, then the limits'
        W[W_MOT + j * L + i] = cfg[N_CFG + j]
    for j in range(N_LIM):
        W[W_LIM + j * L + i] = cfg[N_CFG + N_MOT + j]
    for j in range(N_SCFG):  # then the sensing constants, and the traction constants
        W[W_SCFG + j * L + i] = cfg[N_CFG + N_MOT + N_LIM + j]
    for j in range(N_TP):
        W[W_TP + j * L + i] = cfg[N_CFG + N_MOT + N_LIM + N_SCFG + j]
    rolling_start(W, i)
    W[W_TRIG + i] = 1.0
    W[W_ALIVE + i] = 1.0


# --- many runs --------------------------------------------------------------------------------

def _make_batch(parallel: bool):
    loop = prange if parallel else range

    def run_batch(P, Pn, X0, og, ig, cfg, shared, ext_samples, ext_cfg, schedule, n_sched,
                  jitter, sense, recording, out):
        """Run every group of ``LANES`` consecutive runs, in parallel threads when compiled so.
        The per-run arrays (leading axis: runs, a multiple of ``LANES``; the caller pads) are
        ``run_group``'s, stacked; so are the trace and output arrays of ``recording`` and
        ``out``."""
        decimate, accumulate, mcfg, rec_X, rec_tau, rec_ext, rec_ch = recording
        out_rows, out_bad, out_value, out_X, out_metrics = out
        traces = decimate > 0
        for g in loop(P.shape[0] // L):
            a = g * L
            b = a + L
            W = np.zeros(N_W)
            for i in range(L):
                pack_lane(W, i, P[a + i], Pn[a + i], X0[a + i], og[a + i], ig[a + i],
                          cfg[a + i], shared[0])
            group_recording = (decimate, accumulate, mcfg,
                               rec_X[a:b] if traces else rec_X[:L],
                               rec_tau[a:b] if traces else rec_tau[:L],
                               rec_ext[a:b] if traces else rec_ext[:L],
                               rec_ch[a:b] if traces else rec_ch[:L])
            run_group(W, shared, (ext_samples[a:b], ext_cfg[a:b], schedule[a:b], n_sched[a:b],
                                  jitter[a:b], sense[a:b]), group_recording, (out_rows[a:b], out_bad[a:b], out_value[a:b],
                                        out_X[a:b], out_metrics[a:b]))

    return run_batch


run_batch_parallel = njit(cache=True, parallel=True)(_make_batch(True))
run_batch_serial = njit(cache=True)(_make_batch(False))


@njit(cache=True)
def run_single(P, Pn, X0, og, ig, cfg, shared, lanes, recording, out):
    """One run in lane 0 (with ``LANES = 1``: the single-run kernel of ``ddmr.sim.simulate``)."""
    W = np.zeros(N_W)
    for i in range(L):
        pack_lane(W, i, P, Pn, X0, og, ig, cfg, shared[0])
    run_group(W, shared, lanes, recording, out)
