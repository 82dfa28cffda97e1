"""Lagrange dynamics of the DDMR (thesis eqs 3.50-3.53; Coriolis sign corrected, docs/model.md).

Wheel form, η = (φ̇_r, φ̇_l):   M̄ η̇ + V̄(θ̇) η = τ,
    M̄ = [[M11, M12], [M12, M11]],  V̄ = [[0, c θ̇], [−c θ̇, 0]],  c = r² m_c a / (2D).
Body form:  m_v v̇ − m_c a ω² = (τ_r + τ_l)/r,   I_ω ω̇ + m_c a ω v = D(τ_r − τ_l)/r,
    m_v = m + 2 I_w / r²,  I_ω = I + 2 I_w D² / r².

``P`` is the parameter vector (or tuple) of ``ddmr.kernel.model.parameters`` (layout
``PARAM_INDEX``).
State vector X = (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l) in [m, m, rad, rad, rad, rad/s, rad/s].
Torques τ [N m]; ``rho_*`` are matched uncertainties added to the wheel accelerations [rad/s²].
"""

from __future__ import annotations

import math

from numba import njit

from ddmr.kernel.jit import kernel_function

from ddmr.kernel.model.kinematics import body_velocity
from ddmr.kernel.model.parameters import (A as _A, C as _C, D as _D, I_OMEGA as _I_OM,
                                          K_C as _K_C, M11 as _M11, M12 as _M12, M_C as _M_C,
                                          M_V as _M_V, MINV11 as _MINV11, MINV12 as _MINV12,
                                          R as _R)

__all__ = [
    "STATE_NAMES", "STATE_UNITS", "N_STATE",
    "wheel_acceleration", "body_acceleration", "state_derivative", "kinetic_energy",
    "coriolis_torque", "mass_times", "state_rates", "sincos_shift", "sincos_shift_series",
    "SERIES_SHIFT_LIMIT",
]

STATE_NAMES = ("x", "y", "theta", "phi_r", "phi_l", "phi_r_dot", "phi_l_dot")
STATE_UNITS = ("m", "m", "rad", "rad", "rad", "rad/s", "rad/s")
N_STATE = 7



@kernel_function
def coriolis_torque(P, phi_r_dot, phi_l_dot):
    """V̄(θ̇) η [N m]: (c θ̇ φ̇_l, −c θ̇ φ̇_r) with θ̇ = r(φ̇_r − φ̇_l)/(2D)."""
    _, theta_dot = body_velocity(P[_R], P[_D], phi_r_dot, phi_l_dot)
    ct = P[_C] * theta_dot
    return ct * phi_l_dot, -ct * phi_r_dot


@kernel_function
def mass_times(P, u_r, u_l):
    """M̄ u [N m] for a wheel-acceleration vector u [rad/s²]."""
    return P[_M11] * u_r + P[_M12] * u_l, P[_M12] * u_r + P[_M11] * u_l


@kernel_function
def wheel_acceleration(P, phi_r_dot, phi_l_dot, tau_r, tau_l):
    """η̇ = M̄⁻¹(τ − V̄η) [rad/s²] (wheel form).

    V̄η = (c θ̇ φ̇_l, −c θ̇ φ̇_r) with c θ̇ = k_c (φ̇_r − φ̇_l): the same torque as
    ``coriolis_torque`` without its division, which sat on the critical path of every RK4 stage.
    """
    ct = P[_K_C] * (phi_r_dot - phi_l_dot)
    br = tau_r - ct * phi_l_dot
    bl = tau_l + ct * phi_r_dot
    return P[_MINV11] * br + P[_MINV12] * bl, P[_MINV12] * br + P[_MINV11] * bl


@kernel_function
def body_acceleration(P, v, omega, tau_r, tau_l):
    """(v̇ [m/s²], ω̇ [rad/s²]) from the body form (eqs 3.52-3.53, with "+ m_c a ω v")."""
    mca = P[_M_C] * P[_A]
    v_dot = ((tau_r + tau_l) / P[_R] + mca * omega * omega) / P[_M_V]
    omega_dot = (P[_D] * (tau_r - tau_l) / P[_R] - mca * omega * v) / P[_I_OM]
    return v_dot, omega_dot


@kernel_function
def state_rates(P, cos_theta, sin_theta, phi_r_dot, phi_l_dot, tau_r, tau_l, rho_r, rho_l):
    """(ẋ, ẏ, θ̇, φ̈_r, φ̈_l) at a state with heading trig cos θ, sin θ and wheel speeds η.

    The remaining rates are φ̇_r, φ̇_l themselves. ρ_r, ρ_l [rad/s²] are matched terms added to the
    wheel accelerations. This is the single statement of the plant's right-hand side.
    """
    v, omega = body_velocity(P[_R], P[_D], phi_r_dot, phi_l_dot)
    acc_r, acc_l = wheel_acceleration(P, phi_r_dot, phi_l_dot, tau_r, tau_l)
    return v * cos_theta, v * sin_theta, omega, acc_r + rho_r, acc_l + rho_l


@njit(cache=True)
def state_derivative(P, X, tau_r, tau_l, rho_r, rho_l, out):
    """Write Ẋ into ``out`` for state X under torques τ [N m] and matched terms ρ [rad/s²]."""
    xd, yd, thd, acc_r, acc_l = state_rates(P, math.cos(X[2]), math.sin(X[2]), X[5], X[6],
                                            tau_r, tau_l, rho_r, rho_l)
    out[0] = xd
    out[1] = yd
    out[2] = thd
    out[3] = X[5]
    out[4] = X[6]
    out[5] = acc_r
    out[6] = acc_l


SERIES_SHIFT_LIMIT = 0.01  # [rad] largest |d| for which ``sincos_shift`` uses its series
# reciprocals of the series' integer divisors: a multiplication costs a fraction of a division,
# and the rounding of 1/n changes each term by at most an ulp
_INV2, _INV6, _INV12, _INV20 = 1.0 / 2.0, 1.0 / 6.0, 1.0 / 12.0, 1.0 / 20.0
_INV30, _INV42, _INV56, _INV72 = 1.0 / 30.0, 1.0 / 42.0, 1.0 / 56.0, 1.0 / 72.0


@kernel_function
def sincos_shift_series(cos_a, sin_a, d):
    """(cos(a + d), sin(a + d)) by angle addition with cos d, sin d from their Taylor series to
    d⁸ / d⁹: truncation below 1e-22 for |d| ≤ ``SERIES_SHIFT_LIMIT``, i.e. exact in float64 up
    to rounding there (and wrong far beyond it)."""
    d2 = d * d
    sin_d = d * (1.0 - d2 * _INV6 * (1.0 - d2 * _INV20 * (1.0 - d2 * _INV42
                                                          * (1.0 - d2 * _INV72))))
    cos_d = 1.0 - d2 * _INV2 * (1.0 - d2 * _INV12 * (1.0 - d2 * _INV30 * (1.0 - d2 * _INV56)))
    return cos_a * cos_d - sin_a * sin_d, sin_a * cos_d + cos_a * sin_d


@kernel_function
def sincos_shift(cos_a, sin_a, d):
    """(cos(a + d), sin(a + d)) from cos a, sin a by angle addition: the series of
    ``sincos_shift_series`` for |d| ≤ ``SERIES_SHIFT_LIMIT``, the library functions beyond."""
    if abs(d) <= SERIES_SHIFT_LIMIT:
        return sincos_shift_series(cos_a, sin_a, d)
    sin_d = math.sin(d)
    cos_d = math.cos(d)
    return cos_a * cos_d - sin_a * sin_d, sin_a * cos_d + cos_a * sin_d


@njit(cache=True)
def kinetic_energy(P, phi_r_dot, phi_l_dot):
    """T = ½ ηᵀ M̄ η [J]: the Lagrangian kinetic energy (eq 3.27) restricted to the constraints."""
    mr, ml = mass_times(P, phi_r_dot, phi_l_dot)
    return 0.5 * (phi_r_dot * mr + phi_l_dot * ml)
