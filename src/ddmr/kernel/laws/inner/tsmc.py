"""Terminal sliding-mode control on each wheel:

    s = ė + β|e|^{q/p} sign e  (q < p, both odd),
    u = φ̈_d + β(q/p)|e|^{q/p−1} ė + k s + η sat(s/φ),

with |e| floored at the cascade's guard floor in |e|^{q/p−1} (singular at e = 0; each use of
the floor is counted like the GFT guard). Powers are libm's."""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output
from ddmr.kernel.surfaces import saturation, sign


@kernel_function
def wheel(e, e_dot, acc_d, g, gamma, floor):
    """(u [rad/s²], s [rad/s], guard_acted)."""
    beta = g[0]
    u_e = abs(e)
    s = e_dot + beta * (u_e ** gamma) * sign(e)
    guarded = u_e < floor
    slope = gamma * (floor if guarded else u_e) ** (gamma - 1.0)
    return acc_d + beta * slope * e_dot + g[3] * s + g[4] * saturation(s, g[5]), s, guarded


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    gamma = g[1] / g[2]
    u_r, s_r, acted_r = wheel(x[0], x[2], x[4], g, gamma, c[2])
    u_l, s_l, acted_l = wheel(x[1], x[3], x[5], g, gamma, c[2])
    return u_r, u_l, (s_r, s_l), m, int(acted_r) + int(acted_l)


def _exponents(values):
    q, p = values["q"], values["p"]
    if q % 2 == 0 or p % 2 == 0 or not q < p:
        return f"q and p must be odd with q < p, got q={q}, p={p}"
    return None


LAW = InnerLaw(
    name="tsmc",
    title="terminal SMC",
    reference="Man, Paplinski & Wu, IEEE Trans. Automatic Control 39(12), 1994",
    gains=(
        Gain("beta", "rad^(1-q/p)/s", 20.0, "gain of the terminal term", low=0.0,
             low_open=True, search=(1.0, 200.0), scale="log"),
        Gain("q", "1", 3, "numerator of the exponent q/p (odd)", low=0.0, low_open=True,
             integer="odd"),
        Gain("p", "1", 5, "denominator of the exponent q/p (odd, > q)", low=0.0,
             low_open=True, integer="odd"),
        Gain("k", "1/s", 10.0, "proportional reaching rate", low=0.0, search=(0.0, 100.0)),
        Gain("eta", "rad/s^2", 10.5, "switching gain", low=0.0, search=(0.0, 50.0)),
        Gain("boundary_layer", "rad/s", 0.0, "boundary-layer width φ (0: sign)", low=0.0,
             search=(0.0, 1.0)),
    ),
    outputs=(Output("s_r", "rad/s", "right wheel's sliding variable"),
             Output("s_l", "rad/s", "left wheel's sliding variable")),
    sliding=("s_r", "s_l"),
    check=_exponents,
    step=step,
)
