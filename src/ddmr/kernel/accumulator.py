"""The per-run metrics accumulator of the compiled loop.

The time-domain metrics are written once, as a compiled accumulator that sees one control sample
at a time and keeps a small float64 state vector (``N_ACC`` floats, well under 1 kB):

    acc = metrics_init()
    for k, t_k in enumerate(t):
        metrics_update(acc, k, t_k, T, pos_err_k, head_err_k, tau_r_k, tau_l_k,
                       phi_r_dot_k, phi_l_dot_k, s_r_k, s_l_k, guard_k, cfg)
    values = metrics_finalize(acc)          # float64, names in METRIC_NAMES, NaN = "none"

so the loop computes the same numbers whatever it records (``ddmr.analysis.metrics`` runs the
same update over a result's rows when it has them all, and adds the measures that need the whole
trace: spectral chattering share, the eq 2.40 finite-time bounds).

Discretisation. Row k is the sample at t_k; the torque chosen there is held over [t_k, t_k + T)
(zero-order hold). Every integral ∫₀^{t_N} f dt is the left rectangle rule Σ_{k<N} f_k T, i.e.
each sample's value is held over the period after it; the last sample (t_N, whose torque is never
applied) contributes nothing. The run's duration is t_N − t_0. See ``docs/metrics.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ddmr.kernel.jit import kernel_function

from ddmr.kernel.model.kinematics import wrap_angle
from ddmr.kernel.surfaces import sign

__all__ = [
    "METRIC_NAMES", "METRIC_UNITS", "N_METRICS", "TRACKING_METRICS", "SLIDING_METRICS", "N_ACC",
    "metrics_config", "metrics_init", "metrics_initial", "metrics_update", "metrics_step",
    "metrics_finalize", "metrics_finalize_into", "tracking_error_sample", "enter_and_stay",
    "accumulate_trace", "tracking_error_trace", "enter_and_stay_trace",
]

# --- configuration vector -----------------------------------------------------------------
_C_POS_TOL, _C_HEAD_TOL, _C_S_BAND = range(3)


def metrics_config(pos_tol: float = 0.01, head_tol: float = 0.01,
                   s_band: float = 0.1) -> np.ndarray:
    """Thresholds the accumulator uses: position tolerance [m], heading tolerance [rad], sliding
    band b [rad/s] for the reaching time."""
    for name, value in (("pos_tol", pos_tol), ("head_tol", head_tol), ("s_band", s_band)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return np.array([pos_tol, head_tol, s_band], dtype=np.float64)


# --- accumulator slots ----------------------------------------------------------------------
(_N, _T0, _TL, _POS, _HEAD, _ENT_POS, _ENT_HEAD, _IAE, _ISE, _ITAE,
 _PK_R, _PK_L, _PK1_R, _PK1_L, _SQ_R, _SQ_L, _EN_R, _EN_L, _TV_R, _TV_L, _TV1_R, _TV1_L,
 _TAU_R, _TAU_L, _PHD_R, _PHD_L, _SG_R, _SG_L, _SW_R, _SW_L, _ENT_SR, _ENT_SL, _GUARD,
 _TPREV) = range(34)
N_ACC = 34

METRIC_NAMES = (
    "duration",                    # t_N − t_0 [s]
    "final_position_error",        # |p(t_N) − p_d(t_N)| [m]
    "final_heading_error",         # |wrap(θ_d − θ)| at t_N [rad]
    "time_position_within",        # enter-and-stay time of position error ≤ pos_tol [s]
    "time_heading_within",         # enter-and-stay time of heading error ≤ head_tol [s]
    "iae_position",                # ∫|e_p| dt [m s]
    "ise_position",                # ∫e_p² dt [m² s]
    "itae_position",               # ∫t|e_p| dt [m s²]
    "rms_position_error",          # sqrt(ISE / duration) [m]
    "peak_tau_r", "peak_tau_l",    # max_k |τ_k| [N m]
    "peak_tau_r_after_first", "peak_tau_l_after_first",  # max_{k≥1} |τ_k| [N m]
    "rms_tau_r", "rms_tau_l",      # sqrt(∫τ² dt / duration) [N m]
    "energy_r", "energy_l", "energy",  # ∫|τ φ̇| dt [J]
    "chattering_r", "chattering_l",  # Σ_{k≥1}|τ_k − τ_{k−1}| / duration [N m/s]
    "chattering_r_after_first", "chattering_l_after_first",  # Σ_{k≥2}… / (duration − T) [N m/s]
    "switching_rate_r", "switching_rate_l",  # sign changes of s per second [1/s]
    "reaching_time_r", "reaching_time_l",    # enter-and-stay time of |s| < s_band [s]
    "guard_count",                 # final value of the G′ guard counter [1]
)
METRIC_UNITS = dict(zip(METRIC_NAMES, (
    "s", "m", "rad", "s", "s", "m s", "m^2 s", "m s^2", "m",
    "N m", "N m", "N m", "N m", "N m", "N m", "J", "J", "J",
    "N m/s", "N m/s", "N m/s", "N m/s", "1/s", "1/s", "s", "s", "1")))
N_METRICS = len(METRIC_NAMES)
# metrics that need a reference (absent for open-loop runs)
TRACKING_METRICS = ("final_position_error", "final_heading_error", "time_position_within",
                    "time_heading_within", "iae_position", "ise_position", "itae_position",
                    "rms_position_error")
# metrics that need the inner sliding variables and guard counter (absent for open-loop runs)
SLIDING_METRICS = ("switching_rate_r", "switching_rate_l", "reaching_time_r",
                   "reaching_time_l", "guard_count")


@njit(cache=True)
def metrics_init():
    """A fresh accumulator state (float64, ``N_ACC`` slots)."""
    acc = np.zeros(N_ACC)
    acc[_ENT_POS] = math.nan
    acc[_ENT_HEAD] = math.nan
    acc[_ENT_SR] = math.nan
    acc[_ENT_SL] = math.nan
    return acc


@kernel_function
def metrics_initial():
    """A fresh accumulator state as an ``N_ACC``-tuple (``metrics_init`` as values)."""
    nan = math.nan
    return (0.0, 0.0, 0.0, 0.0, 0.0, nan, nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan, nan, 0.0,
            0.0)


@kernel_function
def tracking_error_sample(x, y, theta, x_d, y_d, theta_d):
    """(position error [m], heading error [rad]) of one sample: |(x, y) − (x_d, y_d)| and
    |wrap(θ_d − θ)|, wrap into (−π, π] (``kinematics.wrap_angle``). Written with √ and floor
    so that a loop over the fast mode's lanes vectorises it."""
    dx = x_d - x
    dy = y_d - y
    return math.sqrt(dx * dx + dy * dy), abs(wrap_angle(theta_d - theta))


@njit(cache=True)
def tracking_error_trace(x, y, theta, x_d, y_d, theta_d):
    n = x.shape[0]
    pos = np.empty(n)
    head = np.empty(n)
    for k in range(n):
        pos[k], head[k] = tracking_error_sample(x[k], y[k], theta[k], x_d[k], y_d[k],
                                                theta_d[k])
    return pos, head


@kernel_function
def enter_and_stay(entry, t, inside):
    """One step of an enter-and-stay timer: the time [s] of the first sample of the current
    unbroken run of ``inside`` samples, NaN while outside. Start from ``entry = NaN``."""
    if not inside:
        return math.nan
    if math.isnan(entry):
        return t
    return entry


@kernel_function
def metrics_step(acc, k, t, T, pos_err, head_err, tau_r, tau_l, phi_r_dot, phi_l_dot, s_r, s_l,
                 guard, cfg):
    """``metrics_update`` as a pure function: the accumulator as an ``N_ACC``-tuple in, the
    updated tuple out (the batch kernel's lanes call it on values kept in registers)."""
    (n, t0, tl, pos, head, ent_pos, ent_head, iae, ise, itae,
     pk_r, pk_l, pk1_r, pk1_l, sq_r, sq_l, en_r, en_l, tv_r, tv_l, tv1_r, tv1_l,
     tau_r_prev, tau_l_prev, phd_r, phd_l, sg_r, sg_l, sw_r, sw_l, ent_sr, ent_sl, _,
     t_prev) = acc
    w = T if k > 0 else 0.0
    if k == 0:
        t0 = t
        t_prev = t
    # integrals of the previous sample, held over [t_{k−1}, t_k)
    iae = iae + w * abs(pos)
    ise = ise + w * pos * pos
    itae = itae + w * t_prev * abs(pos)
    sq_r = sq_r + w * tau_r_prev * tau_r_prev
    sq_l = sq_l + w * tau_l_prev * tau_l_prev
    en_r = en_r + w * abs(tau_r_prev * phd_r)
    en_l = en_l + w * abs(tau_l_prev * phd_l)
    # total variation (k ≥ 1; the "after first" variant from k ≥ 2)
    dr = abs(tau_r - tau_r_prev) if k > 0 else 0.0
    dl = abs(tau_l - tau_l_prev) if k > 0 else 0.0
    tv_r = tv_r + dr
    tv_l = tv_l + dl
    if k > 1:
        tv1_r = tv1_r + dr
        tv1_l = tv1_l + dl
    # peaks
    pk_r = max(pk_r, abs(tau_r))
    pk_l = max(pk_l, abs(tau_l))
    if k > 0:
        pk1_r = max(pk1_r, abs(tau_r))
        pk1_l = max(pk1_l, abs(tau_l))
    # settling (enter-and-stay) timers
    ent_pos = enter_and_stay(ent_pos, t, pos_err <= cfg[_C_POS_TOL])
    ent_head = enter_and_stay(ent_head, t, head_err <= cfg[_C_HEAD_TOL])
    ent_sr = enter_and_stay(ent_sr, t, abs(s_r) < cfg[_C_S_BAND])
    ent_sl = enter_and_stay(ent_sl, t, abs(s_l) < cfg[_C_S_BAND])
    # sign changes of s, skipping exact zeros (compared with the last non-zero sign)
    g_r = sign(s_r)
    g_l = sign(s_l)
    if g_r != 0.0:
        if g_r * sg_r < 0.0:
            sw_r = sw_r + 1.0
        sg_r = g_r
    if g_l != 0.0:
        if g_l * sg_l < 0.0:
            sw_l = sw_l + 1.0
        sg_l = g_l
    # this sample becomes the previous one
    return (n + 1.0, t0, t, pos_err, head_err, ent_pos, ent_head, iae, ise, itae,
            pk_r, pk_l, pk1_r, pk1_l, sq_r, sq_l, en_r, en_l, tv_r, tv_l, tv1_r, tv1_l,
            tau_r, tau_l, phi_r_dot, phi_l_dot, sg_r, sg_l, sw_r, sw_l, ent_sr, ent_sl, guard,
            t)


@njit(cache=True)
def metrics_update(acc, k, t, T, pos_err, head_err, tau_r, tau_l, phi_r_dot, phi_l_dot,
                   s_r, s_l, guard, cfg):
    """Fold sample k at time t [s] into ``acc``.

    pos_err [m], head_err [rad] (NaN for open loop), held torques tau_r, tau_l [N m], wheel
    speeds phi_r_dot, phi_l_dot [rad/s], inner sliding variables s_r, s_l [rad/s] (NaN if none),
    guard counter value, ``cfg`` from ``metrics_config``. T [s] is the control period: the
    previous sample's values are integrated over it (left rectangle rule, consistent with ZOH).
    """
    new = metrics_step(
        (acc[0], acc[1], acc[2], acc[3], acc[4], acc[5], acc[6], acc[7], acc[8], acc[9],
         acc[10], acc[11], acc[12], acc[13], acc[14], acc[15], acc[16], acc[17], acc[18],
         acc[19], acc[20], acc[21], acc[22], acc[23], acc[24], acc[25], acc[26], acc[27],
         acc[28], acc[29], acc[30], acc[31], acc[32], acc[33]),
        k, t, T, pos_err, head_err, tau_r, tau_l, phi_r_dot, phi_l_dot, s_r, s_l, guard, cfg)
    for j in range(N_ACC):
        acc[j] = new[j]


@njit(cache=True)
def _per_second(x, duration):
    return x / duration if duration > 0.0 else math.nan


@njit(cache=True)
def metrics_finalize_into(acc, out):
    """Write the metrics (order ``METRIC_NAMES``; NaN where undefined or never reached) into
    ``out``, which must hold ``len(METRIC_NAMES)`` floats."""
    dur = acc[_TL] - acc[_T0]
    T = dur / (acc[_N] - 1.0) if acc[_N] > 1.0 else 0.0
    out[0] = dur
    out[1] = acc[_POS]
    out[2] = acc[_HEAD]
    out[3] = acc[_ENT_POS]
    out[4] = acc[_ENT_HEAD]
    out[5] = acc[_IAE]
    out[6] = acc[_ISE]
    out[7] = acc[_ITAE]
    out[8] = math.sqrt(_per_second(acc[_ISE], dur))
    out[9] = acc[_PK_R]
    out[10] = acc[_PK_L]
    out[11] = acc[_PK1_R] if acc[_N] > 1.0 else math.nan
    out[12] = acc[_PK1_L] if acc[_N] > 1.0 else math.nan
    out[13] = math.sqrt(_per_second(acc[_SQ_R], dur))
    out[14] = math.sqrt(_per_second(acc[_SQ_L], dur))
    out[15] = acc[_EN_R]
    out[16] = acc[_EN_L]
    out[17] = acc[_EN_R] + acc[_EN_L]
    out[18] = _per_second(acc[_TV_R], dur)
    out[19] = _per_second(acc[_TV_L], dur)
    out[20] = _per_second(acc[_TV1_R], dur - T)
    out[21] = _per_second(acc[_TV1_L], dur - T)
    out[22] = _per_second(acc[_SW_R], dur)
    out[23] = _per_second(acc[_SW_L], dur)
    out[24] = acc[_ENT_SR]
    out[25] = acc[_ENT_SL]
    out[26] = acc[_GUARD]


@njit(cache=True)
def metrics_finalize(acc):
    """The metrics as a new float64 vector (order ``METRIC_NAMES``; NaN = none)."""
    out = np.empty(N_METRICS)
    metrics_finalize_into(acc, out)
    return out


@njit(cache=True)
def accumulate_trace(t, T, pos_err, head_err, tau_r, tau_l, phi_r_dot, phi_l_dot, s_r, s_l,
                     guard, cfg):
    """Run the accumulator over whole traces (1-D arrays of one length); returns the vector of
    ``metrics_finalize``."""
    acc = metrics_init()
    for k in range(t.shape[0]):
        metrics_update(acc, k, t[k], T, pos_err[k], head_err[k], tau_r[k], tau_l[k],
                       phi_r_dot[k], phi_l_dot[k], s_r[k], s_l[k], guard[k], cfg)
    return metrics_finalize(acc)


@njit(cache=True)
def enter_and_stay_trace(t, x, tol):
    entry = math.nan
    for k in range(t.shape[0]):
        entry = enter_and_stay(entry, t[k], abs(x[k]) < tol)
    return entry
