"""The driver and the encoders in the generated C (ddmr.codegen.board), software in the loop:
for a scenario with ``[actuators]`` the C outputs the drivers' voltages and limit flags, and
for one with encoders and odometry in ``[sensing]`` it takes the encoders' int32 counts; fed
the inputs recorded from a Python run, every channel (the voltages, currents and flags, the
odometry's pose) is the simulator's to 1e-12 of its range in double (docs/codegen.md)."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ddmr.codegen.emit import generate
from ddmr.codegen.host import HostController
from ddmr.codegen.library import scenario_for
from ddmr.config import scenario_to_dict
from ddmr.config.schema import Scenario
from ddmr.errors import UserError
from ddmr.kernel.references import tracking_reference
from ddmr.sim.inputs import build_inputs
from ddmr.sim.simulate import simulate

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

# the thesis gains ask for large torques at the start: the first driver is at its current limit
# in 64% and at its supply in 56% of the samples, the second at its supply in 14%
DRIVERS = ({"inductance": 1e-3, "pwm_bits": 8, "current_limit": 60.0, "supply": 200.0},
           {"inductance": 0.0, "pwm_bits": 0, "current_limit": 1e9, "supply": 400.0})


def _with_actuators(inductance: float, pwm_bits: int, current_limit: float,
                    supply: float) -> Scenario:
    """thesis-circle (1 s) with the default DC motor and this driver."""
    data = scenario_to_dict(scenario_for("thesis", "thesis-circle"))
    data["sim"]["t_final"] = 1.0
    data["actuators"] = {"motor": {"inductance": inductance},
                         "driver": {"supply_voltage": supply, "current_limit": current_limit,
                                    "pwm_bits": pwm_bits}}
    return Scenario.model_validate(data)


def _with_limits(anti_windup: str) -> Scenario:
    """thesis-circle (1 s) with every drive limit, the torque's slew included, and this
    anti-windup."""
    data = scenario_to_dict(scenario_for("thesis", "thesis-circle"))
    data["sim"]["t_final"] = 1.0
    # each limit acts in some of the samples (with conditional integration: the slew in 62%,
    # the speed limit in 81%, the acceleration limit in 70%)
    data["limits"] = {"torque_rate": 400.0, "wheel_speed": 100.0, "wheel_acceleration": 200.0}
    data["controller"]["anti_windup"] = anti_windup
    return Scenario.model_validate(data)


def _replay(sc: Scenario, tmp_path):
    """The simulator's run of sc, and the C's channels and last outputs fed its inputs."""
    generated = generate(sc)
    res, inputs = simulate(sc, record=1), build_inputs(sc)
    assert generated.channels == res.report_names
    c = HostController(generated, tmp_path)
    currents = np.column_stack([res.signal("i_r"), res.signal("i_l")]) \
        if generated.actuators else np.zeros((len(res.t), 2))
    per_turn = sc.sensing.encoders.counts if generated.encoders else 1
    channels, tau = np.empty_like(res.reports), np.empty_like(res.tau)
    for k in range(len(res.t)):
        X = res.states[k]
        counts = tuple(math.floor(phi * per_turn / (2.0 * math.pi)) for phi in X[3:5])
        ref = tracking_reference(inputs.ref_kind, inputs.refp, res.t[k])
        tau[k, 0], tau[k, 1], channels[k], _, _ = c.step(res.t[k], X, ref, counts=counts,
                                                         currents=currents[k])
    return res, channels, tau


@pytest.mark.parametrize("anti_windup", ["none", "conditional", "back-calculation"])
def test_the_drives_limits_and_the_anti_windup_are_the_simulators(anti_windup, tmp_path):
    res, channels, tau = _replay(_with_limits(anti_windup), tmp_path)
    # measured up to 4.1e-12: the limits switch where libmvec's and libm's ulps differ, and
    # the anti-windup carries it; with libm on both sides all is bit-equal (the last test)
    assert _worst(channels, res.reports) <= 2e-11
    assert np.abs(tau - res.tau).max() <= 1e-12 * np.abs(res.tau).max()  # the slewed torques
    for flag in ("limit_rate", "limit_speed", "limit_accel"):  # each limit acts, not always
        assert 0.0 < res.signal(flag).mean() < 1.0, flag


def _pioneer() -> Scenario:
    sc = scenario_for("thesis", "pioneer-3dx-circle")  # [limits] and [actuators] of the robot
    return sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": 1.0})})


def test_a_robot_presets_limits_and_motors_are_the_simulators(tmp_path):
    res, channels, tau = _replay(_pioneer(), tmp_path)
    assert _worst(channels, res.reports) <= 1e-12
    assert np.abs(tau - res.tau).max() <= 1e-12 * np.abs(res.tau).max()


def test_generation_is_deterministic_with_motors_limits_and_encoders():
    for sc in (_pioneer(), _encoders(), _with_limits("back-calculation")):
        for precision in ("double", "float"):
            assert generate(sc, precision).files == generate(sc, precision).files


def test_a_governor_is_refused_in_one_line(tmp_path):
    data = scenario_to_dict(_with_limits("none"))
    data["controller"]["governor"] = {}
    with pytest.raises(UserError, match="does not translate a reference governor"):
        generate(Scenario.model_validate(data))


def _worst(channels: np.ndarray, reports: np.ndarray) -> float:
    scale = np.maximum(np.abs(reports).max(axis=0), np.finfo(float).tiny)
    return float((np.abs(channels - reports) / scale).max())


@pytest.mark.parametrize("driver", DRIVERS, ids=["inductance-pwm-current-limit", "quasi-static"])
def test_the_drivers_voltages_are_the_simulators(driver, tmp_path):
    sc = _with_actuators(**driver)
    generated = generate(sc)
    assert generated.actuators and not generated.encoders
    res, inputs = simulate(sc, record=1), build_inputs(sc)
    assert generated.channels == res.report_names
    c = HostController(generated, tmp_path)
    i_r, i_l = res.signal("i_r"), res.signal("i_l")
    channels = np.empty_like(res.reports)
    volts, flags = np.empty((len(res.t), 2)), np.empty((len(res.t), 2), dtype=bool)
    for k in range(len(res.t)):
        ref = tracking_reference(inputs.ref_kind, inputs.refp, res.t[k])
        _, _, channels[k], _, _ = c.step(res.t[k], res.states[k], ref,
                                         currents=(i_r[k], i_l[k]))
        volts[k] = c.last.V_r, c.last.V_l
        flags[k] = c.last.current_limited, c.last.voltage_limited
    assert _worst(channels, res.reports) <= 1e-12
    assert np.abs(volts - np.column_stack([res.signal("V_r"), res.signal("V_l")])).max() \
        <= 1e-12 * np.abs(volts).max()
    assert (flags[:, 0] == (res.signal("limit_current") != 0)).all()
    assert (flags[:, 1] == (res.signal("limit_voltage") != 0)).all()
    assert flags[:, 1].any() and not flags[:, 1].all()  # both sides of the supply's limit
    if driver["pwm_bits"]:  # the current limit too, and the voltages on the PWM's levels
        assert flags[:, 0].any() and not flags[:, 0].all()
        levels = volts / driver["supply"] * (2 ** driver["pwm_bits"] - 1)
        assert np.allclose(levels, np.round(levels), rtol=0, atol=1e-9)


def _encoders() -> Scenario:
    sc = scenario_for("thesis", "thesis-circle-encoders")
    return sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": 1.0})})


def test_encoder_counts_give_the_simulators_odometry(tmp_path):
    sc = _encoders()
    generated = generate(sc)
    assert generated.encoders and not generated.actuators
    header = generated.files["ddmr_controller.h"]
    assert "int32_t count_r, count_l;        /* encoder counts, 4096 per wheel revolution" \
        in header and "phi_r, phi_l" not in header
    res, channels, tau = _replay(sc, tmp_path)
    assert _worst(channels, res.reports) <= 1e-12
    assert np.abs(tau - res.tau).max() <= 1e-12 * np.abs(res.tau).max()
    # the controller saw the odometry (not the truth): the estimate is off, and the C's with it
    assert res.signal("est_error_pos").max() > 0.0


_EXACT = """
import sys
from pathlib import Path
import numpy as np
from ddmr.kernel import mvec
sys.path.insert(0, sys.argv[2])
import test_codegen_board as t
assert mvec.WIDTH == 1
cases = {"limits-" + a: t._with_limits(a) for a in ("none", "conditional", "back-calculation")}
cases.update({f"drive{j}": t._with_actuators(**d) for j, d in enumerate(t.DRIVERS)})
cases.update({"pioneer": t._pioneer(), "encoders": t._encoders()})
for name, sc in cases.items():
    res, channels, tau = t._replay(sc, Path(sys.argv[1]) / name)
    assert np.array_equal(channels, res.reports) and np.array_equal(tau, res.tau), name
print("bit-equal")
"""


def test_with_libm_on_both_sides_the_drive_limits_and_encoders_are_bit_equal(tmp_path):
    """As tests/test_codegen.py does for the cascade: NUMBA_CPU_NAME=generic makes the kernel
    use libm instead of libmvec, and then every channel and torque is the simulator's to the
    last bit: the differences above are the two math libraries'."""
    tests = Path(__file__).resolve().parent
    env = {**os.environ, "PYTHONPATH": str(tests.parent / "src"), "NUMBA_CPU_NAME": "generic"}
    done = subprocess.run([sys.executable, "-c", _EXACT, str(tmp_path), str(tests)],
                          capture_output=True, text=True, env=env, timeout=900, check=False)
    assert done.returncode == 0 and done.stdout.strip() == "bit-equal", done.stderr[-3000:]
