"""Kanayama, Kimura, Miyazaki & Noguchi (1990), "A stable tracking control method for an
autonomous mobile robot", Proc. IEEE ICRA, 384-389:

    v_c = v_d cos θ_e + k_x x_e,   ω_c = ω_d + v_d (k_y y_e + k_θ sin θ_e).
"""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, OuterLaw


@kernel_function
def step(vm, g, k, x, m, c):
    x_e, y_e, theta_e, cos_e, sin_e, v_d, omega_d, v, omega = x
    v_c = v_d * cos_e + g[0] * x_e
    omega_c = omega_d + v_d * (g[1] * y_e + g[2] * sin_e)
    return v_c, omega_c, (), m


LAW = OuterLaw(
    name="kanayama",
    title="Kanayama et al. 1990",
    reference="Kanayama, Kimura, Miyazaki & Noguchi, Proc. IEEE ICRA 1990, 384-389",
    gains=(
        Gain("k_x", "1/s", 5.0, "gain on the longitudinal error", low=0.0, low_open=True,
             search=(0.5, 50.0), scale="log"),
        Gain("k_y", "1/m^2", 6.25, "gain on the lateral error", low=0.0, low_open=True,
             search=(0.5, 100.0), scale="log"),
        Gain("k_theta", "1/m", 5.0, "gain on the heading error", low=0.0, low_open=True,
             search=(0.5, 50.0), scale="log"),
    ),
    step=step,
)
