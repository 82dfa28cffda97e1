"""Super-twisting sliding-mode control (Levant 1993) on s = ė + λe, each wheel:

    u = φ̈_d + λė + k₁|s|^{1/2} sign s + w,   w ← w + T k₂ sign s (forward Euler),

so ṡ = −k₁|s|^{1/2} sign s − w − ρ, ẇ = k₂ sign s."""

from __future__ import annotations

import math


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Memory, Output
from ddmr.kernel.surfaces import sign


@kernel_function
def wheel(e, e_dot, acc_d, g, w, T):
    """(u [rad/s²], s [rad/s], w′)."""
    s = e_dot + g[0] * e
    sg = sign(s)
    u = acc_d + g[0] * e_dot + g[1] * math.sqrt(abs(s)) * sg + w
    return u, s, w + T * g[2] * sg


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    u_r, s_r, w_r = wheel(x[0], x[2], x[4], g, m[0], c[1])
    u_l, s_l, w_l = wheel(x[1], x[3], x[5], g, m[1], c[1])
    return u_r, u_l, (s_r, s_l), (w_r, w_l), 0


LAW = InnerLaw(
    name="super-twisting",
    title="super-twisting (Levant) on s = ė + λe",
    reference="Levant, Int. J. Control 58(6), 1993",
    gains=(
        Gain("lam", "1/s", 40.0, "slope of the surface s = ė + λe", low=0.0, low_open=True,
             search=(1.0, 200.0), scale="log"),
        Gain("k1", "(rad/s)^(1/2)/s", 30.0, "gain of the square-root term", low=0.0,
             low_open=True, search=(1.0, 200.0), scale="log"),
        Gain("k2", "rad/s^3", 220.0, "gain of the integral term", low=0.0, low_open=True,
             search=(10.0, 2000.0), scale="log"),
    ),
    memory=(Memory("w_r", "rad/s^2", "right wheel's integral term"),
            Memory("w_l", "rad/s^2", "left wheel's integral term")),
    outputs=(Output("s_r", "rad/s", "right wheel's sliding variable ė + λe"),
             Output("s_l", "rad/s", "left wheel's sliding variable")),
    sliding=("s_r", "s_l"),
    step=step,
)
