"""Non-singular terminal sliding-mode control (Feng, Yu & Man 2002) on each wheel:

    s = e + (1/β)|ė|^{p/q} sign ė  (1 < p/q < 2, p and q odd),
    u = φ̈_d + (β q/p)|ė|^{2−p/q} sign ė + k s + η sat(s/φ),

so ṡ = −(p/(qβ))|ė|^{p/q−1}(k s + η sat(s/φ) + ρ): no negative power of anything. Powers are
libm's."""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output
from ddmr.kernel.surfaces import saturation, sign


@kernel_function
def wheel(e, e_dot, acc_d, g, ratio):
    """(u [rad/s²], s [rad/s])."""
    beta = g[0]
    u_d = abs(e_dot)
    s = e + (u_d ** ratio) * sign(e_dot) / beta
    u = (acc_d + (beta / ratio) * (u_d ** (2.0 - ratio)) * sign(e_dot) + g[3] * s
         + g[4] * saturation(s, g[5]))
    return u, s


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    ratio = g[1] / g[2]
    u_r, s_r = wheel(x[0], x[2], x[4], g, ratio)
    u_l, s_l = wheel(x[1], x[3], x[5], g, ratio)
    return u_r, u_l, (s_r, s_l), m, 0


def _exponents(values):
    p, q = values["p"], values["q"]
    if q % 2 == 0 or p % 2 == 0 or not 1.0 < p / q < 2.0:
        return f"p and q must be odd with 1 < p/q < 2, got p={p}, q={q}"
    return None


LAW = InnerLaw(
    name="ntsmc",
    title="non-singular terminal SMC (Feng, Yu & Man 2002)",
    reference="Feng, Yu & Man, Automatica 38(12), 2002",
    gains=(
        Gain("beta", "(rad/s)^(p/q)/rad", 40.0, "gain of the terminal term", low=0.0,
             low_open=True, search=(1.0, 400.0), scale="log"),
        Gain("p", "1", 5, "numerator of the exponent p/q (odd)", low=0.0, low_open=True,
             integer="odd"),
        Gain("q", "1", 3, "denominator of the exponent p/q (odd)", low=0.0, low_open=True,
             integer="odd"),
        Gain("k", "1/s", 20.0, "proportional reaching rate", low=0.0, search=(0.0, 100.0)),
        Gain("eta", "rad/s^2", 10.5, "switching gain", low=0.0, search=(0.0, 50.0)),
        Gain("boundary_layer", "rad", 0.0, "boundary-layer width φ (0: sign)", low=0.0,
             search=(0.0, 1.0)),
    ),
    outputs=(Output("s_r", "rad", "right wheel's sliding variable e + |ė|^(p/q) sign(ė)/β"),
             Output("s_l", "rad", "left wheel's sliding variable")),
    sliding=("s_r", "s_l"),
    check=_exponents,
    step=step,
)
