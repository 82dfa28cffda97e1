"""The thesis's GFT surface with a plain exponential reaching law, on each wheel:

    s = ė + G(e),   u = φ̈_d + G′(e) ė + k s + η sign s,

so ṡ = −k s − η sign s − ρ. |e| is floored at the cascade's guard floor in G′ (counted). The
surface's exps and power are libm's."""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output, surface_gains
from ddmr.kernel.surfaces import gft_and_derivative_libm, guard_power, sign


@kernel_function
def wheel(e, e_dot, acc_d, g, floor, guarded_power):
    """(u [rad/s²], s [rad/s], guard_acted)."""
    value, derivative, guarded = gft_and_derivative_libm(e, g[0:6], floor, guarded_power)
    s = e_dot + value
    return acc_d + derivative * e_dot + g[6] * s + g[7] * sign(s), s, guarded


@kernel_function
def prepare(g, c):
    return (guard_power(g[5], c[2]),)


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    u_r, s_r, acted_r = wheel(x[0], x[2], x[4], g, c[2], k[0])
    u_l, s_l, acted_l = wheel(x[1], x[3], x[5], g, c[2], k[0])
    return u_r, u_l, (s_r, s_l), m, int(acted_r) + int(acted_l)


LAW = InnerLaw(
    name="gft-exp",
    title="thesis GFT surface with a plain exponential reaching law",
    reference="the thesis, eq 2.34, with the exponential reaching law of Gao & Hung (1993)",
    gains=surface_gains("surface", "rad") + (
        Gain("k", "1/s", 10.0, "proportional reaching rate", low=0.0, search=(0.0, 100.0)),
        Gain("eta", "rad/s^2", 10.5, "switching gain", low=0.0, search=(0.0, 50.0)),
    ),
    outputs=(Output("s_r", "rad/s", "right wheel's sliding variable s = ė + G(e)"),
             Output("s_l", "rad/s", "left wheel's sliding variable")),
    sliding=("s_r", "s_l"),
    prepare=prepare,
    n_prepared=1,
    step=step,
)
