"""The plant model against an independent symbolic derivation, and its numeric building blocks.

The symbolic reference is ``ddmr.model.derivation`` (geometry -> Lagrangian -> constraints ->
Euler-Lagrange with multipliers -> null-space projection). The coded formulas are evaluated on
sympy symbols through their pure-Python bodies (``RobotParams`` properties, ``.py_func`` of the
numba functions), so "symbolically equal" means the code's own expressions, not a transcription.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from unittest import mock

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

import ddmr.config.params  # noqa: E402
from ddmr.kernel.model import derivation, dynamics  # noqa: E402
from ddmr.kernel.model.dynamics import (  # noqa: E402
    body_acceleration, coriolis_torque, kinetic_energy, sincos_shift, state_derivative,
    wheel_acceleration,
)
from ddmr.kernel.model.kinematics import (  # noqa: E402
    body_velocity, com_velocity, wheel_speeds, wrap_angle,
)
from ddmr.config.params import PARAM_INDEX, RobotParams  # noqa: E402

TABLE_5_1 = RobotParams()


# --- helpers ---------------------------------------------------------------------------------

def _symbolic_robot(p: dict):
    """An object exposing RobotParams' own property code on sympy symbols."""
    props = {k: v for k, v in vars(RobotParams).items() if isinstance(v, property)}
    obj = type("SymbolicRobot", (), props)()
    for name, sym in p.items():
        setattr(obj, name, sym)
    return obj


def _symbolic_P(p: dict) -> np.ndarray:
    """The kernel parameter vector with sympy entries, built by the kernel's own code
    (``ddmr.kernel.model.parameters.derived_parameters`` is plain arithmetic)."""
    from ddmr.kernel.model.parameters import PARAM_NAMES, derived_parameters

    values = derived_parameters(**{name: p[name] for name in derivation.PARAM_NAMES})
    P = np.array([values[name] for name in PARAM_NAMES], dtype=object)
    assert len(P) == len(PARAM_INDEX) and all(isinstance(e, sp.Basic) for e in P)
    return P


_THETA = sp.Symbol("theta", real=True)  # the heading symbol of every derivation


def _canon(e):
    """Numerator of e over a common denominator, expanded, with sin²θ -> 1 − cos²θ."""
    num = sp.expand(sp.fraction(sp.together(e))[0])
    return sp.expand(num.subs(sp.sin(_THETA) ** 2, 1 - sp.cos(_THETA) ** 2))


def _zero(expr) -> bool:
    """expr ≡ 0, decided exactly: the canonical numerator (``_canon``) is 0; otherwise a random
    rational point where it is non-zero proves it non-zero."""
    entries = list(sp.Matrix(expr)) if not isinstance(expr, sp.Basic) or hasattr(expr, "shape") \
        else [expr]
    canon = [_canon(e) for e in entries]
    if all(e == 0 for e in canon):
        return True
    rng = np.random.default_rng(0)
    for e in canon:
        point = {s: sp.Rational(int(rng.integers(1, 97)), int(rng.integers(1, 97)))
                 for s in e.free_symbols}
        if abs(complex(e.subs(point).evalf(30))) > 1e-20:
            return False
    return all(sp.simplify(e) == 0 for e in canon)


def _numeric(p: dict, robot: RobotParams) -> dict:
    return {p[n]: getattr(robot, n) for n in derivation.PARAM_NAMES}


@pytest.fixture(scope="module", params=["axle", "com"])
def deriv(request):
    return derivation.derive(request.param)


@pytest.fixture(scope="module")
def axle():
    return derivation.derive("axle")


# --- Lagrangian, constraints, Euler-Lagrange vs the thesis's printed equations -----------------

def test_kinetic_energy_from_geometry_equals_eq_3_27(axle):
    """T built from the body and wheel positions equals the thesis's compact form (3.27)."""
    p, (_, _, th, _, _), (xd, yd, thd, phrd, phld) = axle.p, axle.q, axle.qd
    rob = _symbolic_robot(p)
    T_327 = (rob.m * (xd**2 + yd**2) / 2 + p["m_c"] * p["a"] * thd * (sp.cos(th) * yd
             - sp.sin(th) * xd) + rob.I * thd**2 / 2 + p["I_w"] * (phrd**2 + phld**2) / 2)
    assert _zero(axle.T - T_327)


def test_eq_3_26_wheel_positions_are_not_rigid_but_give_the_same_energy(axle):
    """Eq 3.26 prints y_wr = y + D cos θ, y_wl = y − D cos θ. Derived from the frame, the right
    wheel is at (x + D sin θ, y − D cos θ). The printed point drifts along the body (its forward
    offset is D sin 2θ), yet its kinetic energy is the same, so 3.27 is unaffected."""
    p, q, qd = axle.p, axle.q, axle.qd
    x, y, th, D = q[0], q[1], q[2], p["D"]
    e_f = sp.Matrix([sp.cos(th), sp.sin(th)])
    e_l = sp.Matrix([-sp.sin(th), sp.cos(th)])
    derived_r = axle.positions["wheel_r"] - sp.Matrix([x, y])
    assert _zero(e_f.T * derived_r) and _zero(e_l.T * derived_r + sp.Matrix([D]))
    printed_r = sp.Matrix([D * sp.sin(th), D * sp.cos(th)])
    printed_l = -printed_r
    assert _zero((e_f.T * printed_r)[0] - D * sp.sin(2 * th))
    assert not _zero((e_f.T * printed_r)[0])

    def sq_speed(offset):
        vel = (sp.Matrix([x, y]) + offset).jacobian(q) * qd
        return (vel.T * vel)[0]

    derived = sq_speed(derived_r) + sq_speed(axle.positions["wheel_l"] - sp.Matrix([x, y]))
    assert _zero(derived - sq_speed(printed_r) - sq_speed(printed_l))


def test_constraints_and_null_space_match_eqs_3_14_3_16_3_18():
    """A(q) derived from the wheel velocities equals eq 3.16 in centre-of-mass coordinates;
    S(q) equals eq 3.18 there and eq 3.14 in axle-centre coordinates; A S = 0 in both."""
    com, axle = derivation.derive("com"), derivation.derive("axle")
    p, th = com.p, com.q[2]
    a, D, r = p["a"], p["D"], p["r"]
    s, c = sp.sin(th), sp.cos(th)
    A_316 = sp.Matrix([[-s, c, -a, 0, 0], [c, s, D, -r, 0], [c, s, -D, 0, -r]])
    S_318 = sp.Matrix([[r * (D * c - a * s) / (2 * D), r * (D * c + a * s) / (2 * D)],
                       [r * (D * s + a * c) / (2 * D), r * (D * s - a * c) / (2 * D)],
                       [r / (2 * D), -r / (2 * D)], [1, 0], [0, 1]])
    S_314 = sp.Matrix([[r * c / 2, r * c / 2], [r * s / 2, r * s / 2],
                       [r / (2 * D), -r / (2 * D)], [1, 0], [0, 1]])
    assert _zero(com.A - A_316)
    assert _zero(com.S - S_318)
    assert _zero(axle.S - S_314)
    for d in (com, axle):
        assert _zero(d.A * d.S)


def test_euler_lagrange_rows_vs_eqs_3_29_to_3_31(axle):
    """Left-hand sides of the Euler-Lagrange equations: 3.29 and 3.31 as printed are right;
    3.30 prints − m_c a θ̈ cos θ where the derivation gives +; 3.39's c(q, q̇) lacks θ̇²."""
    p, (_, _, th, _, _), qd, qdd = axle.p, axle.q, axle.qd, axle.qdd
    thd, xdd, ydd, thdd = qd[2], qdd[0], qdd[1], qdd[2]
    rob = _symbolic_robot(p)
    mca = p["m_c"] * p["a"]
    lhs = axle.M * qdd + axle.c
    eq_329 = rob.m * xdd - mca * thd**2 * sp.cos(th) - mca * thdd * sp.sin(th)
    eq_330_printed = rob.m * ydd - mca * thd**2 * sp.sin(th) - mca * thdd * sp.cos(th)
    eq_330_fixed = rob.m * ydd - mca * thd**2 * sp.sin(th) + mca * thdd * sp.cos(th)
    eq_331 = mca * (ydd * sp.cos(th) - xdd * sp.sin(th)) + rob.I * thdd
    assert _zero(lhs[0] - eq_329)
    assert not _zero(lhs[1] - eq_330_printed)
    assert _zero(lhs[1] - eq_330_fixed)
    assert _zero(lhs[2] - eq_331)
    assert _zero(lhs[3] - p["I_w"] * qdd[3]) and _zero(lhs[4] - p["I_w"] * qdd[4])
    # eq 3.39: M(q) as printed is right; its c(q, q̇) = (−m_c a cos θ, −m_c a sin θ, 0, 0, 0)
    # is missing the factor θ̇².
    M_339 = sp.Matrix([[rob.m, 0, -mca * sp.sin(th), 0, 0], [0, rob.m, mca * sp.cos(th), 0, 0],
                       [-mca * sp.sin(th), mca * sp.cos(th), rob.I, 0, 0],
                       [0, 0, 0, p["I_w"], 0], [0, 0, 0, 0, p["I_w"]]])
    c_339 = sp.Matrix([-mca * sp.cos(th), -mca * sp.sin(th), 0, 0, 0])
    assert _zero(axle.M - M_339)
    assert _zero(axle.c - thd**2 * c_339) and not _zero(axle.c - c_339)


def test_multiplier_terms_vs_eqs_3_34_to_3_38(axle):
    """The constraint forces −Aᵀλ of eq 3.28 with the thesis's own A (eq 3.16, centre-of-mass
    coordinates): 3.34, 3.35, 3.37, 3.38 as printed are right; 3.36 prints + (λ₂ − λ₃) D where
    −Aᵀλ gives − (λ₂ − λ₃) D. In axle-centre coordinates (those of the left-hand sides
    3.29-3.31) the aλ₁ term is absent altogether."""
    com = derivation.derive("com")
    th, (l1, l2, l3), p = com.q[2], com.lam, com.p
    a, D, r = p["a"], p["D"], p["r"]
    rhs = -com.A.T * com.lam
    printed = [l1 * sp.sin(th) - (l2 + l3) * sp.cos(th), -l1 * sp.cos(th) - (l2 + l3) * sp.sin(th),
               a * l1 + (l2 - l3) * D, r * l2, r * l3]
    matches = [_zero(rhs[i] - printed[i]) for i in range(5)]
    assert matches == [True, True, False, True, True]
    assert _zero(rhs[2] - (a * l1 - (l2 - l3) * D))
    assert _zero((-axle.A.T * axle.lam)[2] + (l2 - l3) * D)


def test_projection_removes_the_multipliers(deriv):
    """Sᵀ (M q̈ + c − E τ − Aᵀ λ) on the constraint manifold (q̇ = S η, q̈ = S η̇ + Ṡ η) is
    M̄ η̇ + V̄ η − Ē τ, free of λ (eqs 3.46-3.50)."""
    th, thd = deriv.q[2], deriv.qd[2]
    S = deriv.S
    on_manifold = dict(zip(deriv.qd, S * deriv.eta))
    S_dot = (S.diff(th) * thd).subs(on_manifold)  # S depends on θ only
    accel = dict(zip(deriv.qdd, S * deriv.eta_dot + S_dot * deriv.eta))
    projected = S.T * deriv.lagrange.subs(accel).subs(on_manifold)
    assert not any(_canon(e).free_symbols & set(deriv.lam) for e in projected)
    assert _zero(projected - (deriv.M_bar * deriv.eta_dot + deriv.coriolis
                              - deriv.E_bar * deriv.tau))


def test_thesis_mixes_coordinates_s318_with_m339_is_not_eq_3_51(axle):
    """Projecting 3.39's M (axle-centre coordinates) with 3.18's S (centre-of-mass coordinates)
    does not give 3.51; the consistent pair (M with 3.14's S) does."""
    com = derivation.derive("com")
    mixed = com.S.T * axle.M * com.S
    rob = _symbolic_robot(axle.p)
    assert not _zero(mixed - sp.Matrix(rob.mass_matrix))
    assert _zero(axle.M_bar - sp.Matrix(rob.mass_matrix))


# --- M̄, V̄ and the body form vs the code -------------------------------------------------------

def test_mass_matrix_equals_coded_formula_symbolically(deriv):
    rob = _symbolic_robot(deriv.p)
    assert _zero(deriv.M_bar - sp.Matrix(rob.mass_matrix))
    assert _zero(deriv.E_bar - sp.eye(2))


def test_coriolis_equals_coded_term_symbolically(deriv, monkeypatch):
    """V̄η (derived) equals ``coriolis_torque`` evaluated on symbols; V̄ has the skew form
    [[0, c θ̇], [−c θ̇, 0]] with c = ``coriolis_coefficient``."""
    monkeypatch.setattr(dynamics, "body_velocity", dynamics.body_velocity.py_func)
    P = _symbolic_P(deriv.p)
    phrd, phld = deriv.eta
    coded = sp.Matrix(coriolis_torque.py_func(P, phrd, phld))
    assert _zero(deriv.coriolis - coded)
    c, thd = _symbolic_robot(deriv.p).coriolis_coefficient, deriv.theta_dot
    assert _zero(deriv.V_bar - sp.Matrix([[0, c * thd], [-c * thd, 0]]))


def test_wheel_acceleration_equals_derived_reduced_dynamics_symbolically(axle, monkeypatch):
    """``wheel_acceleration`` (with its precomputed M̄⁻¹) on symbols solves M̄ η̇ = Ē τ − V̄η."""
    for name in ("coriolis_torque", "mass_times"):
        monkeypatch.setattr(dynamics, name, getattr(dynamics, name).py_func)
    P = _symbolic_P(axle.p)
    coded = sp.Matrix(dynamics.wheel_acceleration.py_func(P, *axle.eta, *axle.tau))
    assert _zero(axle.M_bar * coded - (axle.E_bar * axle.tau - axle.coriolis))


def test_mass_matrix_and_coriolis_numerically_at_table_5_1(axle):
    subs = _numeric(axle.p, TABLE_5_1)
    M_bar = np.array(axle.M_bar.subs(subs).evalf(), dtype=float)
    np.testing.assert_allclose(TABLE_5_1.mass_matrix, M_bar, rtol=1e-14, atol=0)
    f = sp.lambdify(list(axle.eta), axle.coriolis.subs(subs), "numpy")
    P = TABLE_5_1.as_array()
    rng = np.random.default_rng(1)
    for wr, wl in rng.uniform(-300, 300, size=(50, 2)):
        expected = np.asarray(f(wr, wl), dtype=float).ravel()
        got = np.array(coriolis_torque(P, wr, wl))
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())
        assert abs(expected).max() > 0


def test_body_form_derived_and_coded_agree_and_the_printed_minus_does_not(axle):
    """Jᵀ M̄ J = diag(m_v, I_ω); the derived body form equals ``body_acceleration`` symbolically.
    The thesis's eq 3.53 with "− m_c a ω v" does not; "+ m_c a ω v" does."""
    p, v, w = axle.p, axle.v, axle.omega
    rob = _symbolic_robot(p)
    assert _zero(axle.body_mass - sp.diag(rob.translational_inertia, rob.rotational_inertia))
    tau_r, tau_l = axle.tau
    derived = axle.body_mass.inv() * (axle.body_input * axle.tau - axle.body_velocity_terms)
    coded = sp.Matrix(body_acceleration.py_func(_symbolic_P(p), v, w, tau_r, tau_l))
    assert _zero(derived - coded)
    mca = p["m_c"] * p["a"]
    rhs_w = p["D"] * (tau_r - tau_l) / p["r"]
    for sign, should_match in ((+1, True), (-1, False)):
        eq_353 = (rob.rotational_inertia * sp.Symbol("omega_dot") + sign * mca * w * v - rhs_w)
        omega_dot = sp.solve(eq_353, sp.Symbol("omega_dot"))[0]
        assert _zero(omega_dot - derived[1]) is should_match
    # eq 3.52 as printed is right
    assert _zero(rob.translational_inertia * derived[0] - mca * w**2
                 - (tau_r + tau_l) / p["r"])


def test_energy_argument_fixes_the_coriolis_sign(axle):
    """At zero torque dT/dt = −(v, ω)·(velocity terms): zero for the derived terms
    (−m_c a ω², + m_c a ω v), 2 m_c a ω² v ≠ 0 for the thesis's (−m_c a ω², − m_c a ω v).
    Equivalently ηᵀ V̄ η = 0 (V̄ skew)."""
    v, w, p = axle.v, axle.omega, axle.p
    mca = p["m_c"] * p["a"]
    speeds = sp.Matrix([v, w])
    assert _zero((speeds.T * axle.body_velocity_terms)[0])
    thesis_terms = sp.Matrix([-mca * w**2, -mca * w * v])
    assert _zero((speeds.T * thesis_terms)[0] + 2 * mca * w**2 * v)
    assert _zero((axle.eta.T * axle.coriolis)[0])


def test_kinetic_energy_matches_derived_T_on_the_constraint_manifold(axle):
    subs = _numeric(axle.p, TABLE_5_1)
    on_manifold = dict(zip(axle.qd, axle.S * axle.eta))
    T_eta = sp.lambdify([axle.q[2]] + list(axle.eta), axle.T.subs(on_manifold).subs(subs))
    P = TABLE_5_1.as_array()
    rng = np.random.default_rng(2)
    for th, wr, wl in rng.uniform(-50, 50, size=(30, 3)):
        expected = float(T_eta(th, wr, wl))
        assert kinetic_energy(P, wr, wl) == pytest.approx(expected, rel=1e-13)


def test_augmented_system_with_multipliers_gives_the_coded_accelerations():
    """Solving the full DAE [[M, −Aᵀ], [A, 0]] (no projection) at random states: the wheel rows
    of q̈ equal ``wheel_acceleration``; ẍ, ẏ, θ̈ equal d/dt of the kinematics. Both frames."""
    rng = np.random.default_rng(3)
    robot = RobotParams(a=0.13, m_c=5.0, I_c=2.0)
    P = robot.as_array()
    params = {n: getattr(robot, n) for n in derivation.PARAM_NAMES}
    for frame in ("axle", "com"):
        d = derivation.derive(frame)
        solve = derivation.augmented_accelerations(d)
        S = sp.lambdify([d.q[2]] + list(d.p[n] for n in derivation.PARAM_NAMES), d.S)
        for _ in range(20):
            th = rng.uniform(-np.pi, np.pi)
            eta = rng.uniform(-100, 100, 2)
            tau = rng.uniform(-5, 5, 2)
            Sn = np.asarray(S(th, *params.values()), dtype=float)
            q = np.array([rng.normal(), rng.normal(), th, 0.0, 0.0])
            qdd, lam = solve(params, q, Sn @ eta, tau)
            acc = np.array(wheel_acceleration(P, eta[0], eta[1], tau[0], tau[1]))
            np.testing.assert_allclose(qdd[3:], acc, rtol=1e-11, atol=1e-11 * abs(acc).max())
            # θ̈ = r(φ̈_r − φ̈_l)/(2D): the constraint holds at acceleration level too
            assert qdd[2] == pytest.approx(robot.r * (acc[0] - acc[1]) / (2 * robot.D),
                                           rel=1e-10, abs=1e-10)
            assert np.all(np.isfinite(lam))


# --- numeric model -------------------------------------------------------------------------------

def test_body_form_and_wheel_form_agree_over_random_states():
    """1200 random robots, states and torques: wheel accelerations mapped to (v̇, ω̇) by the
    kinematics equal the body form to 1e-12 relative to the size of the terms."""
    rng = np.random.default_rng(4)
    worst = 0.0
    for i in range(1200):
        robot = TABLE_5_1 if i < 400 else RobotParams(
            m_c=rng.uniform(1, 20), m_w=rng.uniform(0.1, 2), a=rng.uniform(-0.3, 0.3),
            D=rng.uniform(0.1, 0.5), r=rng.uniform(0.02, 0.2), I_c=rng.uniform(0.1, 5),
            I_m=rng.uniform(0.01, 1), I_w=rng.uniform(0.001, 0.1))
        P = robot.as_array()
        wr, wl = rng.uniform(-400, 400, 2)
        tr, tl = rng.uniform(-100, 100, 2)
        ar, al = wheel_acceleration(P, wr, wl, tr, tl)
        v, w = body_velocity(robot.r, robot.D, wr, wl)
        vdot, wdot = body_velocity(robot.r, robot.D, ar, al)  # same linear map as for speeds
        vdot_b, wdot_b = body_acceleration(P, v, w, tr, tl)
        mca = robot.m_c * robot.a
        scale_v = (abs(tr) + abs(tl)) / robot.r / robot.translational_inertia + \
            abs(mca * w * w) / robot.translational_inertia
        scale_w = (robot.D * (abs(tr) + abs(tl)) / robot.r + abs(mca * w * v)) / \
            robot.rotational_inertia
        err = max(abs(vdot - vdot_b) / scale_v, abs(wdot - wdot_b) / scale_w)
        worst = max(worst, err)
    assert worst <= 1e-12, worst


def test_state_derivative_is_the_kinematics_plus_wheel_form():
    P = TABLE_5_1.as_array()
    X = np.array([0.3, -0.2, 0.7, 1.0, 2.0, 40.0, -15.0])
    out = np.empty(7)
    state_derivative(P, X, 1.5, -0.5, 0.25, -0.75, out)
    v, w = body_velocity(TABLE_5_1.r, TABLE_5_1.D, X[5], X[6])
    ar, al = wheel_acceleration(P, X[5], X[6], 1.5, -0.5)
    expected = [v * math.cos(X[2]), v * math.sin(X[2]), w, X[5], X[6], ar + 0.25, al - 0.75]
    np.testing.assert_array_equal(out, expected)


def test_kinematics_round_trip_and_com_velocity():
    rng = np.random.default_rng(5)
    r, D, a = TABLE_5_1.r, TABLE_5_1.D, TABLE_5_1.a
    for wr, wl, th in rng.uniform(-100, 100, size=(100, 3)):
        v, w = body_velocity(r, D, wr, wl)
        back = wheel_speeds(r, D, v, w)
        np.testing.assert_allclose(back, (wr, wl), rtol=1e-13, atol=1e-12)
        # the CoM velocity is d/dt of P + a e_f
        vx, vy = com_velocity(a, th, v, w)
        assert vx == pytest.approx(v * math.cos(th) - a * w * math.sin(th), rel=1e-14, abs=1e-14)
        assert vy == pytest.approx(v * math.sin(th) + a * w * math.cos(th), rel=1e-14, abs=1e-14)


def test_sincos_shift_matches_exact_angle_addition():
    """cos/sin(a + d) by angle addition from the rounded cos a, sin a, against the exact value
    of cos/sin(a + d) for the float inputs (mpmath, 40 digits) and against math.cos/sin of the
    rounded sum: |error| ≤ 1e-15, including steps on both sides of the |d| = 0.01 switch
    between the Taylor series and the library functions."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    rng = np.random.default_rng(6)
    a = rng.uniform(-4 * np.pi, 4 * np.pi, 4000)
    d = np.concatenate([
        rng.uniform(-1e-8, 1e-8, 500), rng.uniform(-0.01, 0.01, 1500),
        0.01 + rng.uniform(-1e-6, 1e-6, 500), -0.01 + rng.uniform(-1e-6, 1e-6, 500),
        rng.uniform(-1.0, 1.0, 1000)])
    d[:4] = (0.0, 0.01, -0.01, math.nextafter(0.01, 1))
    worst_exact = worst_lib = 0.0
    for ai, di in zip(a, d):
        c, s = sincos_shift(math.cos(ai), math.sin(ai), di)
        exact = mpmath.mpf(float(ai)) + mpmath.mpf(float(di))
        worst_exact = max(worst_exact, abs(c - float(mpmath.cos(exact))),
                          abs(s - float(mpmath.sin(exact))))
        worst_lib = max(worst_lib, abs(c - math.cos(ai + di)), abs(s - math.sin(ai + di)))
    assert worst_exact <= 5e-16, worst_exact  # measured 2.2e-16 (1 ulp): rounding of cos a, sin a
    assert worst_lib <= 1e-15, worst_lib  # the rounded sum a + d itself costs up to ~1e-15


@pytest.mark.parametrize("k", [-7, -3, -1, 0, 1, 2, 5, 1000])
def test_wrap_angle_multiples_and_boundaries(k):
    two_pi = 2 * math.pi
    assert wrap_angle(k * two_pi) == pytest.approx(0.0, abs=1e-12 * max(1, abs(k)))
    for boundary in ((2 * k + 1) * math.pi, (2 * k - 1) * math.pi):
        for x in (boundary, math.nextafter(boundary, math.inf),
                  math.nextafter(boundary, -math.inf)):
            w = wrap_angle(x)
            assert -math.pi < w <= math.pi, (x, w)
            assert abs(abs(w) - math.pi) <= 1e-12 * max(1, abs(k))


def test_wrap_angle_range_and_equivalence():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(0.0) == 0.0
    rng = np.random.default_rng(7)
    xs = np.concatenate([rng.uniform(-10, 10, 2000), rng.uniform(-1e6, 1e6, 2000),
                         (2 * rng.integers(-10**5, 10**5, 2000) + 1) * math.pi])
    for x in xs:
        w = wrap_angle(x)
        assert -math.pi < w <= math.pi, (x, w)
        tol = 1e-15 * max(1.0, abs(x)) * 8
        assert abs(math.cos(w) - math.cos(x)) <= tol and abs(math.sin(w) - math.sin(x)) <= tol
        if abs(x) <= math.pi and x != -math.pi:
            assert w == x  # already in range: untouched
