"""Software-in-the-loop: the generated C, compiled by gcc and loaded through ctypes, fed the
inputs recorded from a Python run, gives the simulator's channels and torques step by step; and
in closed loop on the kernel's plant it drives the robot along the simulator's trajectory
(double) or within the measured float bound (docs/codegen.md)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from ddmr.codegen.emit import generate
from ddmr.codegen.host import HostController, closed_loop
from ddmr.codegen.library import scenario_for
from ddmr.config import registry, scenario_to_dict
from ddmr.config.schema import Scenario
from ddmr.kernel.references import tracking_reference
from ddmr.sim.inputs import build_inputs
from ddmr.sim.simulate import simulate

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

THESIS_SCENARIOS = ("thesis-circle", "thesis-circle-from-1-0-60deg", "thesis-circle-from-1-1-0",
                    "thesis-circle-from-2-1-30deg", "thesis-circle-omega2", "thesis-disturbed")
INNER = tuple(registry.inner_laws()) + tuple(registry.inner_presets())
OUTER = tuple(registry.outer_laws())
CASES = ([("thesis", s) for s in THESIS_SCENARIOS]
         + [(f"thesis-gftsm+{i}", "thesis-circle") for i in INNER if i != "gftsmc-qr"]
         + [(f"{o}+gftsmc-qr", "thesis-circle") for o in OUTER if o != "thesis-gftsm"])
# relative to each channel's largest magnitude in the run. The simulator's exp/pow/log/tanh/cos
# are libmvec's, the C's libm's (a few ulp apart); the terminal-SMC surface |e|^{q/p}, steep at
# e = 0, magnifies those ulps in s (2.5e-12 measured): with libm on both sides all are
# bit-equal (test_codegen.py).
TOLERANCE = {"tsmc": 1e-11}


def _short(scenario, t_final: float = 1.0):
    return scenario.model_copy(update={"sim": scenario.sim.model_copy(
        update={"t_final": t_final})})


def _replay(controller: HostController, scenario):
    res, inputs = simulate(scenario, record=1), build_inputs(scenario)
    channels = np.empty_like(res.reports)
    tau = np.empty_like(res.tau)
    guard = 0
    for k in range(len(res.t)):
        ref = tracking_reference(inputs.ref_kind, inputs.refp, res.t[k])
        tau[k, 0], tau[k, 1], channels[k], guard, _ = controller.step(res.t[k], res.states[k],
                                                                      ref)
    return res, channels, tau, guard


@pytest.mark.parametrize(("name", "scenario"), CASES, ids=[f"{n}@{s}" for n, s in CASES])
def test_replayed_inputs_give_the_simulators_outputs(name, scenario, tmp_path):
    sc = _short(scenario_for(name, scenario))
    generated = generate(sc)
    res, channels, tau, guard = _replay(HostController(generated, tmp_path), sc)
    assert generated.channels == res.report_names
    scale = np.maximum(np.abs(res.reports).max(axis=0), np.finfo(float).tiny)
    worst = (np.abs(channels - res.reports) / scale).max()
    assert worst <= TOLERANCE.get(name.split("+")[-1], 1e-12), worst
    assert np.abs(tau - res.tau).max() <= 1e-12 * np.abs(res.tau).max()
    assert guard == res.signal("guard_count")[-1]


REFERENCES = ({"type": "circle", "omega": -0.7, "radius": 2.0, "phase": 0.3},
              {"type": "line", "heading": 0.4, "speed": 0.3},
              {"type": "figure-eight", "amplitude": 0.64, "omega": 0.11})


@pytest.mark.parametrize("reference", REFERENCES, ids=[r["type"] for r in REFERENCES])
def test_the_onboard_reference_is_the_kernels(reference, tmp_path):
    data = scenario_to_dict(scenario_for("thesis", "thesis-circle"))
    data["reference"] = reference
    sc = Scenario.model_validate(data)
    inputs = build_inputs(sc)
    controller = HostController(generate(sc), tmp_path)
    for t in (0.0, 0.37, 4.2, 17.0):
        assert controller.reference(t) == pytest.approx(
            tracking_reference(inputs.ref_kind, inputs.refp, t), rel=4e-16, abs=1e-15)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_closed_loop_on_the_plant_follows_the_simulator(precision, tmp_path):
    sc = scenario_for("thesis", "thesis-circle")  # 10 s, 10 000 control periods
    res, inputs = simulate(sc, record=1), build_inputs(sc)
    controller = HostController(generate(sc, precision), tmp_path)
    states = closed_loop(controller, inputs, len(res.t) - 1)
    d = states - res.states
    position, heading = np.hypot(d[:, 0], d[:, 1]).max(), np.abs(d[:, 2]).max()
    if precision == "double":
        assert position <= 1e-12 and heading <= 1e-12, (position, heading)
    else:  # the bound docs/codegen.md states (measured 2.2e-6 m, 6.2e-6 rad)
        assert position <= 1e-5 and heading <= 3e-5, (position, heading)


def test_a_plugin_law_is_generated_and_replays_too(tmp_path):
    import sys
    from pathlib import Path

    from ddmr.config.registry import register_controller

    src = Path(__file__).resolve().parents[1] / "examples" / "ddmr-pd-plugin" / "src"
    sys.path.insert(0, str(src))
    try:
        import ddmr_pd_plugin
    finally:
        sys.path.remove(str(src))
    register_controller(ddmr_pd_plugin.LAW, replace=True)
    sc = _short(scenario_for("kanayama+pd", "thesis-circle"))
    generated = generate(sc)
    assert generated.controller == "kanayama+pd"
    assert "/* ddmr_pd_plugin.step */" in generated.files["ddmr_controller.c"]
    res, channels, tau, _ = _replay(HostController(generated, tmp_path), sc)
    scale = np.maximum(np.abs(res.reports).max(axis=0), np.finfo(float).tiny)
    assert (np.abs(channels - res.reports) / scale).max() <= 1e-12
    assert np.abs(tau - res.tau).max() <= 1e-12 * np.abs(res.tau).max()
