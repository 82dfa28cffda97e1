"""Torque-level backstepping (Fierro & Lewis 1997): computed torque on the body velocities,

    e_c = (v_c − v, ω_c − ω),   a = (v̇_c + k_v (v_c − v), ω̇_c + k_ω (ω_c − ω)),

with v̇_c, ω̇_c from the filtered φ̈_d, mapped to wheel accelerations u = ((a_v ± D a_ω)/r) with
the controller's model. It reports the body-speed errors e_c, which the sliding metrics read
for this law."""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output
from ddmr.kernel.model.kinematics import body_velocity, wheel_speeds
from ddmr.kernel.model.parameters import D, R


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    r, half_track = Pn[R], Pn[D]
    e_v, e_w = body_velocity(r, half_track, x[2], x[3])
    acc_v, acc_w = body_velocity(r, half_track, x[4], x[5])
    u_r, u_l = wheel_speeds(r, half_track, acc_v + g[0] * e_v, acc_w + g[1] * e_w)
    return u_r, u_l, (e_v, e_w), m, 0


LAW = InnerLaw(
    name="backstepping",
    title="torque-level backstepping on body velocities (Fierro & Lewis 1997)",
    reference="Fierro & Lewis, J. Robotic Systems 14(3), 1997",
    gains=(
        Gain("k_v", "1/s", 50.0, "rate of the linear-speed error", low=0.0, low_open=True,
             search=(1.0, 500.0), scale="log"),
        Gain("k_omega", "1/s", 50.0, "rate of the yaw-rate error", low=0.0, low_open=True,
             search=(1.0, 500.0), scale="log"),
    ),
    outputs=(Output("e_v", "m/s", "linear-speed error v_c − v"),
             Output("e_omega", "rad/s", "yaw-rate error ω_c − ω")),
    sliding=("e_v", "e_omega"),
    step=step,
)
