"""Robot presets in scenarios (docs/robots.md): how a preset fills a scenario, the built-in
scenarios it generates, and the issue's must-hold: on a TurtleBot3 Burger no wheel torque or
speed beyond what its servo can deliver reaches the plant, for any controller and either
interface."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ddmr.config import builtin_names, load_scenario
from ddmr.config.actuators import motor_vector
from ddmr.config.presets import PRESET_NAMES, preset_tables
from ddmr.config.registry import controller_config
from ddmr.config.robot_scenarios import (KINDS, REAL_PRESETS, SLIP_KINDS, SLIP_PRESETS,
                                        builtin_text, scenario_name)
from ddmr.errors import ScenarioError
from ddmr.kernel.actuators import wheel_torque
from ddmr.sim.simulate import simulate


def test_a_preset_fills_what_the_scenario_leaves_out():
    sc = load_scenario("thesis-circle", ["robot.preset=turtlebot3-burger", "robot.m_c=1.1"])
    tables = preset_tables("turtlebot3-burger")
    assert sc.robot.r == tables["robot"]["r"] == 0.033
    assert sc.robot.D == 0.08 and sc.robot.m_c == 1.1
    assert sc.actuators.motor.gear_ratio == 258.5
    assert sc.actuators.driver.supply_voltage == 11.1
    assert sc.limits.wheel_speed == pytest.approx(57 * 2 * np.pi / 60)
    assert sc.controller.torque_limit == pytest.approx(1.4)
    # a later preset starts afresh; a written table merges over the preset's
    other = sc.with_overrides(["robot.preset=pioneer-3dx", "actuators.driver.current_limit=5"])
    assert other.robot.r == preset_tables("pioneer-3dx")["robot"]["r"]
    assert other.robot.m_c != 1.1 and other.actuators.driver.current_limit == 5.0
    assert other.actuators.motor.gear_ratio == preset_tables("pioneer-3dx")["actuators"][
        "motor"]["gear_ratio"]
    assert load_scenario("thesis-circle", ["robot.preset=thesis"]).actuators is None


def test_an_unknown_preset_exits_2_listing_the_known_ones():
    with pytest.raises(ScenarioError, match="robot.preset"):
        load_scenario("thesis-circle", ["robot.preset=roomba"])
    proc = subprocess.run([sys.executable, "-m", "ddmr", "run", "thesis-circle", "--no-figures",
                           "--set", "robot.preset=roomba"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "robot.preset" in proc.stderr and all(n in proc.stderr for n in PRESET_NAMES)
    assert "Traceback" not in proc.stderr


def test_the_builtin_scenarios_are_the_generated_ones():
    names = set(builtin_names())
    from ddmr.config.loader import _builtin_text
    from ddmr.config.robot_data import CASTERS
    for preset in REAL_PRESETS:
        for kind in KINDS + (SLIP_KINDS if preset in SLIP_PRESETS else ()):
            name = scenario_name(preset, kind)
            assert name in names
            assert _builtin_text(name) == builtin_text(preset, kind), name
            sc = load_scenario(name)
            assert sc.robot.preset == preset and sc.actuators is not None
            assert (sc.traction is not None) == (kind in SLIP_KINDS)
            if sc.traction is not None:  # the preset's contact geometry fills the table
                assert sc.traction.caster_x == CASTERS[preset]["caster_x"].value
                assert sc.traction.com_height == CASTERS[preset]["com_height"].value


def test_the_references_are_within_the_robots_reach():
    """Half the no-load top speed: every scenario's wheel-speed commands at zero error are
    below the no-load wheel speed."""
    from ddmr.kernel.references import evaluate_reference, REFERENCE_KINDS
    for preset in REAL_PRESETS:
        for kind in KINDS:
            sc = load_scenario(scenario_name(preset, kind))
            t = np.linspace(0.0, sc.sim.t_final, 3001)
            ref = evaluate_reference(REFERENCE_KINDS[sc.reference.type],
                                     np.asarray(sc.reference.as_vector()), t)
            v, w = ref["v_d"], ref["omega_d"]
            wheels = (np.abs(v) + sc.robot.D * np.abs(w)) / sc.robot.r
            assert wheels.max() < 0.75 * sc.limits.wheel_speed, (preset, kind)


CONTROLLERS = ["thesis", "thesis-gftsm+smc", "thesis-gftsm+super-twisting",
               "thesis-gftsm+computed-torque", "kanayama+backstepping", "kanayama+tsmc",
               "kanayama+pid", "gftsm-any+velocity-servo", "smc+ntsmc"]


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_burger_never_gets_more_than_its_servo_gives(controller):
    """Motoring torque ≤ the stall torque η N K V_s/R; braking torque within what the back-EMF
    and the supply allow; beyond the no-load speed V_s/(N K_e) the motor only brakes; on the
    circle and the line no wheel more than 0.1 % beyond it."""
    for kind in ("circle", "line", "disturbed"):
        sc = load_scenario(f"turtlebot3-burger-{kind}", ["sim.t_final=8"])
        sc = sc.with_overrides(controller=controller_config(controller, torque_limit=1.4))
        r = simulate(sc)
        M = tuple(motor_vector(sc.actuators, sc.sim.control_period, sc.sim.substeps))
        R, K, N, eta, Vs = M[0], M[2], M[3], M[4], M[8]
        stall = eta * N * K * Vs / R
        for side, col in (("r", 5), ("l", 6)):
            i = r.signal(f"i_{side}")
            w = r.states[:, col]
            tau = np.array([wheel_torque(M, ik, wk) for ik, wk in zip(i, w)])
            motoring = tau * w >= 0.0
            assert np.all(np.abs(tau[motoring]) <= stall * (1 + 1e-9)), (controller, kind)
            plugging = N * K * (Vs + K * N * np.abs(w[~motoring])) / (R * eta)
            assert np.all(np.abs(tau[~motoring]) <= plugging * (1 + 1e-9)), (controller, kind)
            # beyond the no-load speed the motor only brakes: the body's inertia, turning, can
            # carry a wheel past it (at most 0.1 % here), the servo never drives it there
            fast = np.abs(w) > Vs / (K * N)
            assert np.all(tau[fast] * w[fast] <= 0.0), (controller, kind)
            if kind != "disturbed":
                assert np.abs(w).max() <= Vs / (K * N) * 1.001, (controller, kind)
