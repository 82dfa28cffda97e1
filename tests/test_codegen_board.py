"""The driver and the encoders in the generated C (ddmr.codegen.board), software in the loop:
for a scenario with ``[actuators]`` the C outputs the drivers' voltages and limit flags, and
for one with encoders and odometry in ``[sensing]`` it takes the encoders' int32 counts; fed
the inputs recorded from a Python run, every channel (the voltages, currents and flags, the
odometry's pose) is the simulator's to 1e-12 of its range in double (docs/codegen.md)."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from ddmr.codegen.emit import generate
from ddmr.codegen.host import HostController
from ddmr.codegen.library import scenario_for
from ddmr.config import scenario_to_dict
from ddmr.config.schema import Scenario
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


def test_encoder_counts_give_the_simulators_odometry(tmp_path):
    sc = scenario_for("thesis", "thesis-circle-encoders")
    sc = sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": 1.0})})
    generated = generate(sc)
    assert generated.encoders and not generated.actuators
    header = generated.files["ddmr_controller.h"]
    assert "int32_t count_r, count_l;        /* encoder counts, 4096 per wheel revolution" \
        in header and "phi_r, phi_l" not in header
    res, inputs = simulate(sc, record=1), build_inputs(sc)
    assert generated.channels == res.report_names
    c = HostController(generated, tmp_path)
    channels = np.empty_like(res.reports)
    for k in range(len(res.t)):
        X = res.states[k]
        counts = tuple(math.floor(phi * 4096 / (2.0 * math.pi)) for phi in X[3:5])
        ref = tracking_reference(inputs.ref_kind, inputs.refp, res.t[k])
        _, _, channels[k], _, _ = c.step(res.t[k], X, ref, counts=counts)
    assert _worst(channels, res.reports) <= 1e-12
    # the controller saw the odometry (not the truth): the estimate is off, and the C's with it
    assert res.signal("est_error_pos").max() > 0.0
