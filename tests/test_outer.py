"""Posture error (eq 4.2), its dynamics (eq 4.4) and the thesis outer law (eq 4.18).

Expected values: a rotation-matrix computation, sympy derivatives of a synthetic motion,
trapezoid-rule differences along a simulated run, and a direct transcription of eq 4.18.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from ddmr.config.registry import controller_config
from ddmr.config.schema import CircleReference, Scenario
from ddmr.kernel import mvec
from ddmr.kernel.laws.outer import thesis_gftsm
from ddmr.kernel.laws.outer.thesis_gftsm import LAW as THESIS_OUTER
from ddmr.kernel.model.kinematics import posture_error as posture_error_trig
from ddmr.kernel.references import CIRCLE, circle_vector, reference_state
from ddmr.sim import simulate
from oracles import ROT, TRANS, eq_2_34, eq_4_18, rotation_error


def posture_error(x, y, theta, x_d, y_d, theta_d):
    """The kernel's posture error with the library's trigonometry of both headings."""
    return posture_error_trig(x, y, theta, math.cos(theta), math.sin(theta), x_d, y_d, theta_d,
                              math.cos(theta_d), math.sin(theta_d))[:3]


def thesis_outer_law(x_e, y_e, theta_e, v_d, omega_d, v=0.0, omega=0.0):
    """(v_c, ω_c, s_trans, s_rot) of the thesis outer law's step."""
    x = (x_e, y_e, theta_e, math.cos(theta_e), math.sin(theta_e), v_d, omega_d, v, omega)
    v_c, w_c, (s_t, s_r), _ = THESIS_OUTER.step(mvec.PACKED, ROT + TRANS, (), x, (),
                                                (0.0, 1e-3))
    return v_c, w_c, s_t, s_r


def test_declared_gains_are_table_53():
    outer = controller_config("thesis").outer
    assert tuple(getattr(outer.rotational, n) for n in
                 ("alpha", "beta", "eta1", "eta2", "epsilon", "delta")) == ROT
    assert tuple(getattr(outer.translational, n) for n in
                 ("alpha", "beta", "eta1", "eta2", "epsilon", "delta")) == TRANS


def test_posture_error_matches_rotation_matrix():
    rng = np.random.default_rng(7)
    for _ in range(500):
        x, y, xd, yd = rng.uniform(-5, 5, 4)
        theta, theta_d = rng.uniform(-12, 12, 2)
        got = posture_error(x, y, theta, xd, yd, theta_d)
        np.testing.assert_allclose(got, rotation_error(x, y, theta, xd, yd, theta_d),
                                   rtol=1e-12, atol=1e-12)
        assert -math.pi < got[2] <= math.pi
    # distance is preserved by the rotation
    xe, ye, _ = posture_error(1.0, 2.0, 0.7, 4.0, -2.0, 0.0)
    assert math.hypot(xe, ye) == pytest.approx(5.0, rel=1e-15)
    # heading error wraps to (−π, π]: θ_d − θ = −π maps to +π
    assert posture_error(0.0, 0.0, math.pi, 0.0, 0.0, 0.0)[2] == pytest.approx(math.pi)


def _synthetic_motion():
    """A smooth, non-holonomically consistent robot motion with exact (v, ω) from sympy."""
    t = sympy.symbols("t", real=True)
    x = sympy.Rational(3, 10) + sympy.Rational(4, 5) * t + sympy.sin(2 * t) / 10
    y = -sympy.Rational(1, 5) + sympy.sin(sympy.Rational(7, 10) * t) / 2
    xd, yd = sympy.diff(x, t), sympy.diff(y, t)
    v = sympy.sqrt(xd**2 + yd**2)
    omega = (xd * sympy.diff(y, t, 2) - yd * sympy.diff(x, t, 2)) / v**2
    theta = sympy.atan2(yd, xd)
    return tuple(sympy.lambdify(t, f, "math") for f in (x, y, theta, v, omega))


def test_error_dynamics_eq_4_4_along_synthetic_motion():
    """d/dt of the posture error by central differences equals eq 4.4."""
    fx, fy, fth, fv, fw = _synthetic_motion()
    refp = circle_vector(1.0, 1.0, 1.0, 1.0, 0.0)

    def error(t):
        x_d, y_d, th_d, *_ = reference_state(CIRCLE, refp, t)
        return np.array(posture_error(fx(t), fy(t), fth(t), x_d, y_d, th_d))

    h = 1e-5
    checked = 0
    for t in np.linspace(0.1, 9.9, 60):
        e = error(t)
        if abs(e[2]) > 3.0:  # keep away from the ±π wrap
            continue
        fd = (error(t + h) - error(t - h)) / (2 * h)
        _, _, _, v_d, omega_d, *_ = reference_state(CIRCLE, refp, t)
        v, w = fv(t), fw(t)
        x_e, y_e, th_e = e
        pred = np.array([y_e * w - v + v_d * math.cos(th_e), -x_e * w + v_d * math.sin(th_e),
                         omega_d - w])
        np.testing.assert_allclose(fd, pred, rtol=0, atol=1e-8)
        checked += 1
    assert checked > 40


@pytest.fixture(scope="module")
def thesis_run():
    sc = Scenario(controller=controller_config("thesis"), reference=CircleReference(omega=1.0))
    return simulate(sc)


def _eq_4_4(r):
    x_e, y_e, th_e = r.signal("x_e"), r.signal("y_e"), r.signal("theta_e")
    v, w, v_d, w_d = r.v, r.omega, r.signal("v_d"), r.signal("omega_d")
    return np.stack([y_e * w - v + v_d * np.cos(th_e), -x_e * w + v_d * np.sin(th_e), w_d - w])


def test_error_dynamics_eq_4_4_along_simulated_run(thesis_run):
    """Between samples the torque is held, so the motion is smooth on each period: the forward
    difference of the error equals the trapezoid mean of eq 4.4 to O(T²) (the accelerations
    jump *at* the samples, which is why a central difference would only be O(T))."""
    r = thesis_run
    T = r.scenario.sim.control_period
    err = np.stack([r.signal("x_e"), r.signal("y_e"), r.signal("theta_e")])
    rates = _eq_4_4(r)
    diff = (err[:, 1:] - err[:, :-1]) / T - 0.5 * (rates[:, 1:] + rates[:, :-1])
    first = r.t[:-1] < 1.0  # large-transient second: rates up to ~16 m/s
    assert np.abs(diff[:, first]).max() <= 1e-4 * np.abs(rates).max()
    assert np.abs(diff[:, ~first]).max() <= 1e-6
    # and the check has teeth: the wrong sign of ω in ẏ_e fails by far
    wrong = -r.signal("x_e") * -r.omega + r.signal("v_d") * np.sin(r.signal("theta_e"))
    bad = (err[1, 1:] - err[1, :-1]) / T - 0.5 * (wrong[1:] + wrong[:-1])
    assert np.abs(bad[~first]).max() > 100 * np.abs(diff[:, ~first]).max()


def test_thesis_law_matches_eq_4_18():
    rng = np.random.default_rng(11)
    for _ in range(500):
        x_e, y_e = rng.uniform(-4, 4, 2)
        th_e = rng.uniform(-math.pi, math.pi)
        v_d, omega_d = rng.uniform(-3, 3, 2)
        v_c, w_c, _, _ = thesis_outer_law(x_e, y_e, th_e, v_d, omega_d)
        v_ref, w_ref = eq_4_18(x_e, y_e, th_e, v_d, omega_d)
        assert v_c == pytest.approx(v_ref, rel=1e-12, abs=1e-12)
        assert w_c == pytest.approx(w_ref, rel=1e-12, abs=1e-12)
    # on the reference (zero error) the law feeds the reference speeds forward exactly
    assert thesis_outer_law(0.0, 0.0, 0.0, 1.3, -0.4)[:2] == (1.3, -0.4)


def test_sliding_variables_eq_4_17():
    """s_trans = ż + G_trans(z), s_rot = θ̇_e + G_rot(θ_e) with ż, θ̇_e from eq 4.4; the
    dispatcher returns the same as the law and the sliding variables."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        x_e, y_e, v_d, omega_d, v, w = rng.uniform(-3, 3, 6)
        th_e = rng.uniform(-3, 3)
        _, _, s_t, s_r = thesis_outer_law(x_e, y_e, th_e, v_d, omega_d, v, w)
        x_dot = y_e * w - v + v_d * math.cos(th_e)
        y_dot = -x_e * w + v_d * math.sin(th_e)
        assert s_t == pytest.approx(x_dot - y_dot + eq_2_34(x_e - y_e, *TRANS), abs=1e-12)
        assert s_r == pytest.approx(omega_d - w + eq_2_34(th_e, *ROT), abs=1e-12)
        g_t, g_r = eq_2_34(x_e - y_e, *TRANS), eq_2_34(th_e, *ROT)
        assert thesis_gftsm.sliding_variables(x_e, y_e, math.cos(th_e), math.sin(th_e), v_d,
                                              omega_d, v, w, g_t, g_r) == pytest.approx(
            (s_t, s_r), abs=1e-12)


def test_kernel_reports_the_outer_law(thesis_run):
    """Every sample of a run: the reported (v_c, ω_c) and outer sliding variables are eq 4.18 /
    eq 4.17 of the reported posture error and the measured (v, ω)."""
    r = thesis_run
    x_e, y_e, th_e = r.signal("x_e"), r.signal("y_e"), r.signal("theta_e")
    v_d, w_d = r.signal("v_d"), r.signal("omega_d")
    v_ref, w_ref = eq_4_18(x_e, y_e, th_e, v_d, w_d)
    np.testing.assert_allclose(r.signal("v_c"), v_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.signal("omega_c"), w_ref, rtol=1e-12, atol=1e-12)
    rates = _eq_4_4(r)
    z = x_e - y_e
    s_t = rates[0] - rates[1] + eq_2_34(z, *TRANS)
    s_r = rates[2] + eq_2_34(th_e, *ROT)
    np.testing.assert_allclose(r.signal("s_outer_trans"), s_t, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(r.signal("s_outer_rot"), s_r, rtol=1e-10, atol=1e-11)
    # reference: the circle of Table 5.2 and its flat-output speeds
    np.testing.assert_allclose(r.signal("x_d"), 1 + np.cos(r.t), atol=1e-12)
    np.testing.assert_allclose(r.signal("y_d"), 1 + np.sin(r.t), atol=1e-12)
    np.testing.assert_allclose(v_d, 1.0, atol=1e-12)
    np.testing.assert_allclose(w_d, 1.0, atol=1e-12)


def test_posture_error_trig_gives_the_trigonometry_of_the_heading_error():
    """cos θ_e, sin θ_e by angle subtraction from the reference's direction equal the library
    functions of the wrapped θ_e, and the error itself equals ``posture_error``."""
    rng = np.random.default_rng(11)
    for _ in range(500):
        x, y, theta, x_d, y_d = rng.uniform(-5, 5, 5)
        theta = rng.uniform(-20, 20)
        theta_d = rng.uniform(-math.pi, math.pi)
        got = posture_error_trig(x, y, theta, math.cos(theta), math.sin(theta), x_d, y_d,
                                 theta_d, math.cos(theta_d), math.sin(theta_d))
        assert got[:3] == pytest.approx(posture_error(x, y, theta, x_d, y_d, theta_d), abs=1e-12)
        # θ_e = wrap(θ_d − θ) itself carries the rounding of θ_d − θ, up to ulp(20) ≈ 3.6e-15
        assert got[3] == pytest.approx(math.cos(got[2]), abs=1e-14)
        assert got[4] == pytest.approx(math.sin(got[2]), abs=1e-14)
