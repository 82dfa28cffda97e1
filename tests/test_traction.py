"""The traction plant (docs/traction.md): convergence to rolling, wheel spin, the friction bound,
dissipation, the table's validation, and the stiffness/step trade-off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.config.params import RobotParams
from ddmr.config.traction import STANDARD_GRAVITY, Traction, parse_traction, traction_vector
from ddmr.errors import ScenarioError
from ddmr.kernel.traction import contact_force, ground_forces, traction_constants, traction_run
from ddmr.sim.traction import held_torques, ideal_states, traction_energy, traction_states

ROBOT = RobotParams()
T = 1e-3
M = ROBOT.m_c + 2.0 * ROBOT.m_w


def _gap(k: float, substeps: int, n: int = 5000) -> float:
    tau = held_torques(0.6, 0.4, n)
    X = ideal_states(ROBOT, tau, T)
    Z = traction_states(ROBOT, Traction(stiffness_long=k, stiffness_lat=k), tau, T, substeps)
    return float(np.hypot(*(Z[-1, :2] - X[-1, :2])))


def test_converges_to_rolling_at_first_order_in_the_stiffness():
    gaps = [_gap(k, s) for k, s in ((50.0, 1), (200.0, 1), (800.0, 4), (3200.0, 16))]
    orders = [math.log(a / b) / math.log(4.0) for a, b in zip(gaps, gaps[1:])]
    print(f"\nopen loop, end gap to rolling [m]: {gaps}, orders {orders}")  # docs/traction.md
    assert gaps[0] == pytest.approx(0.02903, rel=1e-3)  # 5 s turning, 0.6/0.4 N m
    assert all(abs(p - 1.0) < 0.01 for p in orders), orders
    assert gaps[-1] < 5e-4


def test_stiffness_step_trade_off():
    """k h ≤ 0.2 s²/m: 800 s/m needs 4 substeps of a 1 ms period, 3200 s/m needs 16."""
    tau = held_torques(0.6, 0.4, 5000)

    def end(k, s):
        return traction_states(ROBOT, Traction(stiffness_long=k, stiffness_lat=k), tau, T, s)[-1]

    for k, ok, short in ((800.0, 4, 2), (3200.0, 16, 8)):
        ref = end(k, 64)
        assert np.hypot(*(end(k, ok)[:2] - ref[:2])) < 1e-8
        assert np.hypot(*(end(k, short)[:2] - ref[:2])) > 1e-4


def test_a_torque_beyond_traction_spins_the_wheels():
    traction = Traction(mu=0.3)
    Z = traction_states(ROBOT, traction, held_torques(2.0, 2.0, 2000), T)
    u, rim = Z[-1, 7], ROBOT.r * Z[-1, 5]
    share = 1.0 - traction.caster_x ** -1 * ROBOT.m_c * ROBOT.a / M  # static wheel share
    assert rim > u + 3.0  # r φ̇ ≫ v: the wheels spin (8.5 m/s against 4.67 m/s)
    assert 0.3 * STANDARD_GRAVITY * share * 2.0 < u < 0.3 * STANDARD_GRAVITY * 2.0
    # closed form: both wheels at μ N forward; the pitch balance with a_x = μ (N_r + N_l)/m gives
    # N_r + N_l = m g (x_k − c_g)/(x_k − μ h): the body gains μ g × 0.794 per second
    c_g, mu, h, x_k = ROBOT.m_c * ROBOT.a / M, 0.3, traction.com_height, traction.caster_x
    assert u == pytest.approx(2.0 * mu * STANDARD_GRAVITY * (x_k - c_g) / (x_k - mu * h),
                              rel=1e-3)


def test_acceleration_stays_within_the_friction_circle():
    traction = Traction(mu=0.3)
    TP = traction_constants(ROBOT.as_array(), traction_vector(traction))
    P = ROBOT.as_array()
    tau = np.array([[3.0, -1.0]] * 1500 + [[-2.0, 2.5]] * 1500)
    Z = traction_states(ROBOT, traction, tau, T, substeps=2)
    c_g = ROBOT.m_c * ROBOT.a / M
    th, u, w, om = Z[:, 2], Z[:, 7], Z[:, 8], Z[:, 9]
    vx = u * np.cos(th) - (w + c_g * om) * np.sin(th)  # centre-of-mass velocity, world frame
    vy = u * np.sin(th) + (w + c_g * om) * np.cos(th)
    accel = np.hypot(np.diff(vx), np.diff(vy)) / T
    bound = 0.3 * STANDARD_GRAVITY
    assert accel.max() <= bound * (1.0 + 1e-3)
    assert accel.max() > 0.5 * bound  # it does press on the bound
    for z in Z[::50]:
        f_xr, f_yr, f_xl, f_yl, n_r, n_l, n_k = ground_forces(P, TP, z[7], z[8], z[9], z[5], z[6])
        assert n_r + n_l + n_k == pytest.approx(M * STANDARD_GRAVITY)
        assert math.hypot(f_xr, f_yr) <= 0.3 * n_r * (1.0 + 1e-12)
        assert math.hypot(f_xl, f_yl) <= 0.3 * n_l * (1.0 + 1e-12)
        # the ground pushes the centre of mass: |F| ≤ μ (N_r + N_l), the caster carries the rest
        assert math.hypot(f_xr + f_xl, f_yr + f_yl) / M <= bound * (n_r + n_l) / (M * 9.80665)


def test_contact_forces_only_dissipate():
    rng = np.random.default_rng(1)
    for _ in range(200):
        s_x, s_y = rng.normal(size=2) * 2.0
        k_x, k_y = rng.uniform(1.0, 500.0, size=2)
        f_x, f_y = contact_force(30.0, 0.5, k_x, k_y, s_x, s_y)
        assert f_x * s_x + f_y * s_y <= 0.0
        assert math.hypot(f_x, f_y) <= 15.0 * (1.0 + 1e-12)
    # unpowered from a slipping start (wheels spinning, body sliding sideways): energy decays
    Z0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 30.0, -10.0, 0.5, 0.8, 0.3])
    Z = traction_run(ROBOT.as_array(), traction_constants(ROBOT.as_array(),
                                                          traction_vector(Traction(mu=0.5))), Z0,
                     held_torques(0.0, 0.0, 3000), T, 1)
    E = traction_energy(ROBOT, Z)
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    assert E[-1] < 0.9 * E[0]


@pytest.mark.parametrize("field, value", [("mu", 0.0), ("mu", -1.0), ("stiffness_long", 0.0),
                                          ("stiffness_lat", -5.0), ("com_height", -0.1)])
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ScenarioError, match=rf"traction\.{field}"):
        parse_traction({field: value})


def test_caster_must_carry_load():
    with pytest.raises(ScenarioError, match=r"traction\.caster_x"):
        parse_traction({"caster_x": 0.05})  # behind the centre of mass (0.0857 m)
    assert parse_traction({}, ROBOT) == Traction()
