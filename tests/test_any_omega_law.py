"""The GFTSM kinematic law for any ω_d (``gftsm-any``): converges on clockwise circles, straight
lines and figure-eights from several starts, where the thesis law fails; in the kinematic loop
its Lyapunov identity holds, the heading surface is reached and the position error decays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.config.registry import controller_config, outer_law
from ddmr.config.schema import (CircleReference, FigureEightReference, InitialState,
                                LineReference, Scenario, SimSettings)
from ddmr.kernel import mvec
from ddmr.kernel.model.kinematics import posture_error
from ddmr.kernel.references import REFERENCE_KINDS, reference_state
from ddmr.kernel.surfaces import gft_libm as gft
from ddmr.sim.inputs import build_inputs
from ddmr.sim.simulate import simulate

CASES = {
    "cw-circle": (CircleReference(omega=-1.0), [(0, 0, 0), (1, 1, 0), (2, 1, math.pi / 6)]),
    "line": (LineReference(), [(0, 0.5, 0), (0, -0.5, 0.5), (-0.5, 0.3, -0.4)]),
    "figure-eight": (FigureEightReference(), [(0, 0, 0), (-0.5, -0.5, 0), (0.5, -0.3, 1.0)]),
}
RUNS = [(ref_name, pose) for ref_name, (_, poses) in CASES.items() for pose in poses]


def _run(name, ref_name, pose, t_final=10.0):
    ref = CASES[ref_name][0]
    s = Scenario(controller=controller_config(name), reference=ref,
                 initial=InitialState(x=pose[0], y=pose[1], theta=pose[2]),
                 sim=SimSettings(t_final=t_final))
    return simulate(s)


def _pos_err(result):
    return np.hypot(result.signal("x_e"), result.signal("y_e"))


@pytest.mark.parametrize("ref_name,pose", RUNS)
def test_any_omega_law_converges(ref_name, pose):
    result = _run("gftsm-any", ref_name, pose)
    assert not result.diverged
    err = _pos_err(result)
    assert err[-1] < 0.01  # < 1 cm at the end (measured: below 1e-6 m)
    assert err[-1] < 1e-4 * max(1.0, err[0])
    assert abs(result.signal("theta_e")[-1]) < 1e-3


@pytest.mark.parametrize("ref_name,pose", RUNS)
def test_any_omega_law_with_a_baseline_inner_loop(ref_name, pose):
    result = _run("gftsm-any+computed-torque", ref_name, pose)
    assert _pos_err(result)[-1] < 0.01


@pytest.mark.parametrize("pose", CASES["cw-circle"][1])
def test_thesis_law_fails_on_the_clockwise_circle(pose):
    result = _run("thesis", "cw-circle", pose)
    # the lateral error grows at rate |ω_d|: metres (or divergence) after 10 s
    assert result.diverged or _pos_err(result)[-1] > 1.0


@pytest.mark.parametrize("pose", CASES["line"][1])
def test_thesis_law_does_not_converge_on_a_line(pose):
    result = _run("thesis", "line", pose)
    assert not result.diverged
    err = _pos_err(result)
    assert err[-1] > 0.1  # ω_d = 0: nothing drives y_e to zero
    assert abs(result.signal("y_e")[-1]) > 0.1


@pytest.mark.parametrize("omega_d_sign", [-1.0, 1.0])
def test_thesis_law_fails_on_the_figure_eight(omega_d_sign):
    ref = FigureEightReference(omega=0.5 * omega_d_sign)
    s = Scenario(controller=controller_config("thesis"), reference=ref)
    result = simulate(s)
    assert result.diverged or _pos_err(result)[-1] > 0.1


@pytest.mark.parametrize("ref", [CircleReference(omega=-1.0), LineReference(heading=1.0),
                                 FigureEightReference(omega=-0.5)])
def test_kinematic_closed_loop_obeys_the_design(ref):
    """Unicycle driven exactly by (v_c, ω_c) (RK4, 1 ms): V = (x_e² + y_e²)/2 obeys
    V̇ = −x_e G_trans(x_e) + v_d y_e sin θ_e (the ω terms cancel), the heading surface
    σ_θ = θ_e + arctan(k₀ y_e) reaches ~0 and stays, and then V decays to ~0."""
    inputs = build_inputs(Scenario(controller=controller_config("gftsm-any"), reference=ref))
    op, kind, rp = tuple(inputs.outer_gains), REFERENCE_KINDS[ref.type], inputs.refp
    law = outer_law("gftsm-any")
    k0 = op[12]

    def outer_command(x_e, y_e, th_e, v_d, w_d):
        x = (x_e, y_e, th_e, math.cos(th_e), math.sin(th_e), v_d, w_d, 0.0, 0.0)
        v_c, w_c, (s_x, s_th), _ = law.step(mvec.PACKED, op, (), x, (), (0.0, 1e-3))
        return v_c, w_c, s_x, s_th

    def errors(t, q):
        x_d, y_d, th_d, v_d, w_d, *_ = reference_state(kind, rp, t)
        return posture_error(q[0], q[1], q[2], math.cos(q[2]), math.sin(q[2]), x_d, y_d, th_d,
                             math.cos(th_d), math.sin(th_d))[:3], v_d, w_d

    def rate(t, q):
        (x_e, y_e, th_e), v_d, w_d = errors(t, q)
        v_c, w_c, _, _ = outer_command(x_e, y_e, th_e, v_d, w_d)
        return np.array([v_c * math.cos(q[2]), v_c * math.sin(q[2]), w_c])

    q = np.array([-0.4, 0.6, 0.8])
    h = 1e-3
    t = 0.0
    rows = []
    for _ in range(15000):
        (x_e, y_e, th_e), v_d, w_d = errors(t, q)
        s_x, s_th = outer_command(x_e, y_e, th_e, v_d, w_d)[2:]
        assert s_x == x_e and s_th == pytest.approx(th_e + math.atan(k0 * y_e), abs=1e-15)
        rows.append((x_e, y_e, th_e, v_d, s_th))
        k1 = rate(t, q)
        k2 = rate(t + h / 2, q + h / 2 * k1)
        k3 = rate(t + h / 2, q + h / 2 * k2)
        k4 = rate(t + h, q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    x, y, th, vd, sig = np.array(rows).T
    V = 0.5 * (x**2 + y**2)
    V_dot = np.array([-xi * gft(xi, op[6:12]) for xi in x]) + vd * y * np.sin(th)
    np.testing.assert_allclose(np.gradient(V, h)[5:-5], V_dot[5:-5], rtol=1e-3, atol=1e-3)
    on = np.flatnonzero(np.abs(sig) < 1e-6)
    assert on.size and on[0] < 5000  # σ_θ reaches the surface within 5 s ...
    assert np.all(np.abs(sig[on[0]:]) < 1e-5)  # ... and stays there
    assert V[-1] < 1e-12 * max(1.0, V[0]) and abs(th[-1]) < 1e-6
    assert np.all(np.diff(V[on[0]:])[V[on[0]:-1] > 1e-14] <= 1e-15)  # V decreases on it


def test_finite_time_flavour_of_the_surfaces():
    """G_trans has the thesis's GFT shape: odd, x G(x) > 0, slope ≥ 2α σ(−η₁ ε) near zero."""
    sp = (10.0, 1.0, 1.2, 1.4, 1.0, 0.6)
    for x in (1e-8, 1e-3, 0.3, 2.0):
        assert gft(x, sp) > 0 and gft(-x, sp) == -gft(x, sp)
        assert gft(x, sp) / x >= 2 * 10.0 / (1 + math.exp(1.2))
