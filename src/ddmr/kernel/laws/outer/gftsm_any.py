"""A GFTSM kinematic law for any ω_d (new in ddmr; docs/controllers.md).

Surfaces σ_x = x_e and σ_θ = θ_e + arctan(k₀ y_e); with N = 1 + (k₀ y_e)²,

    v_c = v_d cos θ_e + G_trans(x_e),
    ω_c = ω_d + k₀ (v_d sin θ_e − ω_d x_e)/N + G_rot(σ_θ).

With (v, ω) = (v_c, ω_c): σ̇_θ = −G_rot(σ_θ) + k₀ x_e (ω_d − ω)/N, and V = (x_e² + y_e²)/2 has
V̇ = −x_e G_trans(x_e) + v_d y_e sin θ_e for any ω, which on σ_θ = 0 is
−x_e G_trans(x_e) − v_d k₀ y_e²/√N ≤ 0: no sign condition on ω_d. The surfaces' exps and powers
and the arctan are libm's.
"""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel import mvec
from ddmr.kernel.laws import Gain, OuterLaw, Output, surface_gains
from ddmr.kernel.surfaces import gft_libm


@kernel_function
def step(vm, g, k, x, m, c):
    x_e, y_e, theta_e, cos_e, sin_e, v_d, omega_d, v, omega = x
    k0 = g[12]
    sigma = theta_e + mvec.libm_atan(k0 * y_e)
    n = 1.0 + (k0 * y_e) ** 2
    g_rot = gft_libm(sigma, g[0:6])
    g_trans = gft_libm(x_e, g[6:12])
    v_c = v_d * cos_e + g_trans
    omega_c = omega_d + k0 * (v_d * sin_e - omega_d * x_e) / n + g_rot
    return v_c, omega_c, (x_e, sigma), m


LAW = OuterLaw(
    name="gftsm-any",
    title="new GFTSM kinematic law for any ω_d (docs/controllers.md)",
    reference="ddmr (docs/controllers.md, section 2)",
    gains=surface_gains("rotational", "rad") + surface_gains("translational", "m", alpha=10.0)
    + (Gain("k0", "1/m", 4.0, "lateral-error weight in the heading surface", low=0.0,
            low_open=True, search=(0.2, 20.0), scale="log"),),
    outputs=(Output("s_outer_trans", "m", "longitudinal surface σ_x = x_e"),
             Output("s_outer_rot", "rad", "heading surface σ_θ = θ_e + arctan(k₀ y_e)")),
    step=step,
)
