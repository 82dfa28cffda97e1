"""The inner GFTSMC-QR law (eqs 4.23-4.30, corrected), its computed torque and its closed loop.

Independent references: M̄ and V̄ from ``RobotParams`` with numpy matrix products, G and G′ of
eq 2.34 from numpy/sympy, the reaching law transcribed in numpy, and the kernel's own traces.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from ddmr.config.params import RobotParams
from ddmr.config.registry import controller_config
from ddmr.config.schema import CascadeController, CircleReference, InitialState, Scenario
from ddmr.config.schema import SimSettings
from ddmr.kernel import mvec
from ddmr.kernel.laws.inner.gftsmc_qr import LAW as GFTSMC_QR
from ddmr.kernel.cascade import computed_torque
from ddmr.kernel.model.dynamics import coriolis_torque, mass_times, wheel_acceleration
from ddmr.sim import simulate
from oracles import FLOOR, INNER, REACHING, ROT, TRANS, coriolis_matrix
from oracles import eq_2_34 as _eq_2_34
from oracles import guarded_derivative, mass_matrix, yaw_rate

VARIANT_CORRECTED, VARIANT_THESIS_LITERAL = 0.0, 1.0
ROBOT = RobotParams()
_G_PRIME = {}


def eq_2_34(x, *gains):
    return _eq_2_34(x, *(gains or INNER))


def g_prime(e, floor):
    if floor not in _G_PRIME:
        _G_PRIME[floor] = guarded_derivative(INNER, floor)
    return _G_PRIME[floor](e)


def reaching(s):
    from oracles import reaching as r
    return r(s)


def v_bar(theta_dot):
    return coriolis_matrix(theta_dot)


def theta_dot_of(eta):
    return yaw_rate(eta)


def gains(variant=VARIANT_CORRECTED):
    return INNER + REACHING[:7] + (REACHING[8], REACHING[7], variant)  # declaration order


def gftsmc_qr_pair(e, e_dot, acc, variant=VARIANT_CORRECTED, floor=FLOOR):
    """The law's step on both wheels: (u_r, u_l), (s_r, s_l), guard acts."""
    g = gains(variant)
    k = GFTSMC_QR.prepare(g, (0.0, 1e-3, floor, math.inf))
    x = (e[0], e[1], e_dot[0], e_dot[1], acc[0], acc[1], 0.0, 0.0, 0.0, 0.0)
    u_r, u_l, (s_r, s_l), _, acts = GFTSMC_QR.step(mvec.PACKED, g, k, x, (),
                                                    (0.0, 1e-3, floor, math.inf),
                                                    tuple(ROBOT.as_array()))
    return np.array([u_r, u_l]), np.array([s_r, s_l]), acts


def run(t_final=10.0, T=1e-3, variant="corrected", pose=(0.0, 0.0, 0.0), omega=1.0, **ctrl):
    name = "thesis-literal" if variant == "thesis-literal" else "thesis"
    sc = Scenario(initial=InitialState(x=pose[0], y=pose[1], theta=pose[2]),
                  sim=SimSettings(t_final=t_final, control_period=T),
                  controller=controller_config(name, **ctrl),
                  reference=CircleReference(omega=omega))
    return simulate(sc)


def test_declared_gains_are_table_53():
    assert gains() == tuple(GFTSMC_QR.gain(g.name).kernel_value(g.default)
                            for g in GFTSMC_QR.gains)
    assert isinstance(controller_config("thesis"), CascadeController)


# ---- the law in isolation ---------------------------------------------------------------------

def test_computed_torque_matches_numpy_matrix_products():
    """τ = M̄u + V̄(θ̇)η with u = φ̈_d + G′(e)ė + R(s), s = ė + G(e), per wheel: the law's
    building blocks against numpy matrix products (the dispatcher ``inner_command`` is checked
    on every sample of a run in ``test_kernel_torque_is_the_law_of_its_own_traces``)."""
    rng = np.random.default_rng(5)
    Pn = ROBOT.as_array()
    M = mass_matrix()
    np.testing.assert_allclose(M, ROBOT.mass_matrix, rtol=1e-15)
    for _ in range(300):
        e = rng.uniform(-3, 3, 2) * 10.0 ** rng.integers(-6, 1, 2)
        e_dot = rng.uniform(-50, 50, 2)
        acc = rng.uniform(-100, 100, 2)
        eta = rng.uniform(-200, 200, 2)
        u_law, s_law, acts = gftsmc_qr_pair(e, e_dot, acc)
        s = e_dot + eq_2_34(e)
        u = acc + g_prime(e, FLOOR) * e_dot + reaching(s)
        np.testing.assert_allclose(s_law, s, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(u_law, u, rtol=1e-12, atol=1e-10)
        assert acts == int(np.sum(np.abs(e) < FLOOR))
        tau = np.add(mass_times(Pn, *u_law), coriolis_torque(Pn, *eta))
        assert tuple(tau) == computed_torque(Pn, u_law[0], u_law[1], eta[0], eta[1])
        np.testing.assert_allclose(tau, M @ u + v_bar(theta_dot_of(eta)) @ eta,
                                   rtol=1e-10, atol=1e-9)
        # the exact plant answers this torque with exactly the commanded acceleration
        acc_plant = wheel_acceleration(Pn, eta[0], eta[1], tau[0], tau[1])
        np.testing.assert_allclose(acc_plant, u, rtol=1e-9, atol=1e-9 * np.abs(u).max())


def test_thesis_literal_variant_uses_g_instead_of_g_prime_e_dot():
    rng = np.random.default_rng(9)
    for _ in range(200):
        e, e_dot, acc = rng.uniform(-2, 2), rng.uniform(-20, 20), rng.uniform(-5, 5)
        s = e_dot + float(eq_2_34(e))
        u_lits, s_lits, g_lit = gftsmc_qr_pair((e, -e), (e_dot, -e_dot), (acc, -acc),
                                               VARIANT_THESIS_LITERAL)
        u_cors, s_cors, _ = gftsmc_qr_pair((e, -e), (e_dot, -e_dot), (acc, -acc))
        u_lit, s_lit, u_cor, s_cor = u_lits[0], s_lits[0], u_cors[0], s_cors[0]
        assert u_lits[1] == -u_lit and u_cors[1] == -u_cor  # odd in (e, ė, φ̈_d)
        assert s_lit == s_cor == pytest.approx(s, rel=1e-12, abs=1e-12)
        assert u_lit == pytest.approx(acc + float(eq_2_34(e)) + float(reaching(s)),
                                      rel=1e-12, abs=1e-10)
        assert u_cor == pytest.approx(acc + float(g_prime(e, FLOOR)) * e_dot
                                      + float(reaching(s)), rel=1e-12, abs=1e-10)
        assert not g_lit


# ---- the law inside the kernel ----------------------------------------------------------------

@pytest.fixture(scope="module")
def thesis_run():
    return run()


def test_kernel_torque_is_the_law_of_its_own_traces(thesis_run):
    """Every sample: τ_k recomputed from the reported e, φ̈_d and the measured η equals the
    applied torque, the guard count is the cumulative number of |e| < floor, and the exact
    plant's acceleration at the sample is u_k."""
    r = thesis_run
    eta = r.states[:, 5:7]
    e = np.stack([r.signal("e_r"), r.signal("e_l")], axis=1)
    e_dot = np.stack([r.signal("phi_r_d_dot"), r.signal("phi_l_d_dot")], axis=1) - eta
    acc = np.stack([r.signal("phi_r_d_ddot"), r.signal("phi_l_d_ddot")], axis=1)
    # wheel-angle error: e = φ_d − φ with φ_d = φ(0) + Σ T φ̇_d (forward Euler)
    T = r.scenario.sim.control_period
    phi_d = np.concatenate([np.zeros((1, 2)), np.cumsum(T * (e_dot + eta), axis=0)[:-1]])
    np.testing.assert_allclose(e, phi_d - r.states[:, 3:5], rtol=0, atol=1e-9)
    s = e_dot + eq_2_34(e)
    np.testing.assert_allclose(np.stack([r.signal("s_r"), r.signal("s_l")], axis=1), s,
                               rtol=1e-12, atol=1e-9)
    u = acc + g_prime(e, FLOOR) * e_dot + reaching(s)
    th_dot = ROBOT.r * (eta[:, 0] - eta[:, 1]) / (2 * ROBOT.D)
    c = ROBOT.coriolis_coefficient
    coriolis = np.stack([c * th_dot * eta[:, 1], -c * th_dot * eta[:, 0]], axis=1)
    tau = u @ ROBOT.mass_matrix.T + coriolis
    scale = np.abs(r.tau).max(axis=0)
    np.testing.assert_allclose(r.tau, tau, rtol=0, atol=1e-9 * scale.max())
    np.testing.assert_array_equal(r.tau[:, 0], r.signal("tau_r_cmd"))  # no saturation
    guards = np.cumsum(np.sum(np.abs(e) < FLOOR, axis=1))
    np.testing.assert_array_equal(r.signal("guard_count"), guards)
    Pn = ROBOT.as_array()
    for k in range(0, len(r.t), 97):
        got = wheel_acceleration(Pn, eta[k, 0], eta[k, 1], r.tau[k, 0], r.tau[k, 1])
        np.testing.assert_allclose(got, u[k], rtol=1e-9, atol=1e-9 * max(1.0, abs(u[k]).max()))


@pytest.mark.parametrize("floor", [1e-12, 1e-6, 1e-4, 1e-3])
def test_first_period_torque_closed_form(floor):
    """At t = 0 from (0, 0, 0) on the Ω = 1 circle: x_e = 2, y_e = 1, θ_e = π/2, v_d = ω_d = 1;
    the wheels are at rest, e = 0 (guarded), ė = φ̇_d, φ̈_d = 0, so τ = M̄ (G′(floor-guarded)ė +
    R(ė)). The guarded G′(0) = 2α σ(−η₁ε) + 2β σ(η₂ε) δ floor^{δ−1}."""
    r = run(t_final=0.01, guard_floor=floor)
    v_c = 1.0 + 1.0 * (2.0 + 1.0) + float(eq_2_34(1.0, *TRANS))
    w_c = 1.0 + float(eq_2_34(math.pi / 2, *ROT))
    wheel = np.array([(v_c + ROBOT.D * w_c) / ROBOT.r, (v_c - ROBOT.D * w_c) / ROBOT.r])
    alpha, beta, eta1, eta2, eps, delta = INNER
    gp0 = (2 * alpha / (1 + math.exp(eta1 * eps))
           + 2 * beta / (1 + math.exp(-eta2 * eps)) * delta * floor ** (delta - 1))
    u = gp0 * wheel + reaching(wheel)
    tau0 = ROBOT.mass_matrix @ u
    np.testing.assert_allclose(r.tau[0], tau0, rtol=1e-12)
    print(f"\nfloor {floor:g} rad: first-period torque τ(0) = ({tau0[0]:.1f}, {tau0[1]:.1f}) N m; "
          f"φ̇_d(0) = ({wheel[0]:.1f}, {wheel[1]:.1f}) rad/s")
    assert r.signal("guard_count")[0] == 2  # both wheels start at e = 0
    assert np.abs(tau0).max() > 150.0  # far above the thesis's "about 150 N m"


# ---- the closed loop obeys the reaching law ---------------------------------------------------

def _reaching_residuals(r, variant=VARIANT_CORRECTED):
    """Per reaching-phase step (|s| > 1 at both ends, k ≥ 1), the relative residual of
        (s_{k+1} − s_k)/T = −R(s_k) + [(φ̇_d,k+1 − φ̇_d,k)/T − φ̈_d,k]  (+ G′ė − G if literal).
    The bracket is the φ̈_d estimate's error (filter lag, backward difference); what is left is
    the zero-order hold: u is held over the period while G′(e)ė and V̄η drift."""
    T = r.scenario.sim.control_period
    out, raw = [], []
    for w, col in (("r", 5), ("l", 6)):
        s, e = r.signal(f"s_{w}"), r.signal(f"e_{w}")
        pd, acc = r.signal(f"phi_{w}_d_dot"), r.signal(f"phi_{w}_d_ddot")
        R = reaching(s)
        ds = np.diff(s) / T
        pred = -R[:-1] + (np.diff(pd) / T - acc[:-1])
        if variant == VARIANT_THESIS_LITERAL:
            e_dot = pd - r.states[:, col]
            pred = pred + (g_prime(e, FLOOR) * e_dot - eq_2_34(e))[:-1]
        mask = (np.abs(s[:-1]) > 1.0) & (np.abs(s[1:]) > 1.0)
        mask[0] = False
        out.append(np.abs(ds - pred)[mask] / np.abs(R[:-1][mask]))
        raw.append(np.abs(ds + R[:-1])[mask] / np.abs(R[:-1][mask]))
    return np.concatenate(out), np.concatenate(raw)


def test_closed_loop_obeys_reaching_law():
    """Exact model, no disturbance. Tolerances (measured: median 2.4 %, max 8.3 % at T = 1 ms;
    max 2.2 % at T = 0.1 ms): the zero-order hold makes the residual O(T), so it must shrink
    ~linearly with T. Without the φ̈_d correction, the 2 ms filter's lag alone gives a ~20 %
    median mismatch at T = 1 ms; with no filter and T = 0.1 ms the raw law holds to ~1 %."""
    res, raw = _reaching_residuals(run(t_final=1.0))
    assert res.size > 800
    assert np.median(res) < 0.04 and res.max() < 0.12
    assert np.median(raw) > 0.1  # the filtered φ̈_d really is what separates them
    res_fine, raw_fine = _reaching_residuals(run(t_final=1.0, T=1e-4, derivative_filter=0.0))
    assert np.median(res_fine) < 0.006 and res_fine.max() < 0.04
    assert np.median(raw_fine) < 0.02
    print(f"\nreaching-law residual |Δs/T + R − Δφ̈_d|/|R|: T=1 ms median {np.median(res):.4f} "
          f"max {res.max():.4f}; T=0.1 ms (no filter) median {np.median(res_fine):.4f} max "
          f"{res_fine.max():.4f}; raw median at 1 ms {np.median(raw):.3f}")


def test_thesis_literal_variant_is_measurably_different(thesis_run):
    """Eq 4.29 as printed (G(e) where G′(e)ė belongs) does not impose the reaching law: its
    residual against −R is large, and it instead follows ṡ = −R + G′ė − G. It still tracks
    (the robust term absorbs G′ė − G near the surface), so the final errors are close."""
    lit = run(variant="thesis-literal")
    cor = thesis_run
    res_lit_vs_r, _ = _reaching_residuals(lit)
    res_lit_own, _ = _reaching_residuals(lit, VARIANT_THESIS_LITERAL)
    assert np.median(res_lit_vs_r) > 0.2
    assert np.median(res_lit_own) < 0.03

    def final(r):
        return math.hypot(r.signal("x_e")[-1], r.signal("y_e")[-1]), abs(r.signal("theta_e")[-1])

    def reach_time(r):
        return r.t[np.argmax(np.abs(r.signal("s_r")) < 1.0)]

    (p_c, h_c), (p_l, h_l) = final(cor), final(lit)
    print(f"\ncorrected: final position error {p_c:.3e} m, heading {h_c:.3e} rad, reach "
          f"{reach_time(cor):.3f} s, τ(0) {np.abs(cor.tau[0]).max():.1f} N m, guards "
          f"{cor.signal('guard_count')[-1]:.0f}\nliteral:   final position error {p_l:.3e} m, "
          f"heading {h_l:.3e} rad, reach {reach_time(lit):.3f} s, τ(0) "
          f"{np.abs(lit.tau[0]).max():.1f} N m, guards {lit.signal('guard_count')[-1]:.0f}")
    assert p_c < 1e-4 and p_l < 1e-4
    assert p_l != p_c and h_l != h_c
    assert abs(reach_time(lit) - reach_time(cor)) > 0.1
    assert np.abs(lit.tau - cor.tau).max() > 100.0
    assert lit.signal("guard_count")[-1] == 0
