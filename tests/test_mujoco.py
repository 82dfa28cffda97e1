"""MuJoCo (the ``crosscheck`` extra) against ddmr's plants: open-loop straight and turning runs
under constant torques, and a closed-loop run under ddmr's controller (docs/traction.md). The engine's contact is soft: its slip is what the
traction model, at stiffnesses matched to the contact's time constant, explains."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.config.params import RobotParams
from ddmr.config.traction import Traction
from ddmr.sim.traction import held_torques, ideal_states, traction_states

pytest.importorskip("mujoco")
from mujoco_robot import mujoco_run  # noqa: E402

ROBOT = RobotParams()
T, DURATION = 1e-3, 10.0
# the contact's time constant [s] -> the matching slip stiffnesses (k_x, k_y) [s/m]
MATCHED = {0.02: (50.0, 10.0), 0.005: (200.0, 50.0)}


def _gaps(tau_r, tau_l, solref):
    k_x, k_y = MATCHED[solref]
    traction = Traction(stiffness_long=k_x, stiffness_lat=k_y)
    tau = held_torques(tau_r, tau_l, round(DURATION / T))
    ideal = ideal_states(ROBOT, tau, T)[-1, :3]
    slip = traction_states(ROBOT, traction, tau, T, substeps=2)[-1, :3]
    engine = mujoco_run(ROBOT, traction, tau_r, tau_l, DURATION, solref=solref)

    def gap(pose):
        turn = (engine[2] - pose[2] + math.pi) % (2.0 * math.pi) - math.pi
        return float(np.hypot(*(engine[:2] - pose[:2]))), abs(turn)

    # docs/traction.md's table: pytest tests/test_mujoco.py -s -n 0
    print(f"\n{tau_r}/{tau_l} N m, solref {solref} s: engine - ideal {gap(ideal)}, "
          f"engine - slip {gap(slip)} [m, rad]")
    return ideal, gap(ideal), gap(slip)


@pytest.mark.parametrize("solref", [0.02, 0.005])
def test_straight_run(solref):
    ideal, (to_ideal, _), (to_slip, _) = _gaps(0.78, 0.78, solref)
    assert ideal[0] == pytest.approx(70.909, abs=1e-3)
    assert to_slip < 5e-3  # measured 7.7e-4 m (0.02 s), 4.3e-3 m (0.005 s)
    assert to_ideal < (0.03 if solref == 0.02 else 5e-3)  # measured 0.0266 m, 2.2e-3 m


@pytest.mark.parametrize("solref", [0.02, 0.005])
def test_turning_run_is_closer_to_the_slip_model(solref):
    _, (to_ideal, turn_ideal), (to_slip, turn_slip) = _gaps(0.6, 0.4, solref)
    assert to_slip < 0.5 * to_ideal  # measured 0.089 vs 0.203 m; 0.020 vs 0.043 m
    assert turn_slip < turn_ideal
    assert to_ideal < (0.25 if solref == 0.02 else 0.06)


def test_closed_loop_run_is_closer_to_the_slip_model():
    """ddmr's thesis cascade (its own compiled controller stage, ``LoopController``) drives
    the MuJoCo robot round the thesis circle from a start on it, at μ = 0.8; the same
    scenario runs in ddmr with and without slip. Measured (10 s): the engine stays within
    0.063 m of the slip model and 0.32 m of the no-slip one; both slipping plants end 1.5 cm
    (engine) and 2.1 cm (slip model) off the reference, which the no-slip run reaches; late
    sideways velocity −0.0104 m/s (engine), −0.0146 m/s (slip model), 0 (no slip)."""
    from mujoco_robot import mujoco_closed_loop

    import ddmr
    from ddmr.config import load_scenario

    k_x, k_y = MATCHED[0.02]
    sc = load_scenario("thesis-circle-slip", [
        "sim.substeps=1", "traction.mu=0.8", f"traction.stiffness_long={k_x}",
        f"traction.stiffness_lat={k_y}", "initial.x=2", "initial.y=1",
        f"initial.theta={math.pi / 2}"])
    engine, engine_w = mujoco_closed_loop(sc)
    slip = ddmr.simulate(sc)
    ideal = ddmr.simulate(sc.with_overrides([], traction=None))
    ref = np.stack([ideal.signal("x_d"), ideal.signal("y_d")], axis=1)

    def apart(X):
        return np.hypot(*(engine[:, :2] - X[:, :2]).T)

    assert apart(slip.states).max() < 0.5 * apart(ideal.states).max()
    final = [float(np.hypot(*(X[-1, :2] - ref[-1]))) for X in (engine, slip.states,
                                                                  ideal.states)]
    assert final[2] < 1e-3 < final[0] and 0.5 < final[1] / final[0] < 2.0
    late = slice(len(engine) // 2, None)
    w_engine, w_slip = engine_w[late].mean(), slip.signal("w")[late].mean()
    assert w_engine < -1e-3 and abs(w_slip - w_engine) < 0.5 * abs(w_engine)
    wheels = [X[late, 5].mean() for X in (engine, slip.states, ideal.states)]
    print(f"\nclosed loop: apart {apart(slip.states).max():.3g} (slip), "
          f"{apart(ideal.states).max():.3g} (ideal) m; final {final} m; late w "
          f"{w_engine:.4g}, {w_slip:.4g} m/s; late right wheel {wheels} rad/s")  # docs
    assert abs(wheels[1] - wheels[0]) < 0.25 * abs(wheels[2] - wheels[0])
