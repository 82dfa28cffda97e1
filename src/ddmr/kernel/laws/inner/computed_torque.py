"""Computed-torque PD: u = φ̈_d + k_d ė + k_p e, applied as τ = M̄u + V̄η; it reports
s = ė + (k_p/k_d) e, the error's "sliding" combination, for the sliding metrics."""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    e_r, e_l, e_r_dot, e_l_dot, acc_rd, acc_ld = x[0], x[1], x[2], x[3], x[4], x[5]
    kp, kd = g[0], g[1]
    u_r = acc_rd + kd * e_r_dot + kp * e_r
    u_l = acc_ld + kd * e_l_dot + kp * e_l
    s_r = e_r_dot + (kp / kd) * e_r
    s_l = e_l_dot + (kp / kd) * e_l
    return u_r, u_l, (s_r, s_l), m, 0


LAW = InnerLaw(
    name="computed-torque",
    title="computed-torque PD",
    reference="Lewis, Dawson & Abdallah, Robot Manipulator Control (2004), ch. 3",
    gains=(
        Gain("kp", "1/s^2", 400.0, "stiffness of the wheel-angle error", low=0.0,
             low_open=True, search=(10.0, 4000.0), scale="log"),
        Gain("kd", "1/s", 40.0, "damping of the wheel-angle error", low=0.0, low_open=True,
             search=(1.0, 200.0), scale="log"),
    ),
    outputs=(Output("s_r", "rad/s", "ė_r + (k_p/k_d) e_r"),
             Output("s_l", "rad/s", "ė_l + (k_p/k_d) e_l")),
    sliding=("s_r", "s_l"),
    step=step,
)
