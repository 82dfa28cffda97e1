"""The global fast terminal (GFT) sliding function of thesis eq 2.34 and its derivative.

    G(x) = 2α σ(η₁(|x| − ε)) x + 2β σ(−η₂(|x| − ε)) |x|^δ sign(x),   σ(z) = 1/(1 + e^{−z}),

which is eq 2.34 with the logistic written stably. A surface is the tuple
``sp = (α, β, η₁, η₂, ε, δ)`` (Table 5.3: (5, 1, 1.2, 1.4, 1, 0.6), α = 10 for the
translational outer surface).

G′(x) contains δ|x|^{δ−1}, singular at x = 0: ``gft_and_derivative_from_parts`` floors |x| at
``floor`` in that term only and reports whether the guard acted, so the caller can count it.

The arithmetic is written once (``gft_from_parts``, ``gft_and_derivative_from_parts``); what
differs between the entry points is where the exponentials and powers come from: libmvec
(``*_pair_mvec``, the thesis laws, two values at a time, packed in a single run and vectorised
over fast mode's lanes; ``vm`` is the loop's ``mvec.PACKED`` or ``mvec.LANEWISE``) or libm
(``*_libm``, the baselines' published numbers). Both are within a few ulp of each other.
"""

from __future__ import annotations

import math


from ddmr.kernel.jit import kernel_function

from ddmr.kernel import mvec

__all__ = ["logistic", "logistic_from_exp", "sign", "saturation", "gft_arguments",
           "gft_from_parts", "gft_and_derivative_from_parts", "guard_power", "gft_libm",
           "gft_pair_mvec", "gft_and_derivative_libm", "gft_and_derivative_pair_mvec"]


@kernel_function
def sign(x):
    """sign(x) with sign(0) = 0 (and NaN passed through as 0)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@kernel_function
def saturation(x, width):
    """sat(x/width) = clamp(x/width, −1, 1); sign(x) when width = 0."""
    if width > 0.0:
        z = x / width
        return min(max(z, -1.0), 1.0)
    return sign(x)


@kernel_function
def logistic_from_exp(z, e):
    """σ(z) given e = exp(−|z|): 1/(1 + e) for z ≥ 0, e/(1 + e) otherwise (no overflow)."""
    if z >= 0.0:
        return 1.0 / (1.0 + e)
    return e / (1.0 + e)


@kernel_function
def logistic(z):
    """σ(z) = 1/(1 + e^{−z}) without overflow for any finite z."""
    return logistic_from_exp(z, math.exp(-abs(z)))


@kernel_function
def gft_arguments(x, sp):
    """(u, z₁, z₂) = (|x|, η₁(u − ε), −η₂(u − ε)): what G's transcendental parts need
    (e₁ = exp(−|z₁|), e₂ = exp(−|z₂|), u^δ)."""
    u = abs(x)
    w = u - sp[4]
    return u, sp[2] * w, -sp[3] * w


@kernel_function
def _weights_from_parts(z1, e1, z2, e2, sp):
    """Gain weights A(u) = 2α σ(z₁) and B(u) = 2β σ(z₂)."""
    return 2.0 * sp[0] * logistic_from_exp(z1, e1), 2.0 * sp[1] * logistic_from_exp(z2, e2)


@kernel_function
def gft_from_parts(x, z1, e1, z2, e2, u_delta, sp):
    """G(x) from its parts (``gft_arguments``)."""
    a_w, b_w = _weights_from_parts(z1, e1, z2, e2, sp)
    return a_w * x + b_w * u_delta * sign(x)


@kernel_function
def guard_power(delta, floor):
    """δ·floor^{δ−1}: the term δ|x|^{δ−1} of G′ with |x| floored at ``floor`` (libm's pow)."""
    return delta * floor ** (delta - 1.0)


@kernel_function
def gft_and_derivative_from_parts(x, u, z1, e1, z2, e2, u_delta, sp, floor, guarded_power):
    """(G(x), G′(x), guard_acted) from the parts of ``gft_arguments``; ``guarded_power`` is
    δ·floor^{δ−1} (``guard_power``), used only when |x| < floor.

    G′(x) = A + A′(u) u + B′(u) u^δ + B δ u^{δ−1},  u = |x|, with A′ = η₁ A (1 − A/2α) and
    B′ = −η₂ B (1 − B/2β). G′ is even in x."""
    alpha, beta, eta1, eta2, delta = sp[0], sp[1], sp[2], sp[3], sp[5]
    a_w, b_w = _weights_from_parts(z1, e1, z2, e2, sp)
    value = a_w * x + b_w * u_delta * sign(x)
    da = eta1 * a_w * (1.0 - a_w / (2.0 * alpha))
    db = -eta2 * b_w * (1.0 - b_w / (2.0 * beta))
    guarded = u < floor
    power_term = guarded_power if guarded else delta * u_delta / u
    derivative = a_w + da * u + db * u_delta + b_w * power_term
    return value, derivative, guarded


@kernel_function
def gft_libm(x, sp):
    """G(x) of eq 2.34 for surface ``sp`` (odd in x, G(0) = 0), exps and power from libm."""
    u, z1, z2 = gft_arguments(x, sp)
    return gft_from_parts(x, z1, math.exp(-abs(z1)), z2, math.exp(-abs(z2)), u ** sp[5], sp)


@kernel_function
def gft_pair_mvec(vm, x1, sp1, x2, sp2):
    """(G(x₁) on surface sp1, G(x₂) on surface sp2), exps and powers from libmvec, evaluated
    together (``mvec.each_exp``: one call for the four exps and one for the two powers in a
    single run)."""
    u1, z11, z12 = gft_arguments(x1, sp1)
    u2, z21, z22 = gft_arguments(x2, sp2)
    e11, e12, e21, e22 = mvec.each_exp(vm, (-abs(z11), -abs(z12), -abs(z21), -abs(z22)))
    p1, p2 = mvec.each_pow(vm, (u1, u2), (sp1[5], sp2[5]))
    return (gft_from_parts(x1, z11, e11, z12, e12, p1, sp1),
            gft_from_parts(x2, z21, e21, z22, e22, p2, sp2))


@kernel_function
def gft_and_derivative_libm(x, sp, floor, guarded_power):
    """(G(x), G′(x), guard_acted) with |x| floored at ``floor`` [unit of x] in δ|x|^{δ−1};
    ``guarded_power`` = ``guard_power(δ, floor)``. Exps and power from libm."""
    u, z1, z2 = gft_arguments(x, sp)
    return gft_and_derivative_from_parts(x, u, z1, math.exp(-abs(z1)), z2, math.exp(-abs(z2)),
                                         u ** sp[5], sp, floor, guarded_power)


@kernel_function
def gft_and_derivative_pair_mvec(vm, x1, x2, sp, floor, guarded_power):
    """``gft_and_derivative_libm`` at x₁ and x₂ on one surface (the two wheels), exps and
    powers from libmvec, evaluated together; returns ((G, G′, guarded) at x₁, the same at x₂)."""
    u1, z11, z12 = gft_arguments(x1, sp)
    u2, z21, z22 = gft_arguments(x2, sp)
    e11, e12, e21, e22 = mvec.each_exp(vm, (-abs(z11), -abs(z12), -abs(z21), -abs(z22)))
    p1, p2 = mvec.each_pow(vm, (u1, u2), (sp[5], sp[5]))
    return (gft_and_derivative_from_parts(x1, u1, z11, e11, z12, e12, p1, sp, floor,
                                          guarded_power),
            gft_and_derivative_from_parts(x2, u2, z21, e21, z22, e22, p2, sp, floor,
                                          guarded_power))
