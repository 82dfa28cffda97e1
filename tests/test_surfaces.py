"""The GFT sliding function G (thesis eq 2.34) and its derivative G′, with the |e| guard.

Expected values come from independent transcriptions of eq 2.34 (``tests/oracles.py``: numpy
exp, sympy), central differences and symmetry, never from the implementation itself. Both entry
points are checked: libm's (``*_libm``, the baselines) and libmvec's, two values at a time
(``*_pair_mvec``, the thesis laws), packed and lane by lane.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.kernel import mvec, surfaces
from ddmr.kernel.surfaces import (gft_and_derivative_libm, gft_and_derivative_pair_mvec,
                                  gft_libm, gft_pair_mvec, guard_power, logistic, sign)
from oracles import FLOOR, INNER, ROT, TRANS, eq_2_34, sympy_derivative

TABLE_53 = {"rot": ROT, "trans": TRANS, "inner": INNER}
EXTREMES = (0.0, 5e-324, 1e-300, 1e-12, 0.3, 1.0, 1e3, 1e300)
CONTEXTS = {"packed": mvec.PACKED, "lanewise": mvec.LANEWISE}


def gd_libm(x, sp, floor):
    return gft_and_derivative_libm(x, sp, floor, guard_power(sp[5], floor))


def gd_mvec(x, sp, floor, vm=mvec.PACKED):
    return gft_and_derivative_pair_mvec(vm, x, -x, sp, floor, guard_power(sp[5], floor))[0]


def test_table_53_gains_are_the_schema_defaults():
    """ε = 1 as Table 5.3 gives it (not eq 2.35's formula), and every surface's defaults."""
    from ddmr.config.registry import controller_config

    ctrl = controller_config("thesis")
    names = ("alpha", "beta", "eta1", "eta2", "epsilon", "delta")
    for table, gains in ((ctrl.outer.rotational, ROT), (ctrl.outer.translational, TRANS),
                         (ctrl.inner.surface, INNER)):
        assert tuple(getattr(table, n) for n in names) == gains
    assert ctrl.inner.surface.epsilon == 1.0


@pytest.mark.parametrize("which", sorted(TABLE_53))
def test_gft_matches_straight_transcription_of_eq_2_34(which):
    sp = TABLE_53[which]
    xs = np.concatenate([-np.logspace(-12, 2.5, 200), [0.0], np.logspace(-12, 2.5, 200),
                         np.linspace(-3, 3, 121)])
    expected = eq_2_34(xs, *sp)
    np.testing.assert_allclose([gft_libm(x, sp) for x in xs], expected, rtol=1e-13, atol=0.0)
    for vm in CONTEXTS.values():
        got = np.array([gft_pair_mvec(vm, x, sp, -x, sp) for x in xs])
        np.testing.assert_allclose(got[:, 0], expected, rtol=1e-13, atol=0.0)
        np.testing.assert_array_equal(got[:, 1], -got[:, 0])  # odd, evaluated in one call


def test_packed_and_lanewise_agree_bit_for_bit():
    """The two ways a law evaluates its transcendental values give the same bits (libmvec's
    lanes are independent): what makes fast mode equal exact mode."""
    rng = np.random.default_rng(4)
    for _ in range(300):
        x1, x2 = rng.normal(0, 3, 2) * 10.0 ** rng.integers(-8, 3, 2)
        assert (gft_pair_mvec(mvec.PACKED, x1, TRANS, x2, ROT)
                == gft_pair_mvec(mvec.LANEWISE, x1, TRANS, x2, ROT))
        gp = guard_power(INNER[5], FLOOR)
        assert (gft_and_derivative_pair_mvec(mvec.PACKED, x1, x2, INNER, FLOOR, gp)
                == gft_and_derivative_pair_mvec(mvec.LANEWISE, x1, x2, INNER, FLOOR, gp))


@pytest.fixture
def pure_python(monkeypatch):
    """Make ``.py_func`` of the libm entry points call pure-Python helpers all the way down (a
    compiled helper would hide numpy-level floating-point flags from ``np.errstate``)."""
    for name in ("sign", "logistic_from_exp", "gft_arguments", "_weights_from_parts",
                 "gft_from_parts", "gft_and_derivative_from_parts", "guard_power"):
        monkeypatch.setattr(surfaces, name, getattr(surfaces, name).py_func)


@pytest.mark.parametrize("impl", ["compiled", "py_func"])
def test_gft_and_derivative_finite_odd_even_at_extremes(impl, request):
    """G odd and G′ even at 0, subnormal, tiny, huge |e|; no floating-point flag but one:
    G(±5e-324) multiplies a subnormal and so raises only *underflow* (a harmless, correct
    subnormal intermediate; the result is dominated by the |x|^δ term ≈ 1.7e-194)."""
    if impl == "py_func":
        request.getfixturevalue("pure_python")
        sp = np.array(INNER)  # numpy scalars: their flags reach np.errstate
        g_fn = gft_libm.py_func
        gd_fn = (lambda x, s, f: gft_and_derivative_libm.py_func(
            x, s, f, guard_power.py_func(s[5], f)))
    else:
        sp = INNER
        g_fn, gd_fn = gft_libm, gd_libm
    for x in EXTREMES:
        subnormal = 0.0 < x < 2.3e-308
        mode = dict(all="raise", under="ignore") if subnormal else dict(all="raise")
        with np.errstate(**mode):
            g_pos, g_neg = g_fn(x, sp), g_fn(-x, sp)
            v_pos, d_pos, _ = gd_fn(x, sp, FLOOR)
            v_neg, d_neg, _ = gd_fn(-x, sp, FLOOR)
        for value in (g_pos, g_neg, v_pos, v_neg, d_pos, d_neg):
            assert math.isfinite(value), (x, value)
        assert g_neg == -g_pos and v_pos == g_pos and v_neg == g_neg
        assert d_neg == d_pos and d_pos > 0.0  # G is increasing
    if impl == "py_func":  # the subnormal underflow is the only flag, and it is really raised
        with np.errstate(all="raise"), pytest.raises(FloatingPointError, match="underflow"):
            gd_fn(5e-324, sp, FLOOR)
    # limits: G(0) = 0; for |x| → ∞ G ≈ 2αx and G′ → 2α (σ → 1 and the β term dies)
    assert g_fn(0.0, sp) == 0.0
    assert gd_fn(1e300, sp, FLOOR)[1] == 2 * INNER[0]
    assert g_fn(1e300, sp) == 2 * INNER[0] * 1e300
    # tiny |x|: G ≈ 2β σ(η₂ε) |x|^δ (the α term is |x|^{1−δ} smaller)
    b0 = 2 * INNER[1] / (1 + math.exp(-INNER[3] * INNER[4]))
    assert g_fn(1e-300, sp) == pytest.approx(b0 * 1e-300**INNER[5], rel=1e-12)


def test_libmvec_pair_at_extremes():
    """The libmvec pair at the same extremes: finite, odd and even, within a few ulp of libm."""
    gp = guard_power(INNER[5], FLOOR)
    for x in EXTREMES:
        (v, d, _), (v2, d2, _) = gft_and_derivative_pair_mvec(mvec.PACKED, x, -x, INNER, FLOOR,
                                                              gp)
        assert math.isfinite(v) and math.isfinite(d) and v2 == -v and d2 == d
        assert v == pytest.approx(gd_libm(x, INNER, FLOOR)[0], rel=1e-14, abs=0.0)
        assert d == pytest.approx(gd_libm(x, INNER, FLOOR)[1], rel=1e-14, abs=0.0)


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
    sp = TABLE_53[which]
    dsym = sympy_derivative(sp)
    xs = np.concatenate([np.logspace(-3, 2, 60), np.linspace(0.05, 4.0, 80)])
    for x in np.concatenate([xs, -xs]):
        for got, guarded in ((gd_libm(x, sp, FLOOR)[1:]), (gd_mvec(x, sp, FLOOR)[1:])):
            assert not guarded
            assert got == pytest.approx(dsym(float(x)), rel=1e-12)


def test_derivative_matches_central_differences():
    for x in np.concatenate([np.linspace(-5, -0.01, 50), np.linspace(0.01, 5, 50)]):
        h = 1e-6 * max(abs(x), 1e-2)
        fd = (gft_libm(x + h, INNER) - gft_libm(x - h, INNER)) / (2 * h)
        assert gd_libm(x, INNER, FLOOR)[1] == pytest.approx(fd, rel=1e-7)


@pytest.mark.parametrize("floor", [1e-12, 1e-6, 1e-4, 1e-3])
def test_guard_acts_exactly_below_floor(floor):
    """Below the floor G′ equals the formula with |e| := floor in δ|e|^{δ−1} only; at and above
    it, the unguarded derivative (sympy)."""
    alpha, beta, eta1, eta2, eps, delta = INNER
    dsym = sympy_derivative(INNER)
    just_below = np.nextafter(floor, 0.0)
    for derivative in (gd_libm, gd_mvec):
        for x in (floor, 2 * floor, np.nextafter(floor, 1.0)):
            for sx in (x, -x):
                _, d, guarded = derivative(sx, INNER, floor)
                assert not guarded
                assert d == pytest.approx(dsym(float(sx)), rel=1e-10)
        for x in (0.0, 5e-324, 1e-300, 0.5 * floor, just_below):
            for sx in (x, -x):
                _, d, guarded = derivative(sx, INNER, floor)
                assert guarded
                u = abs(sx)
                a_w = 2 * alpha / (1 + math.exp(-eta1 * (u - eps)))
                b_w = 2 * beta / (1 + math.exp(eta2 * (u - eps)))
                da = eta1 * a_w * (1 - a_w / (2 * alpha))
                db = -eta2 * b_w * (1 - b_w / (2 * beta))
                expected = a_w + da * u + db * u**delta + b_w * delta * floor**(delta - 1)
                assert d == pytest.approx(expected, rel=1e-13)
        # the guarded value is the largest G′ takes: it bounds every unguarded |e| ≥ floor
        bound = derivative(0.0, INNER, floor)[1]
        assert all(derivative(x, INNER, floor)[1] <= bound * (1 + 1e-12)
                   for x in np.logspace(math.log10(floor), 2, 200))
