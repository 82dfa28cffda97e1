"""The thesis's per-wheel GFTSMC with the quick reaching law (eqs 4.23-4.30, corrected).

Per wheel, with e = φ_d − φ, ė = φ̇_d − φ̇ and the surface G (eq 2.34):

    s = ė + G(e),
    u = φ̈_d + G′(e) ė + R(s)      (variant "corrected": ṡ = −R(s) − ρ on the plant)
    u = φ̈_d + G(e) + R(s)         (variant "thesis-literal": eq 4.29 as printed)

with R the quick reaching term (``ddmr.kernel.reaching``); the cascade applies τ = M̄u + V̄η.
G′(e) contains δ|e|^{δ−1}, singular at e = 0: |e| is floored at the cascade's guard floor
there and each use of the floor is counted (the ``guard_count`` channel). The surfaces' and the
reaching law's transcendental values are libmvec's.
"""

from __future__ import annotations


from ddmr.kernel.jit import kernel_function

from ddmr.kernel.laws import Gain, InnerLaw, Output, surface_gains
from ddmr.kernel.reaching import reaching_terms
from ddmr.kernel.surfaces import gft_and_derivative_pair_mvec, guard_power

VARIANTS = ("corrected", "thesis-literal")
_LITERAL = 1.0


@kernel_function
def combine(e_dot, acc_d, g, g_prime, guarded, reach, variant):
    """(u [rad/s²], guard_acted) given G(e), G′(e) and R(s), s = ė + G(e)."""
    if variant == _LITERAL:
        return acc_d + g + reach, False
    return acc_d + g_prime * e_dot + reach, guarded


@kernel_function
def prepare(g, c):
    return (guard_power(g[5], c[2]),)


@kernel_function
def step(vm, g, k, x, m, c, Pn):
    e_r, e_l, e_r_dot, e_l_dot, acc_rd, acc_ld = x[0], x[1], x[2], x[3], x[4], x[5]
    sp = g[0:6]
    # (k₁, k₂, f₀, f₁, f₂, ρ, λ, ρ_max, σ): the order of ``ddmr.kernel.reaching``
    rp = (g[6], g[7], g[8], g[9], g[10], g[11], g[12], g[14], g[13])
    (gr, gpr, gur), (gl, gpl, gul) = gft_and_derivative_pair_mvec(vm, e_r, e_l, sp, c[2], k[0])
    s_r = e_r_dot + gr
    s_l = e_l_dot + gl
    reach_r, reach_l = reaching_terms(vm, s_r, s_l, rp)
    u_r, acted_r = combine(e_r_dot, acc_rd, gr, gpr, gur, reach_r, g[15])
    u_l, acted_l = combine(e_l_dot, acc_ld, gl, gpl, gul, reach_l, g[15])
    return u_r, u_l, (s_r, s_l), m, int(acted_r) + int(acted_l)


def _even_rho(values):
    return None if values["rho"] % 2 == 0 else f"rho must be a positive even integer, got {values['rho']}"


LAW = InnerLaw(
    name="gftsmc-qr",
    title="thesis GFTSMC with the quick reaching law (eqs 4.23-4.30, corrected)",
    reference="the thesis, eqs 2.43-2.45 and 4.23-4.30",
    gains=surface_gains("surface", "rad") + (
        Gain("k1", "(rad/s)^(1-g1)/s", 2.0, "gain of the variable-exponent term", low=0.0,
             low_open=True, search=(0.1, 20.0), scale="log"),
        Gain("k2", "(rad/s)^(1-g2)/s", 3.0, "gain of the fixed-exponent term", low=0.0,
             low_open=True, search=(0.1, 20.0), scale="log"),
        Gain("f0", "1", 0.5, "base of the exponent g1", low=0.0, low_open=True,
             search=(0.1, 1.0)),
        Gain("f1", "1", 1.3, "weight of tanh(s^rho) in g1", low=0.0, low_open=True,
             search=(0.1, 2.0)),
        Gain("f2", "1", 0.5, "weight of tanh(lambda s^2) in g1", low=0.0, low_open=True,
             search=(0.05, 1.0)),
        Gain("rho", "1", 600, "even exponent of s in tanh(s^rho)", low=0.0, low_open=True,
             integer="even"),
        Gain("lam", "(s/rad)^2", 400.0, "lambda, the scale of tanh(lambda s^2)", low=0.0,
             low_open=True, search=(10.0, 4000.0), scale="log"),
        Gain("sigma", "rad/s^2", 0.5, "margin added to rho_max in the robust term", low=0.0,
             search=(0.0, 5.0)),
        Gain("rho_max", "rad/s^2", 10.0, "bound on the matched uncertainty |rho|", low=0.0,
             search=(0.0, 50.0)),
        Gain("variant", "", "corrected",
             "corrected (G'(e) e_dot) or thesis-literal (eq 4.29 as printed, G(e))",
             choices=VARIANTS),
    ),
    outputs=(Output("s_r", "rad/s", "right wheel's sliding variable s = ė + G(e)"),
             Output("s_l", "rad/s", "left wheel's sliding variable")),
    sliding=("s_r", "s_l"),
    prepare=prepare,
    n_prepared=1,
    check=_even_rho,
    presets={"gftsmc-qr-literal": {"variant": "thesis-literal"}},
    step=step,
)
