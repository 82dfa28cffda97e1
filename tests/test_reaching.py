"""The quick reaching law (thesis eqs 2.43-2.45, 4.24 with the g₂ cases as in eq 2.45).

Expected values come from a 50-digit mpmath transcription of
    g₁ = f₀ + f₁ tanh(s^ρ) − f₂ tanh(λ s²),  g₂ = g (|s| ≥ 1), 1 (|s| < 1),  g = f₀ + f₁ − f₂,
    R(s) = k₁|s|^{g₁} sign s + k₂|s|^{g₂} sign s + (ρ_max + σ) sign s,
and from the regime limits of eq 2.45.
"""

from __future__ import annotations

import math
import sys

import mpmath
import numpy as np
import pytest

from ddmr.config.registry import controller_config
from ddmr.kernel import mvec, reaching
from oracles import (F0, F1, F2, K1, K2, LAM, REACHING, RHO, RHO_MAX, SIGMA, mp_exponents,
                     mp_reaching)

G = F0 + F1 - F2  # = 1.3
RP = REACHING
VM = mvec.PACKED


def reaching_exponents(s, rp):
    return reaching.reaching_exponents(VM, s, rp)


def reaching_term(s, rp):
    return reaching.reaching_term(VM, s, rp)


@pytest.fixture
def pure_python(monkeypatch):
    """``.py_func`` with pure-Python helpers, so numpy flags reach ``np.errstate``."""
    for name in ("sign", "reaching_log_arguments", "clamped_reaching_arguments",
                 "reaching_exponents_from", "reaching_from_powers", "exponents_pair",
                 "reaching_terms"):
        monkeypatch.setattr(reaching, name, getattr(reaching, name).py_func)


def test_table_53_gains_are_the_schema_defaults():
    inner = controller_config("thesis").inner
    got = (inner.k1, inner.k2, inner.f0, inner.f1, inner.f2, inner.rho, inner.lam,
           inner.rho_max, inner.sigma)
    assert got == (K1, K2, F0, F1, F2, RHO, LAM, RHO_MAX, SIGMA)


def test_packed_and_lanewise_agree_bit_for_bit():
    for s1 in (0.0, 1e-300, 0.3, 0.999, 1.0, 1.2, 1e5, -2.0):
        for s2 in (-0.0, 5e-324, -0.7, 3.0, 1e200):
            assert (reaching.reaching_terms(mvec.PACKED, s1, s2, RP)
                    == reaching.reaching_terms(mvec.LANEWISE, s1, s2, RP))


def _grid():
    mags = np.concatenate([np.logspace(-300, 300, 241), np.linspace(0.01, 3.0, 300),
                           [1.0, np.nextafter(1.0, 0.0), np.nextafter(1.0, 2.0), 1.001, 0.999]])
    return np.concatenate([mags, -mags])


def test_exponents_match_mpmath_transcription():
    for s in _grid():
        g1, g2 = reaching_exponents(s, RP)
        m1, m2 = mp_exponents(s)
        assert g1 == pytest.approx(float(m1), abs=1e-14), s
        assert g2 == float(m2), s


def test_reaching_term_matches_mpmath_transcription():
    """R agrees to 1e-12 wherever it is representable (|s| ≲ 1e236, where k₁|s|^1.3 < 1.8e308)."""
    for s in _grid():
        if abs(s) > 1e230:
            continue
        assert reaching_term(s, RP) == pytest.approx(float(mp_reaching(s)), rel=1e-12), s


@pytest.mark.parametrize("s_mag", [1.05, 1.5, 3.0, 1e3, 1e100])
def test_regime_far_from_surface(s_mag):
    """|s| ≥ 1: g₁ → g (s^600 ≫ 1, λs² ≫ 1) and g₂ = g, so ṡ = −(k₁+k₂)|s|^g sign s − (ρ+σ)."""
    for s in (s_mag, -s_mag):
        g1, g2 = reaching_exponents(s, RP)
        assert g1 == pytest.approx(G, abs=1e-12)
        assert g2 == G
        expected = ((K1 + K2) * s_mag**G + RHO_MAX + SIGMA) * math.copysign(1.0, s)
        assert reaching_term(s, RP) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("s_mag", [0.2, 0.5, 0.9, 0.95])
def test_regime_moderate(s_mag):
    """0 < |s| < 1 away from both ends: s^600 ≈ 0 and λs² ≫ 1, so g₁ ≈ f₀ − f₂, g₂ = 1."""
    for s in (s_mag, -s_mag):
        g1, g2 = reaching_exponents(s, RP)
        assert g1 == pytest.approx(F0 - F2, abs=1e-12)
        assert g2 == 1.0
        # f₀ − f₂ = 0: the k₁ term is the constant k₁ (up to the 1e-12 in g₁)
        expected = (K1 * s_mag**(F0 - F2) + K2 * s_mag + RHO_MAX + SIGMA) * math.copysign(1, s)
        assert reaching_term(s, RP) == pytest.approx(expected, rel=1e-11)


@pytest.mark.parametrize("s_mag", [1e-300, 1e-100, 1e-12, 1e-7])
def test_regime_near_zero(s_mag):
    """|s| → 0: both tanh terms vanish, g₁ → f₀ (to λs² = 4e-12 at most), g₂ = 1."""
    for s in (s_mag, -s_mag):
        g1, g2 = reaching_exponents(s, RP)
        assert g1 == pytest.approx(F0, abs=F2 * LAM * s_mag**2 * 1.01 + 1e-16)
        assert g2 == 1.0
    assert reaching_exponents(0.0, RP) == (F0, 1.0)


def test_g2_boundary_is_closed_at_one():
    assert reaching_exponents(1.0, RP)[1] == G
    assert reaching_exponents(-1.0, RP)[1] == G
    assert reaching_exponents(np.nextafter(1.0, 0.0), RP)[1] == 1.0


def test_reaching_term_zero_and_odd():
    assert reaching_term(0.0, RP) == 0.0
    assert reaching_term(-0.0, RP) == 0.0
    for s in _grid():
        if abs(s) > 1e230:
            continue
        assert reaching_term(-s, RP) == -reaching_term(s, RP)
    # just off the surface the switching term ρ_max + σ remains: R is discontinuous at 0
    assert reaching_term(1e-300, RP) == pytest.approx(RHO_MAX + SIGMA, rel=1e-12)


def test_no_overflow_in_exponents_up_to_1e300(pure_python):
    """s^600 for |s| up to 1e300 (i.e. 1e180000) is evaluated in log space: no flag at all."""
    with np.errstate(all="raise"):
        for s in (1e300, -1e300, 1e10, 1.001, 1.0, 0.999, 0.5, 1e-10, 1e-100):
            g1, g2 = reaching.reaching_exponents.py_func(VM, s, np.array(RP))
            assert math.isfinite(g1) and math.isfinite(g2)
            assert g1 == pytest.approx(float(mp_exponents(s)[0]), abs=1e-14)
        # R itself is finite and right for |s| = 1e200 (k₁|s|^1.3 ≈ 1e260)
        for s in (1e200, -1e200):
            assert reaching.reaching_term.py_func(VM, s, np.array(RP)) == pytest.approx(
                float(mp_reaching(s)), rel=1e-12)


def test_reaching_term_beyond_float_range_is_signed_infinity():
    """For |s| = 1e300 the true R (≈ 5e390, mpmath) exceeds the float64 range; the compiled law
    returns ±inf (which the kernel's finiteness check turns into a reported divergence)."""
    assert abs(mp_reaching(1e300)) > sys.float_info.max
    assert reaching_term(1e300, RP) == math.inf
    assert reaching_term(-1e300, RP) == -math.inf


def test_reaching_term_monotone_in_s():
    """R is increasing on s > 0 (each term is), so the law pushes harder the further off."""
    s = np.concatenate([np.logspace(-8, 3, 400)])
    r = np.array([reaching_term(x, RP) for x in s])
    assert np.all(np.diff(r) > 0)
