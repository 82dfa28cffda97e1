"""Wheel slip in the simulator's loop (docs/traction.md): the ``[traction]`` table, the loop
against the standalone traction plant, the rolling limit in closed loop, fast mode, the MPC's
Python loop, the Gym environments, the report channels, and bad values."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import ddmr
from ddmr.config import load_scenario
from ddmr.errors import ScenarioError
from ddmr.sim.batch import simulate_batch
from ddmr.sim.traction import traction_states


def _scenario(name: str, *overrides: str):
    return load_scenario(name, list(overrides))


def test_the_open_loop_is_the_traction_plant():
    """The loop's plant stage under an open-loop schedule: the states of ``traction_states``
    under the torques the loop recorded (heading trig carried the same way, so only rounding)."""
    sc = _scenario("open-loop-ccw", "traction.mu=0.3", "sim.t_final=5")
    r = ddmr.simulate(sc)
    Z = traction_states(sc.robot, sc.traction, r.tau[:-1], sc.sim.control_period,
                        sc.sim.substeps)
    scale = np.abs(Z).max(axis=0)
    assert np.all(np.abs(r.states - Z[:, :7]) <= 1e-12 * np.maximum(scale[:7], 1.0))
    for j, name in ((7, "u"), (8, "w"), (9, "omega_body")):
        assert np.abs(r.signal(name) - Z[:, j]).max() <= 1e-12 * max(scale[j], 1.0)
    assert r.signal("slipping").max() == 1.0  # 0.3 μ: the ccw torques spin a wheel


def test_the_report_channels_are_the_body_and_the_slip():
    sc = _scenario("thesis-circle-slip", "sim.t_final=2")
    r = ddmr.simulate(sc)
    R, D = sc.robot.r, sc.robot.D
    u, om = r.signal("u"), r.signal("omega_body")
    np.testing.assert_allclose(r.signal("slip_r"), R * r.states[:, 5] - (u + om * D),
                               rtol=0, atol=1e-12 * np.abs(R * r.states[:, 5]).max())
    np.testing.assert_allclose(r.signal("slip_l"), R * r.states[:, 6] - (u - om * D),
                               rtol=0, atol=1e-12 * np.abs(R * r.states[:, 6]).max())
    assert set(np.unique(r.signal("slipping"))) <= {0.0, 1.0}
    assert r.report_units[r.report_names.index("slip_r")] == "m/s"


def _final_gap(k: float, substeps: int) -> float:
    base = "turtlebot3-waffle-pi-circle"
    ideal = ddmr.simulate(_scenario(base), record=None).final
    sc = _scenario(base, f"traction.stiffness_long={k}", f"traction.stiffness_lat={k}",
                   f"traction.substeps={substeps}")
    return float(math.hypot(*(ddmr.simulate(sc, record=None).final[:2] - ideal[:2])))


def test_closed_loop_converges_to_rolling_as_the_stiffness_grows():
    """The thesis cascade on the Waffle Pi's circle (motors, limits): the end-position gap to
    the no-slip run falls as 1/k (measured orders 1.00, 1.02, 1.06)."""
    gaps = [_final_gap(k, s) for k, s in ((50.0, 1), (200.0, 1), (800.0, 4), (3200.0, 16))]
    orders = [math.log(a / b) / math.log(4.0) for a, b in zip(gaps, gaps[1:])]
    print(f"\nclosed loop, end gap to rolling [m]: {gaps}, orders {orders}")  # docs
    assert gaps[0] > 1e-5
    assert all(abs(p - 1.0) < 0.1 for p in orders), (gaps, orders)


def test_fast_mode_is_exact_mode_bit_for_bit_with_slip():
    sc = _scenario("thesis-circle-split-mu", "sim.t_final=1.5")
    var = [{"initial.x": float(x), "initial.theta": float(th), "traction.mu": float(mu)}
           for x, th, mu in zip(np.linspace(-1.0, 1.0, 70), np.linspace(-1.0, 1.0, 70),
                                np.linspace(0.1, 1.0, 70))]
    exact = simulate_batch(sc, var, mode="exact", traces=5)
    fast = simulate_batch(sc, var, mode="fast", traces=5)
    assert fast.lane_runs == 70 and exact.lane_runs == 0
    assert np.array_equal(exact.metrics, fast.metrics, equal_nan=True)
    for key in exact.traces:
        assert np.array_equal(exact.traces[key], fast.traces[key], equal_nan=True), key


def test_a_batch_run_is_the_single_run():
    sc = _scenario("turtlebot3-burger-slip", "sim.t_final=3")
    batch = simulate_batch(sc, 1, traces=1)
    single = ddmr.simulate(sc)
    assert np.array_equal(batch.traces["states"][0], single.states)


def test_the_mpc_runs_on_the_slipping_plant():
    base = ["controller.type='mpc'", "sim.t_final=0.5"]
    slip = ddmr.simulate(_scenario("thesis-circle-slip", *base))
    ideal = ddmr.simulate(_scenario("thesis-circle", *base))
    assert slip.divergence is None and np.all(np.isfinite(slip.states))
    assert not np.array_equal(slip.states, ideal.states)
    # the same torques on the standalone traction plant give the same states
    sc = slip.scenario
    Z = traction_states(sc.robot, sc.traction, slip.tau[:-1], sc.sim.control_period,
                        sc.sim.substeps)
    np.testing.assert_allclose(slip.states, Z[:, :7], rtol=0, atol=1e-9)


def test_the_gym_environment_restarts_the_body_rolling():
    pytest.importorskip("gymnasium")
    import ddmr.gym as dgym

    env = dgym.TrackingResidualEnv("thesis-circle-slip", overrides=["sim.t_final=0.3"])
    result = ddmr.simulate(env.scenario)
    for _ in range(2):  # the second episode starts from the same rolling state
        env.reset()
        states = [env.state()]
        for _ in range(env.bank.n_steps):
            env.step(np.zeros(2))
            states.append(env.state())
        assert np.array_equal(np.array(states), result.states)


def test_slip_makes_odometry_drift():
    """Encoders count wheel turns; slipping wheels turn without moving the body."""
    def position_error(name):
        r = ddmr.simulate(_scenario("thesis-circle-encoders", *name))
        return float(np.max(r.signal("est_error_pos")))

    rolling = position_error(())
    slipping = position_error(("traction.mu=0.3",))
    assert slipping > 100.0 * rolling


@pytest.mark.parametrize("key, value", [("mu", 0.0), ("mu", -1.0), ("mu_left", 0.0),
                                        ("stiffness_long", 0.0), ("stiffness_lat", -5.0),
                                        ("com_height", -0.1), ("substeps", 0),
                                        ("caster_x", 0.05), ("caster_x", -0.3)])
def test_bad_values_name_the_field(key, value):
    with pytest.raises(ScenarioError, match=rf"traction\.{key}"):
        _scenario("thesis-circle-slip", f"traction.{key}={value}")


def test_bad_values_exit_2_through_the_cli():
    proc = subprocess.run([sys.executable, "-m", "ddmr", "run", "thesis-circle-slip",
                           "--no-figures", "--set", "traction.com_height=-1"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "traction.com_height" in proc.stderr and "Traceback" not in proc.stderr


def test_a_preset_needs_no_caster_and_the_thesis_defaults_hold_without_one():
    sc = _scenario("turtlebot3-burger-circle", "traction.mu=0.5")
    assert sc.traction.caster_x < 0.0 and sc.traction.mu == 0.5  # its rear ball caster
    assert _scenario("thesis-circle", "traction.mu=0.5").traction.caster_x == 0.3


def test_docs_show_the_contact_geometry_of_each_preset():
    from pathlib import Path

    from ddmr.config.robot_data import CASTERS

    text = (Path(__file__).resolve().parents[1] / "docs" / "robots.md").read_text("utf-8")
    for name, entries in CASTERS.items():
        for field, v in entries.items():
            assert f"| {name} | `{field}` | {v.value:g} | {v.unit} | {v.label} | {v.source} |" \
                in text, (name, field)


def test_codegen_of_a_slip_scenario_is_the_rolling_controller():
    """Slip is the plant's: the generated controller is the same C, but for the names."""
    import re

    from ddmr.codegen.emit import generate

    def code(name):
        text = generate(_scenario(name)).files["ddmr_controller.c"]
        return re.sub(r"ddmr_loop_\w+|scenario [\w-]+", "", text)

    assert code("thesis-circle-slip") == code("thesis-circle")
