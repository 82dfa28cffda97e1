"""A plug-in inner law for ddmr: PD on each wheel's angle error, applied as computed torque.

    u = φ̈_d + k_d ė + k_p e        (wheel acceleration; ddmr applies τ = M̄u + V̄η)

Install this package (``pip install examples/ddmr-pd-plugin``) and the law runs by name, e.g.
``ddmr run my.toml`` with ``[controller.inner] law = "pd"``, or ``--controllers kanayama+pd``.
"""

from ddmr.kernel.jit import kernel_function
from ddmr.kernel.laws import Gain, InnerLaw, Output


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    """One control step for both wheels (argument order: ``ddmr.kernel.laws.declaration``)."""
    e_r, e_l, e_r_dot, e_l_dot, acc_r, acc_l = x[0], x[1], x[2], x[3], x[4], x[5]
    kp, kd = g
    u_r = acc_r + kd * e_r_dot + kp * e_r
    u_l = acc_l + kd * e_l_dot + kp * e_l
    return u_r, u_l, (e_r_dot + (kp / kd) * e_r, e_l_dot + (kp / kd) * e_l), m, 0


LAW = InnerLaw(
    name="pd",
    title="PD on the wheel angles (example plug-in)",
    gains=(
        Gain("kp", "1/s^2", 225.0, "stiffness of the wheel-angle error", low=0.0,
             low_open=True, search=(10.0, 2000.0), scale="log"),
        Gain("kd", "1/s", 30.0, "damping of the wheel-angle error", low=0.0, low_open=True,
             search=(1.0, 200.0), scale="log"),
    ),
    outputs=(Output("s_r", "rad/s", "right wheel: ė + (k_p/k_d) e"),
             Output("s_l", "rad/s", "left wheel: ė + (k_p/k_d) e")),
    sliding=("s_r", "s_l"),
    step=step,
)
