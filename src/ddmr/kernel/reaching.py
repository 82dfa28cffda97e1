"""The quick reaching law with variable exponents (thesis eqs 2.43-2.45 and 4.24, as corrected).

    ṡ = −R(s),  R(s) = k₁|s|^{g₁} sign s + k₂|s|^{g₂} sign s + (ρ_max + σ) sign s,
    g₁(s) = f₀ + f₁ tanh(s^ρ) − f₂ tanh(λ s²),
    g₂(s) = g = f₀ + f₁ − f₂ when |s| ≥ 1, and 1 when |s| < 1  (eq 4.24 prints the cases swapped).

ρ (Table 5.3's r = 600) is a positive even integer, so s^ρ = |s|^ρ; it is evaluated in log space
(log_p = ρ log|s|) so that |s| > 1 does not overflow. The law is the tuple
``rp = (k₁, k₂, f₀, f₁, f₂, ρ, λ, ρ_max, σ)``. Transcendental values come from libmvec
(``ddmr.kernel.mvec``), two wheels at a time. Both tanh terms saturate: their arguments are clamped before the call
and the saturated regimes are decided from the unclamped values (``reaching_exponents_from``),
so the same code serves a single run and fast mode's lanes.
"""

from __future__ import annotations

import math


from ddmr.kernel.jit import kernel_function

from ddmr.kernel import mvec
from ddmr.kernel.surfaces import sign

__all__ = ["TANH_POWER_HIGH", "TANH_POWER_LOW", "TANH_LAMBDA_LIMIT", "TANH_ARG_MAX",
           "reaching_log_arguments", "reaching_exponents_from", "reaching_from_powers",
           "clamped_reaching_arguments", "exponents_pair", "reaching_terms", "reaching_term",
           "reaching_exponents"]

TANH_POWER_HIGH = 3.0  # u^ρ > e³: tanh(u^ρ) = 1 to float64 precision (tanh 20 = 1 − 8e-18)
TANH_POWER_LOW = -60.0  # u^ρ < e^{−60}: a term far below the rounding of g₁
TANH_LAMBDA_LIMIT = 1e150  # λs² would overflow for |s| ≳ 1e153; tanh(λs²) is 1.0 long before
TANH_ARG_MAX = 40.0  # tanh(40) = 1.0 in float64: a larger argument changes nothing


@kernel_function
def reaching_log_arguments(u, log_u, rp):
    """(log_p, λu²) with log_p = ρ log u [the log of u^ρ], u = |s| > 0 (λu² is +inf, not an
    overflow, beyond ``TANH_LAMBDA_LIMIT``, where its tanh is 1)."""
    return rp[5] * log_u, (rp[6] * u * u if u < TANH_LAMBDA_LIMIT else math.inf)


@kernel_function
def clamped_reaching_arguments(u, log_u, rp):
    """``reaching_log_arguments`` clamped to where their tanh terms are not yet saturated: what
    the tanh calls take (the saturated regimes are decided from the unclamped log_p)."""
    log_p, lam_u2 = reaching_log_arguments(u, log_u, rp)
    return min(max(log_p, TANH_POWER_LOW), TANH_POWER_HIGH), min(lam_u2, TANH_ARG_MAX)


@kernel_function
def reaching_exponents_from(u, log_p, tanh_power, tanh_lam, rp):
    """(g₁, g₂) given tanh(exp(log_p)) and tanh(λu²); the saturated regimes of both tanh terms
    are decided here, so the caller may pass values of clamped arguments."""
    f0, f1, f2 = rp[2], rp[3], rp[4]
    if log_p > TANH_POWER_HIGH:
        t_p = 1.0
    elif log_p < TANH_POWER_LOW:
        t_p = 0.0
    else:
        t_p = tanh_power
    t_l = tanh_lam if u < TANH_LAMBDA_LIMIT else 1.0
    g1 = f0 + f1 * t_p - f2 * t_l
    g2 = (f0 + f1 - f2) if u >= 1.0 else 1.0
    return g1, g2


@kernel_function
def reaching_from_powers(s, u, g2, power1, power2, rp):
    """R(s) given power1 = u^{g₁} = exp(g₁ log u) and power2 = exp(g₂ log u) (u itself is used
    when g₂ = 1); R(0) = 0."""
    if u == 0.0:
        return 0.0
    p2 = u if g2 == 1.0 else power2
    return (rp[0] * power1 + rp[1] * p2 + rp[7] + rp[8]) * sign(s)


@kernel_function
def exponents_pair(vm, u1, log1, u2, log2, rp):
    """(g₁(s₁), g₂(s₁), g₁(s₂), g₂(s₂)) from u = |s| and log u of each. tanh(u^ρ) is needed
    only between its saturated regimes: a single run skips it when both are saturated (over
    lanes the branch becomes a select, and either way the regimes are decided from log_p)."""
    lp1, _ = reaching_log_arguments(u1, log1, rp)
    lp2, _ = reaching_log_arguments(u2, log2, rp)
    clp1, clam1 = clamped_reaching_arguments(u1, log1, rp)
    clp2, clam2 = clamped_reaching_arguments(u2, log2, rp)
    if (not (lp1 > TANH_POWER_HIGH or lp1 < TANH_POWER_LOW)
            or not (lp2 > TANH_POWER_HIGH or lp2 < TANH_POWER_LOW)):  # NaN counts as inside
        tp1, tp2 = mvec.each_tanh(vm, mvec.each_exp(vm, (clp1, clp2)))
    else:
        tp1 = 0.0
        tp2 = 0.0
    tl1, tl2 = mvec.each_tanh(vm, (clam1, clam2))
    g11, g21 = reaching_exponents_from(u1, lp1, tp1, tl1, rp)
    g12, g22 = reaching_exponents_from(u2, lp2, tp2, tl2, rp)
    return g11, g21, g12, g22


@kernel_function
def reaching_terms(vm, s1, s2, rp):
    """(R(s₁), R(s₂)) for the two wheels, so that ṡ = −R(s); the logs, tanhs and exps of the
    two are evaluated together (``mvec.each_*``)."""
    u1 = abs(s1)
    u2 = abs(s2)
    log1, log2 = mvec.each_log(vm, (u1, u2))
    g11, g21, g12, g22 = exponents_pair(vm, u1, log1, u2, log2, rp)
    pa1, pa2 = mvec.each_exp(vm, (g11 * log1, g12 * log2))
    if g21 != 1.0 or g22 != 1.0:
        pb1, pb2 = mvec.each_exp(vm, (g21 * log1, g22 * log2))
    else:
        pb1 = u1
        pb2 = u2
    return (reaching_from_powers(s1, u1, g21, pa1, pb1, rp),
            reaching_from_powers(s2, u2, g22, pa2, pb2, rp))


@kernel_function
def reaching_term(vm, s, rp):
    """R(s) for one value (``reaching_terms`` of the pair (s, s))."""
    return reaching_terms(vm, s, s, rp)[0]


@kernel_function
def reaching_exponents(vm, s, rp):
    """(g₁(s), g₂(s)); at s = 0, (f₀, 1) (the limits)."""
    u = abs(s)
    if u == 0.0:
        return rp[2], 1.0
    log_u = mvec.log(u)
    g1, g2, _, _ = exponents_pair(vm, u, log_u, u, log_u, rp)
    return g1, g2
