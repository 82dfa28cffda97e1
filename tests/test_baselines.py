"""Baseline controllers: naming, configuration, unit values of each law, tracking of the thesis
circle by every OUTER+INNER pairing, and one checker over all of them (finite, deterministic,
torque limit respected)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from ddmr.control.inner import INNER_LAWS, inner_command
from ddmr.control.inner_baselines import (ntsmc_acceleration, pid_torque, smc_acceleration,
                                          super_twisting_acceleration, tsmc_acceleration)
from ddmr.control.outer import OUTER_LAWS, outer_command
from ddmr.config.registry import (ALIASES, INNER_NAMES, OUTER_NAMES, available_controllers,
                                   controller_config, split_name)
from ddmr.config.params import RobotParams
from ddmr.config.schema import (CascadeController, Disturbance, ExternalTorque, GftsmcQrInner,
                                   InitialState, KanayamaOuter, MatchedUncertainty,
                                   Scenario, SimSettings, SmcInner, ThesisOuter, TsmcInner,
                                   NtsmcInner)
from ddmr.sim.setup import build_inputs
from ddmr.sim.simulate import simulate

PAIRINGS = [n for n in available_controllers() if n not in ALIASES]


def _final_position_error(result) -> float:
    return float(np.hypot(result.signal("x_e")[-1], result.signal("y_e")[-1]))


# --- naming -----------------------------------------------------------------------------------

def test_registry_names():
    assert len(PAIRINGS) == len(OUTER_NAMES) * len(INNER_NAMES)
    assert available_controllers(pairings=False) == list(ALIASES)
    assert split_name("thesis") == ("thesis-gftsm", "gftsmc-qr")
    assert split_name("fierro-lewis") == ("kanayama", "backstepping")
    assert controller_config("thesis") == CascadeController()
    assert controller_config("kanayama+smc-sign").inner.boundary_layer == 0.0
    assert controller_config("thesis-literal").inner.variant == "thesis-literal"
    c = controller_config("kanayama+pid", torque_limit=40.0, guard_floor=1e-3)
    assert (c.torque_limit, c.guard_floor, c.inner.law, c.outer.law) == (40.0, 1e-3, "pid",
                                                                          "kanayama")
    for bad in ("kanayama", "kanayama+", "foo+pid", "kanayama+foo", ""):
        with pytest.raises(ValueError, match="unknown controller"):
            controller_config(bad)


def test_every_law_has_a_kernel_id():
    assert set(OUTER_LAWS) == {c().law for c in OUTER_NAMES.values()}
    assert set(INNER_LAWS) == {c().law for c in INNER_NAMES.values()}
    assert OUTER_LAWS["thesis-gftsm"] == 0 and INNER_LAWS["gftsmc-qr"] == 0


def test_configuration_by_dict_with_typed_gains():
    s = Scenario(controller={"type": "cascade", "outer": {"law": "kanayama", "k_x": 3.0},
                             "inner": {"law": "smc", "lam": 7.0}})
    assert s.controller.outer == KanayamaOuter(k_x=3.0)
    assert s.controller.inner == SmcInner(lam=7.0)
    # no law key: the thesis laws, as before
    s = Scenario(controller={"type": "cascade", "outer": {"rotational": {"alpha": 4.0}},
                             "inner": {"k1": 3.0}})
    assert isinstance(s.controller.outer, ThesisOuter) and s.controller.outer.rotational.alpha == 4
    assert isinstance(s.controller.inner, GftsmcQrInner) and s.controller.inner.k1 == 3.0
    for bad in ({"outer": {"law": "kanayama", "k_q": 1.0}}, {"inner": {"law": "pid", "lam": 1.0}},
                {"inner": {"law": "nope"}}, {"inner": {"law": "pid", "kp": -1.0}}):
        with pytest.raises(ValidationError):
            Scenario(controller={"type": "cascade", **bad})
    with pytest.raises(ValidationError, match="odd with q < p"):
        TsmcInner(q=5, p=3)
    with pytest.raises(ValidationError, match="1 < p/q < 2"):
        NtsmcInner(p=7, q=3)


def test_gain_vectors():
    s = Scenario(controller=controller_config("kanayama+pid", torque_limit=12.0))
    ki = build_inputs(s)
    np.testing.assert_array_equal(ki.op, [5.0, 6.25, 5.0])
    np.testing.assert_array_equal(ki.ip, [1.5, 9.375, 0.0, 0.002, 1e-3, 12.0])
    ki = build_inputs(Scenario(controller=controller_config("gftsm-any+ntsmc")))
    assert ki.op.shape == (13,) and ki.op[12] == 4.0
    np.testing.assert_allclose(ki.ip, [40.0, 5 / 3, 20.0, 10.5, 0.0])


# --- unit values of the laws ------------------------------------------------------------------

def test_outer_law_values():
    op = np.array([5.0, 6.25, 5.0])
    v_c, w_c, s1, s2 = outer_command(OUTER_LAWS["kanayama"], op, 0.2, -0.1, 0.3, math.cos(0.3),
                                   math.sin(0.3), 1.5, -0.5, 0, 0)
    assert v_c == pytest.approx(1.5 * math.cos(0.3) + 5.0 * 0.2)
    assert w_c == pytest.approx(-0.5 + 1.5 * (6.25 * -0.1 + 5.0 * math.sin(0.3)))
    assert (s1, s2) == (0.0, 0.0)
    op = np.array([2.5, 2.5, 0.5, 0.05, 2.5, 1.0, 0.05])
    x_e, y_e, th, v_d, w_d = 0.01, 0.2, -0.1, 1.0, 0.4
    v_c, w_c, s1, s2 = outer_command(OUTER_LAWS["smc"], op, x_e, y_e, th, math.cos(th),
                                     math.sin(th), v_d, w_d, 0, 0)
    sig = th + math.atan(2.5 * y_e)
    n = 1 + (2.5 * y_e) ** 2
    w_exp = w_d + 2.5 * (v_d * math.sin(th) - w_d * x_e) / n + 2.5 * sig + 1.0 * 1.0
    assert (s1, s2) == pytest.approx((x_e, sig))
    assert w_c == pytest.approx(w_exp)
    assert v_c == pytest.approx(w_exp * y_e + v_d * math.cos(th) + 2.5 * x_e + 0.5 * 0.2)


def test_inner_law_values():
    ip = np.array([40.0, 10.0, 10.5, 0.05])
    u, s, g = smc_acceleration(0.01, 0.3, 2.0, ip)
    assert s == pytest.approx(0.7)
    assert u == pytest.approx(2.0 + 40 * 0.3 + 10 * 0.7 + 10.5)
    u, s, g = smc_acceleration(0.0, 0.01, 0.0, ip)
    assert u == pytest.approx(40 * 0.01 + 10 * 0.01 + 10.5 * 0.2)
    ip0 = np.array([40.0, 10.0, 10.5, 0.0])  # sign variant
    assert smc_acceleration(0.0, 0.01, 0.0, ip0)[0] == pytest.approx(0.4 + 0.1 + 10.5)
    ip = np.array([40.0, 5 / 3, 20.0, 10.5, 0.0])
    u, s, _ = ntsmc_acceleration(0.02, -0.5, 1.0, ip)
    assert s == pytest.approx(0.02 - 0.5 ** (5 / 3) / 40)
    assert s > 0 and u == pytest.approx(1.0 - 40 * 0.6 * 0.5 ** (1 / 3) + 20 * s + 10.5)


@pytest.mark.parametrize("e", [0.0, 1e-300, -1e-300, 1e-5, -0.3])
def test_terminal_laws_are_finite_near_zero(e):
    ip = np.array([20.0, 0.6, 10.0, 10.5, 0.0])
    u, s, guarded = tsmc_acceleration(e, 0.4, 0.0, ip, 1e-4)
    assert math.isfinite(u) and math.isfinite(s)
    assert guarded == (abs(e) < 1e-4)
    if guarded:
        assert u == pytest.approx(20 * 0.6 * 1e-4 ** -0.4 * 0.4 + 10 * s + 10.5, rel=1e-9)
    u, s, _ = ntsmc_acceleration(e, 0.0, 0.0, np.array([40.0, 5 / 3, 20.0, 10.5, 0.0]))
    assert math.isfinite(u) and s == e


def test_guard_is_counted_for_terminal_smc():
    s = Scenario(controller=controller_config("kanayama+tsmc"), sim=SimSettings(t_final=1.0))
    count = simulate(s).signal("guard_count")
    assert count[0] == 2  # e = 0 exactly on both wheels at t = 0
    assert count[-1] >= 2


def test_pid_clamping_anti_windup():
    ip = np.array([1.5, 9.375, 0.0, 0.002, 1e-3, 5.0])  # limit 5 N m
    cs = np.zeros(32)
    cs[22] = 1.0
    tau, _ = pid_torque(100.0, 0.0, 0.0, ip, cs, 0)  # kp ė = 150 N m > limit: no integration
    assert tau == pytest.approx(150.0) and cs[16] == 0.0
    tau, _ = pid_torque(1.0, 0.0, 0.0, ip, cs, 0)  # 1.5 N m < limit: integrates
    assert cs[16] == pytest.approx(1e-3)
    cs[16] = 10.0  # τ = 1.5 ė + 93.75 saturated; ė < 0 drives it back: integrates
    pid_torque(-1.0, 0.0, 0.0, ip, cs, 0)
    assert cs[16] == pytest.approx(10.0 - 1e-3)


def test_super_twisting_integrator():
    ip = np.array([40.0, 30.0, 220.0, 1e-3])
    cs = np.zeros(32)
    u, s, _ = super_twisting_acceleration(0.01, 0.04, 1.0, ip, cs, 16)
    assert s == pytest.approx(0.44)
    assert u == pytest.approx(1.0 + 40 * 0.04 + 30 * math.sqrt(0.44))
    assert cs[16] == pytest.approx(0.22)


def test_backstepping_is_computed_torque_on_body_speeds():
    P = RobotParams().as_array()
    ip = np.array([50.0, 50.0])
    cs = np.zeros(32)
    # equal wheel-speed errors: pure v error, k_v ė on each wheel through M̄
    tau_r, tau_l, s_v, s_w, _ = inner_command(INNER_LAWS["backstepping"], ip, P, 0.0, 0.0,
                                              2.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1e-4, 0, cs)
    assert s_v == pytest.approx(0.05 * 2.0) and s_w == pytest.approx(0.0)
    assert tau_r == pytest.approx((P[10] + P[11]) * 100.0)
    assert tau_l == pytest.approx(tau_r)


# --- closed loop ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", PAIRINGS)
def test_every_pairing_tracks_the_thesis_circle(name):
    result = simulate(Scenario(controller=controller_config(name)))
    assert not result.diverged
    assert _final_position_error(result) < 0.01
    assert abs(result.signal("theta_e")[-1]) < 0.01


CHECK_SCENARIO = dict(
    initial=InitialState(x=0.5, y=0.2, theta=0.3), sim=SimSettings(t_final=6.0),
    disturbance=Disturbance(matched=MatchedUncertainty(amplitude=1.0),
                            external=ExternalTorque(variance=10.0)))


@pytest.mark.parametrize("name", list(ALIASES) + PAIRINGS)
def test_controller_checker(name):
    """Finite output, bit-identical for a seed, torque limit respected when one is set."""
    for limit in (math.inf, 30.0):
        s = Scenario(controller=controller_config(name, torque_limit=limit), seed=7,
                     **CHECK_SCENARIO)
        a = simulate(s)
        b = simulate(s)
        assert not a.diverged, a.divergence
        assert np.isfinite(a.tau).all() and np.isfinite(a.reports).all()
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(a.reports, b.reports)
        assert np.max(np.abs(a.tau)) <= limit
        c = simulate(s, seed=8)
        assert not np.array_equal(c.tau_ext, a.tau_ext)
