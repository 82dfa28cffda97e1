"""The ideal plant: the rigid-body, rolling-without-slipping DDMR under held wheel torques.

State X = (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l) [m, m, rad, rad, rad, rad/s, rad/s] (``STATE_NAMES``).
Over one control period the torques are held (zero-order hold) and the state is integrated by
``substeps`` classical RK4 steps of ``state_rates`` (``ddmr.kernel.model.dynamics``). The
heading's cos and sin are computed once per control period and carried from stage to stage by
angle addition (``sincos_shift``): positions and wheel angles do not feed back into the rates.

``rk4_increments(…, series_only=True)`` is the form fast mode's lanes run: the angle additions
always use the series of ``sincos_shift_series`` (no library call, so a loop over lanes
vectorises) and the caller redoes, with ``rk4_step``, every lane step whose shift exceeded
``SERIES_SHIFT_LIMIT`` — the same numbers as a single run.
"""

from __future__ import annotations


from ddmr.kernel.actuators import stage_torques
from ddmr.kernel.jit import kernel_function

from ddmr.kernel.model.dynamics import (N_STATE, STATE_NAMES, STATE_UNITS, sincos_shift,
                                        sincos_shift_series, state_rates)

__all__ = ["N_STATE", "STATE_NAMES", "STATE_UNITS", "rk4_increments", "rk4_step"]


@kernel_function
def rk4_increments(P, c1, s1, wr, wl, tau_r, tau_l, rho_r0, rho_l0, rho_rh, rho_lh, rho_r1,
                   rho_l1, h, series_only, drive=None):
    """The state increments of one RK4 step from a state with heading trig c1, s1 = cos θ,
    sin θ and wheel speeds wr, wl [rad/s] (positions and angles do not feed back into the
    rates), and the largest shift |d| [rad] of the angle additions: those of the inner stages
    and the step's own Δθ, by which the caller turns c1, s1 into the next step's trig.

    With ``series_only`` the inner stages always take the series of ``sincos_shift_series`` (no
    library call, so a loop over lanes vectorises); the caller must then redo the step where
    that |d| exceeds ``SERIES_SHIFT_LIMIT``. With a ``drive`` (``ddmr.kernel.actuators``) the
    motors make the wheel torques at each stage and tau_r, tau_l are ignored. Returns (Δx, Δy,
    Δθ, Δφ_r, Δφ_l, Δφ̇_r, Δφ̇_l, |d|, i_r′, i_l′): the currents [A] at the step's end (0 without
    a drive).
    """
    half = 0.5 * h
    q1r, q1l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, 0.0, 0.0, 0, h)
    x1, y1, t1, a1r, a1l = state_rates(P, c1, s1, wr, wl, q1r, q1l, rho_r0, rho_l0)
    if series_only:
        c2, s2 = sincos_shift_series(c1, s1, half * t1)
    else:
        c2, s2 = sincos_shift(c1, s1, half * t1)
    w2r, w2l = wr + half * a1r, wl + half * a1l
    q2r, q2l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, a1r, a1l, 1, h)
    x2, y2, t2, a2r, a2l = state_rates(P, c2, s2, w2r, w2l, q2r, q2l, rho_rh, rho_lh)
    if series_only:
        c3, s3 = sincos_shift_series(c1, s1, half * t2)
    else:
        c3, s3 = sincos_shift(c1, s1, half * t2)
    w3r, w3l = wr + half * a2r, wl + half * a2l
    q3r, q3l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, a2r, a2l, 2, h)
    x3, y3, t3, a3r, a3l = state_rates(P, c3, s3, w3r, w3l, q3r, q3l, rho_rh, rho_lh)
    if series_only:
        c4, s4 = sincos_shift_series(c1, s1, h * t3)
    else:
        c4, s4 = sincos_shift(c1, s1, h * t3)
    w4r, w4l = wr + h * a3r, wl + h * a3l
    q4r, q4l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, a3r, a3l, 3, h)
    x4, y4, t4, a4r, a4l = state_rates(P, c4, s4, w4r, w4l, q4r, q4l, rho_r1, rho_l1)
    sixth = h / 6.0
    d_theta = sixth * (t1 + 2.0 * t2 + 2.0 * t3 + t4)
    dwr = sixth * (a1r + 2.0 * a2r + 2.0 * a3r + a4r)
    dwl = sixth * (a1l + 2.0 * a2l + 2.0 * a3l + a4l)
    _, _, i_r, i_l = stage_torques(drive, tau_r, tau_l, wr, wl, dwr / h, dwl / h, 4, h)
    return (sixth * (x1 + 2.0 * x2 + 2.0 * x3 + x4), sixth * (y1 + 2.0 * y2 + 2.0 * y3 + y4),
            d_theta, sixth * (wr + 2.0 * w2r + 2.0 * w3r + w4r),
            sixth * (wl + 2.0 * w2l + 2.0 * w3l + w4l),
            dwr, dwl, max(abs(half * t1), abs(half * t2), abs(h * t3), abs(d_theta)), i_r, i_l)


@kernel_function
def rk4_step(P, X, c1, s1, tau_r, tau_l, rho_r0, rho_l0, rho_rh, rho_lh, rho_r1, rho_l1, h):
    """One classical RK4 step of length h [s] under held torques, in place on X, with the matched
    terms ρ [rad/s²] of each wheel at the stage times t, t + h/2 and t + h; c1, s1 are cos θ and
    sin θ of X[2] on entry. Returns (cos θ, sin θ) of the new heading.

    The inner stages, and the next step, get their heading trig from c1, s1 by angle addition
    (``sincos_shift``), so a control period calls the library's cos and sin once, at its start.
    Positions and wheel angles do not feed back into the rates, so each stage needs only θ and
    the wheel speeds.
    """
    inc = rk4_increments(P, c1, s1, X[5], X[6], tau_r, tau_l, rho_r0, rho_l0, rho_rh, rho_lh,
                         rho_r1, rho_l1, h, False)
    for i in range(N_STATE):
        X[i] += inc[i]
    return sincos_shift(c1, s1, inc[2])
