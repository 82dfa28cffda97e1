"""The thesis's GFTSM kinematic law (eq 4.18, with eq 4.12's θ_e read as z).

    z = x_e − y_e,   v_c = v_d + ω_d (x_e + y_e) + G_trans(z),   ω_c = ω_d + G_rot(θ_e),

G the GFT function of eq 2.34 (``ddmr.kernel.surfaces``). Derived by linearising θ_e ≈ 0,
ω ≈ ω_d, it stabilises y_e only when ω_d > 0 (docs/controllers.md). It reports the outer sliding
variables of eq 4.17 along the actual motion (v, ω), with the exact error dynamics of eq 4.4:
s_trans = ż + G_trans(z), s_rot = θ̇_e + G_rot(θ_e).

``rates`` differentiates eq 4.18 along the same motion, for the cascade's analytic φ̈_d
(``desired_acceleration = "analytic"``):

    v̇_c = v̇_d + ω̇_d (x_e + y_e) + ω_d (ẋ_e + ẏ_e) + G′_trans(z) ż,
    ω̇_c = ω̇_d + G′_rot(θ_e) θ̇_e,

with G′ floored like the inner law's (|x| < guard floor → floor, in δ|x|^{δ−1} only).
"""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import OuterLaw, Output, surface_gains
from ddmr.kernel.surfaces import gft_and_derivative_libm, gft_pair_mvec, guard_power


@kernel_function
def error_rates(x_e, y_e, cos_e, sin_e, v_d, v, omega):
    """(ẋ_e [m/s], ẏ_e [m/s]) of eq 4.4 along the measured motion (v [m/s], ω [rad/s])."""
    return y_e * omega - v + v_d * cos_e, -x_e * omega + v_d * sin_e


@kernel_function
def sliding_variables(x_e, y_e, cos_e, sin_e, v_d, omega_d, v, omega, g_trans, g_rot):
    """(s_trans [m/s], s_rot [rad/s]) given the surface values G_trans(z) and G_rot(θ_e)."""
    x_e_dot, y_e_dot = error_rates(x_e, y_e, cos_e, sin_e, v_d, v, omega)
    return (x_e_dot - y_e_dot) + g_trans, (omega_d - omega) + g_rot


@kernel_function
def rates(vm, g, k, x, ref_rates, m, c):
    """(v̇_c [m/s²], ω̇_c [rad/s²]) of eq 4.18 (module docstring); ``ref_rates`` = (v̇_d, ω̇_d),
    c = (t, T, guard floor)."""
    x_e, y_e, theta_e, cos_e, sin_e, v_d, omega_d, v, omega = x
    v_d_dot, omega_d_dot = ref_rates
    floor = c[2]
    x_e_dot, y_e_dot = error_rates(x_e, y_e, cos_e, sin_e, v_d, v, omega)
    _, dg_trans, _ = gft_and_derivative_libm(x_e - y_e, g[6:12], floor,
                                             guard_power(g[11], floor))
    _, dg_rot, _ = gft_and_derivative_libm(theta_e, g[0:6], floor, guard_power(g[5], floor))
    v_c_dot = (v_d_dot + omega_d_dot * (x_e + y_e) + omega_d * (x_e_dot + y_e_dot)
               + dg_trans * (x_e_dot - y_e_dot))
    return v_c_dot, omega_d_dot + dg_rot * (omega_d - omega)


@kernel_function
def step(vm, g, k, x, m, c):
    x_e, y_e, theta_e, cos_e, sin_e, v_d, omega_d, v, omega = x
    g_trans, g_rot = gft_pair_mvec(vm, x_e - y_e, g[6:12], theta_e, g[0:6])
    v_c = v_d + omega_d * (x_e + y_e) + g_trans
    omega_c = omega_d + g_rot
    s_trans, s_rot = sliding_variables(x_e, y_e, cos_e, sin_e, v_d, omega_d, v, omega,
                                       g_trans, g_rot)
    return v_c, omega_c, (s_trans, s_rot), m


LAW = OuterLaw(
    name="thesis-gftsm",
    title="thesis eq 4.18 (GFTSM kinematic law; needs ω_d > 0)",
    reference="the thesis, eqs 4.12-4.18",
    gains=surface_gains("rotational", "rad") + surface_gains("translational", "m", alpha=10.0),
    outputs=(Output("s_outer_trans", "m/s", "translational sliding variable ż + G_trans(z)"),
             Output("s_outer_rot", "rad/s", "rotational sliding variable θ̇_e + G_rot(θ_e)")),
    step=step,
    rates=rates,
)
