"""Classical sliding-mode control (Slotine & Li 1991) on each wheel:

    s = ė + λe,   u = φ̈_d + λė + k s + η sat(s/φ),

so ṡ = −k s − η sat(s/φ) − ρ; φ = boundary_layer [rad/s], φ = 0 gives sign(s) (preset
``smc-sign``)."""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output
from ddmr.kernel.surfaces import saturation


@kernel_function
def wheel(e, e_dot, acc_d, g):
    """(u [rad/s²], s [rad/s])."""
    s = e_dot + g[0] * e
    return acc_d + g[0] * e_dot + g[1] * s + g[2] * saturation(s, g[3]), s


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    u_r, s_r = wheel(x[0], x[2], x[4], g)
    u_l, s_l = wheel(x[1], x[3], x[5], g)
    return u_r, u_l, (s_r, s_l), m, 0


LAW = InnerLaw(
    name="smc",
    title="classical SMC, s = ė + λe, boundary layer",
    reference="Slotine & Li, Applied Nonlinear Control (Prentice Hall, 1991), ch. 7",
    gains=(
        Gain("lam", "1/s", 40.0, "slope of the surface s = ė + λe", low=0.0, low_open=True,
             search=(1.0, 200.0), scale="log"),
        Gain("k", "1/s", 10.0, "proportional reaching rate", low=0.0, search=(0.0, 100.0)),
        Gain("eta", "rad/s^2", 10.5, "switching gain (above the matched bound)", low=0.0,
             search=(0.0, 50.0)),
        Gain("boundary_layer", "rad/s", 0.05, "boundary-layer width φ (0: sign)", low=0.0,
             search=(0.0, 1.0)),
    ),
    outputs=(Output("s_r", "rad/s", "right wheel's sliding variable ė + λe"),
             Output("s_l", "rad/s", "left wheel's sliding variable")),
    sliding=("s_r", "s_l"),
    presets={"smc-sign": {"boundary_layer": 0.0}},
    step=step,
)
