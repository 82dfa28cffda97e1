"""Classical kinematic sliding-mode control with boundary layers (Yang & Kim 1999 style).

Surfaces s₁ = x_e, s₂ = θ_e + arctan(k₀ y_e); with N = 1 + (k₀ y_e)²,

    ω_c = ω_d + k₀ (v_d sin θ_e − ω_d x_e)/N + q₂ s₂ + p₂ sat(s₂/φ₂),
    v_c = ω_c y_e + v_d cos θ_e + q₁ s₁ + p₁ sat(s₁/φ₁),

give ṡ₁ = −q₁ s₁ − p₁ sat(s₁/φ₁) and ṡ₂ = −q₂ s₂ − p₂ sat(s₂/φ₂) + k₀ x_e (ω_d − ω)/N when
(v, ω) = (v_c, ω_c). On s = 0, ẏ_e = −v_d k₀ y_e/√N: y_e → 0 whenever v_d > 0, for any ω_d.
φ = 0 gives sign (no boundary layer). arctan is libm's.
"""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel import mvec
from ddmr.kernel.laws import Gain, OuterLaw, Output
from ddmr.kernel.surfaces import saturation


@kernel_function
def step(vm, g, k, x, m, c):
    x_e, y_e, theta_e, cos_e, sin_e, v_d, omega_d, v, omega = x
    k0 = g[0]
    s1 = x_e
    s2 = theta_e + mvec.libm_atan(k0 * y_e)
    n = 1.0 + (k0 * y_e) ** 2
    omega_c = (omega_d + k0 * (v_d * sin_e - omega_d * x_e) / n
               + g[4] * s2 + g[5] * saturation(s2, g[6]))
    v_c = omega_c * y_e + v_d * cos_e + g[1] * s1 + g[2] * saturation(s1, g[3])
    return v_c, omega_c, (s1, s2), m


LAW = OuterLaw(
    name="smc",
    title="classical kinematic SMC with boundary layers (Yang & Kim 1999 style)",
    reference="Yang & Kim, IEEE Trans. Robotics and Automation 15(3), 1999",
    gains=(
        Gain("k0", "1/m", 2.5, "lateral-error weight in the heading surface", low=0.0,
             low_open=True, search=(0.2, 20.0), scale="log"),
        Gain("q1", "1/s", 2.5, "proportional rate of the longitudinal surface", low=0.0,
             low_open=True, search=(0.2, 20.0), scale="log"),
        Gain("p1", "m/s", 0.5, "switching gain of the longitudinal surface", low=0.0,
             search=(0.0, 2.0)),
        Gain("phi1", "m", 0.05, "boundary-layer width of the longitudinal surface (0: sign)",
             low=0.0, search=(0.0, 0.5)),
        Gain("q2", "1/s", 2.5, "proportional rate of the heading surface", low=0.0,
             low_open=True, search=(0.2, 20.0), scale="log"),
        Gain("p2", "rad/s", 1.0, "switching gain of the heading surface", low=0.0,
             search=(0.0, 4.0)),
        Gain("phi2", "rad", 0.05, "boundary-layer width of the heading surface (0: sign)",
             low=0.0, search=(0.0, 0.5)),
    ),
    outputs=(Output("s_outer_trans", "m", "longitudinal surface s₁ = x_e"),
             Output("s_outer_rot", "rad", "heading surface s₂ = θ_e + arctan(k₀ y_e)")),
    step=step,
)
