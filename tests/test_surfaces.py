"""The GFT sliding function G (thesis eq 2.34) and its derivative G′, with the |e| guard.

Expected values come from independent transcriptions of eq 2.34 (numpy exp, sympy), central
differences and symmetry, never from the implementation itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from ddmr.control import inner, reaching, surfaces
from ddmr.control.inner import VARIANT_CORRECTED, VARIANT_THESIS_LITERAL, gftsmc_qr_acceleration
from ddmr.control.reaching import reaching_vector
from ddmr.control.surfaces import gft, gft_and_derivative, gft_derivative, logistic, sign
from ddmr.control.surfaces import surface_vector
from ddmr.config.schema import GftsmcQrInner, ThesisOuter

# Table 5.3: (α, β, η₁, η₂, ε, δ)
ROT = (5.0, 1.0, 1.2, 1.4, 1.0, 0.6)
TRANS = (10.0, 1.0, 1.2, 1.4, 1.0, 0.6)
INNER = (5.0, 1.0, 1.2, 1.4, 1.0, 0.6)
TABLE_53 = {"rot": ROT, "trans": TRANS, "inner": INNER}
FLOOR = 1e-4  # [rad] the schema's default guard floor

EXTREMES = (0.0, 5e-324, 1e-300, 1e-12, 0.3, 1.0, 1e3, 1e300)


@pytest.fixture
def pure_python(monkeypatch):
    """Make the ``.py_func`` of the laws call pure-Python helpers all the way down (a compiled
    helper would hide numpy-level floating-point flags from ``np.errstate``)."""
    for module, names in ((surfaces, ("sign", "logistic_from_exp", "logistic", "gft_arguments",
                                      "_weights_from_parts", "gft_from_parts",
                                      "gft_and_derivative_from_parts", "gft_and_derivative")),
                          (reaching, ("sign", "reaching_log_arguments", "reaching_exponents_from",
                                      "reaching_from_powers", "_exponents")),
                          (inner, ("gft_and_derivative", "reaching_term", "gftsmc_qr_combine"))):
        for name in names:
            monkeypatch.setattr(module, name, getattr(module, name).py_func)


def eq_2_34(x, alpha, beta, eta1, eta2, eps, delta):
    """Straight transcription of eq 2.34 with numpy exp (safe for |x| ≲ 500)."""
    x = np.asarray(x, dtype=np.float64)
    ax = np.abs(x)
    return (2 * alpha / (1 + np.exp(-eta1 * (ax - eps))) * x
            + 2 * beta / (1 + np.exp(eta2 * (ax - eps))) * ax**delta * np.sign(x))


def sympy_derivative(gains):
    """G′ from sympy, separately for x > 0 and x < 0 (G is not differentiable at 0)."""
    alpha, beta, eta1, eta2, eps, delta = (sympy.nsimplify(g) for g in gains)
    x = sympy.symbols("x", real=True)
    g = (2 * alpha / (1 + sympy.exp(-eta1 * (sympy.Abs(x) - eps))) * x
         + 2 * beta / (1 + sympy.exp(eta2 * (sympy.Abs(x) - eps))) * sympy.Abs(x)**delta
         * sympy.sign(x))
    pos = sympy.lambdify(x, sympy.diff(g.subs({sympy.Abs(x): x, sympy.sign(x): 1}), x), "math")
    neg = sympy.lambdify(x, sympy.diff(g.subs({sympy.Abs(x): -x, sympy.sign(x): -1}), x), "math")
    return lambda v: pos(v) if v > 0 else neg(v)


def test_table_53_gains_are_the_schema_defaults():
    outer, inner = ThesisOuter(), GftsmcQrInner()
    assert outer.rotational.as_tuple() == ROT
    assert outer.translational.as_tuple() == TRANS
    assert inner.surface.as_tuple() == INNER


@pytest.mark.parametrize("which", sorted(TABLE_53))
def test_gft_matches_straight_transcription_of_eq_2_34(which):
    gains = TABLE_53[which]
    sp = surface_vector(*gains)
    xs = np.concatenate([-np.logspace(-12, 2.5, 200), [0.0], np.logspace(-12, 2.5, 200),
                         np.linspace(-3, 3, 121)])
    expected = eq_2_34(xs, *gains)
    got = np.array([gft(x, sp) for x in xs])
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("impl", ["compiled", "py_func"])
def test_gft_and_derivative_finite_odd_even_at_extremes(impl, request):
    """G odd and G′ even at 0, subnormal, tiny, huge |e|; no floating-point flag but one:
    G(±5e-324) multiplies a subnormal and so raises only *underflow* (a harmless, correct
    subnormal intermediate; the result is dominated by the |x|^δ term ≈ 1.7e-194)."""
    if impl == "py_func":
        request.getfixturevalue("pure_python")
    sp = surface_vector(*INNER)
    g_fn = gft if impl == "compiled" else gft.py_func
    gd_fn = gft_and_derivative if impl == "compiled" else gft_and_derivative.py_func
    dv_fn = gft_derivative if impl == "compiled" else gft_derivative.py_func
    for x in EXTREMES:
        subnormal = 0.0 < x < 2.3e-308
        mode = dict(all="raise", under="ignore") if subnormal else dict(all="raise")
        with np.errstate(**mode):
            g_pos, g_neg = g_fn(x, sp), g_fn(-x, sp)
            v_pos, d_pos, _ = gd_fn(x, sp, FLOOR)
            v_neg, d_neg, _ = gd_fn(-x, sp, FLOOR)
            dv_pos, _ = dv_fn(x, sp, FLOOR)
        for value in (g_pos, g_neg, v_pos, v_neg, d_pos, d_neg):
            assert math.isfinite(value), (x, value)
        assert g_neg == -g_pos and v_pos == g_pos and v_neg == g_neg
        assert d_neg == d_pos and dv_pos == d_pos
        assert d_pos > 0.0  # G is increasing
    if impl == "py_func":  # the subnormal underflow is the only flag, and it is really raised
        with np.errstate(all="raise"), pytest.raises(FloatingPointError, match="underflow"):
            gft_and_derivative.py_func(5e-324, sp, FLOOR)
    # limits: G(0) = 0; for |x| → ∞ G ≈ 2αx and G′ → 2α (σ → 1 and the β term dies)
    assert g_fn(0.0, sp) == 0.0
    assert gd_fn(1e300, sp, FLOOR)[1] == 2 * INNER[0]
    assert g_fn(1e300, sp) == 2 * INNER[0] * 1e300
    # tiny |x|: G ≈ 2β σ(η₂ε) |x|^δ (the α term is |x|^{1−δ} smaller)
    b0 = 2 * INNER[1] / (1 + math.exp(-INNER[3] * INNER[4]))
    assert g_fn(1e-300, sp) == pytest.approx(b0 * 1e-300**INNER[5], rel=1e-12)


def test_sign_and_logistic_edge_cases():
    assert (sign(3.0), sign(-2.0), sign(0.0), sign(-0.0), sign(math.nan)) == (1, -1, 0, 0, 0)
    with np.errstate(all="raise"):
        for z in (-1e300, -745.0, -30.0, 0.0, 30.0, 745.0, 1e300):
            for fn in (logistic, logistic.py_func):
                val = fn(z)
                assert 0.0 <= val <= 1.0
                assert val + fn(-z) == pytest.approx(1.0, abs=1e-15)
    assert logistic(0.0) == 0.5
    assert logistic(2.0) == pytest.approx(1 / (1 + math.exp(-2.0)), rel=1e-15)


@pytest.mark.parametrize("which", sorted(TABLE_53))
def test_derivative_matches_sympy(which):
    gains = TABLE_53[which]
    sp = surface_vector(*gains)
    dsym = sympy_derivative(gains)
    xs = np.concatenate([np.logspace(-3, 2, 60), np.linspace(0.05, 4.0, 80)])
    for x in np.concatenate([xs, -xs]):
        got, guarded = gft_derivative(x, sp, FLOOR)
        assert not guarded
        assert got == pytest.approx(dsym(float(x)), rel=1e-12)


def test_derivative_matches_central_differences():
    sp = surface_vector(*INNER)
    for x in np.concatenate([np.linspace(-5, -0.01, 50), np.linspace(0.01, 5, 50)]):
        h = 1e-6 * max(abs(x), 1e-2)
        fd = (gft(x + h, sp) - gft(x - h, sp)) / (2 * h)
        assert gft_derivative(x, sp, FLOOR)[0] == pytest.approx(fd, rel=1e-7)


@pytest.mark.parametrize("floor", [1e-12, 1e-6, 1e-4, 1e-3])
def test_guard_acts_exactly_below_floor(floor):
    """Below the floor G′ equals the formula with |e| := floor in δ|e|^{δ−1} only; at and above
    it, the unguarded derivative (sympy)."""
    gains = INNER
    alpha, beta, eta1, eta2, eps, delta = gains
    sp = surface_vector(*gains)
    dsym = sympy_derivative(gains)
    just_below = np.nextafter(floor, 0.0)
    for x in (floor, 2 * floor, np.nextafter(floor, 1.0)):
        for sx in (x, -x):
            d, guarded = gft_derivative(sx, sp, floor)
            assert not guarded
            assert d == pytest.approx(dsym(float(sx)), rel=1e-10)
    for x in (0.0, 5e-324, 1e-300, 0.5 * floor, just_below):
        for sx in (x, -x):
            d, guarded = gft_derivative(sx, sp, floor)
            assert guarded
            u = abs(sx)
            a_w = 2 * alpha / (1 + math.exp(-eta1 * (u - eps)))
            b_w = 2 * beta / (1 + math.exp(eta2 * (u - eps)))
            da = eta1 * a_w * (1 - a_w / (2 * alpha))
            db = -eta2 * b_w * (1 - b_w / (2 * beta))
            expected = a_w + da * u + db * u**delta + b_w * delta * floor**(delta - 1)
            assert d == pytest.approx(expected, rel=1e-13)
    # the guarded value is the largest G′ takes: it bounds every unguarded |e| ≥ floor
    bound = gft_derivative(0.0, sp, floor)[0]
    assert all(gft_derivative(x, sp, floor)[0] <= bound * (1 + 1e-12)
               for x in np.logspace(math.log10(floor), 2, 200))


@pytest.mark.parametrize("variant", [VARIANT_CORRECTED, VARIANT_THESIS_LITERAL])
@pytest.mark.parametrize("impl", ["compiled", "py_func"])
def test_inner_acceleration_finite_at_zero_and_tiny_error(variant, impl, request):
    if impl == "py_func":
        request.getfixturevalue("pure_python")
    sp = surface_vector(*INNER)
    rp = reaching_vector(2.0, 3.0, 0.5, 1.3, 0.5, 600.0, 400.0, 10.0, 0.5)
    fn = gftsmc_qr_acceleration if impl == "compiled" else gftsmc_qr_acceleration.py_func
    for e in (0.0, 1e-300, -1e-300):
        for e_dot in (0.0, 1e-300, -3.0, 361.0):
            for acc_d in (0.0, -50.0):
                # overflow/invalid/divide always raise; when 0 < |s| < 1e-100, λs² underflows
                # to 0 (correct far below rounding), so underflow alone is allowed there
                tiny_s = abs(e_dot) < 1e-100 and (e != 0.0 or e_dot != 0.0)
                mode = dict(all="raise", under="ignore") if tiny_s else dict(all="raise")
                with np.errstate(**mode):
                    u, s, guarded = fn(e, e_dot, acc_d, sp, rp, FLOOR, variant)
                assert math.isfinite(u) and math.isfinite(s)
                # s = ė + G(e) with G(e) ≲ 1e-180 here
                assert s == pytest.approx(e_dot, abs=1e-170)
                # the guard is reported by the corrected law only (literal uses no G′)
                assert guarded == (variant == VARIANT_CORRECTED)
                if e_dot == 0.0:
                    # s = G(e) ≈ 0: u = φ̈_d + R(s), |R| = ρ_max+σ unless s is exactly 0
                    assert abs(u - acc_d) <= 10.5 + 1e-9
