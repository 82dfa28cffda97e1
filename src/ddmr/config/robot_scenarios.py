"""Thesis-like scenarios for each real robot preset (docs/robots.md, "Scenarios").

The thesis's experiments are scaled to each robot by stated rules, so that the robot can follow
them and the disturbances mean to it what Table 5.4 meant to the thesis robot:

* **speed**: the reference moves at half the robot's no-load top speed v_max = r V/(N K_e) (the
  thesis's 1 m/s has no top speed to compare with);
* **lengths**: the thesis's circle radius of 1 m is twice its wheel separation 2D = 0.5 m, so a
  robot's circle has radius 2·(2D), its figure-eight amplitude 4·(2D) and its line starts one
  wheel separation to the side; the start (0, 0, 0) and the circle's centre (R, R) keep the
  thesis's geometry, scaled;
* **slip** (docs/traction.md): the circle on a low-friction floor, μ = ``SLIP_MU``, and on a
  split-μ floor, the left wheel on ``SPLIT_MU[1]`` and the right on ``SPLIT_MU[0]``, for the
  presets whose contact geometry is known (``SLIP_PRESETS``);
* **disturbance**: the same accelerations as Table 5.4. The Gaussian torque's σ scales with the
  torque that gives the thesis robot's acceleration to this one, σ ∝ m r (total mass, wheel
  radius); the matched term ρ(t) [rad/s²] with the rim's linear acceleration, ρ ∝ 1/r.

``scenario_data(preset, kind)`` gives a scenario as data; ``python -m ddmr.config.robot_scenarios``
writes the built-in files (``tests/test_robot_scenarios.py`` checks they match).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import tomli_w

from ddmr.config.presets import preset_tables
from ddmr.config.robot_data import META

__all__ = ["REAL_PRESETS", "KINDS", "SLIP_PRESETS", "SLIP_KINDS", "SLIP_MU", "SPLIT_MU",
           "all_names", "scenario_data", "scenario_name", "top_speed",
           "disturbance_scale", "builtin_text"]

REAL_PRESETS = ("turtlebot3-burger", "turtlebot3-waffle-pi", "pioneer-3dx")
KINDS = ("circle", "figure-eight", "line", "disturbed")
SLIP_KINDS = ("slip", "split-mu")
# the Pioneer's estimated centre of mass lies ahead of its axle, its caster behind: no statics
SLIP_PRESETS = ("turtlebot3-burger", "turtlebot3-waffle-pi")
SLIP_MU = 0.3  # a wet or dusty floor
SPLIT_MU = (0.8, 0.1)  # right wheel on a dry floor, left on a wet patch
T_FINAL = 30.0  # [s]
THESIS_M_R = (6.0 + 2 * 0.5) * 0.05  # thesis robot: total mass [kg] × wheel radius [m]
THESIS_R = 0.05  # [m]
THESIS_SIGMA2 = 10.0  # [(N m)²] Table 5.4's Gaussian torque variance
THESIS_RHO = 1.0  # [rad/s²] Table 5.4's matched amplitude


def scenario_name(preset: str, kind: str) -> str:
    return f"{preset}-{kind}"


def all_names() -> list[str]:
    """The names of every generated scenario, preset by preset."""
    return [scenario_name(p, k) for p in REAL_PRESETS
            for k in KINDS + (SLIP_KINDS if p in SLIP_PRESETS else ())]


def traction_table(kind: str) -> dict[str, float]:
    """The ``[traction]`` table of a slip kind (the preset gives the contact's geometry)."""
    if kind == "slip":
        return {"mu": SLIP_MU}
    return {"mu": SPLIT_MU[0], "mu_left": SPLIT_MU[1]}


def top_speed(preset: str) -> float:
    """v_max = r V_s/(N K_e) [m/s]: the no-load speed at the supply voltage."""
    t = preset_tables(preset)
    m, d = t["actuators"]["motor"], t["actuators"]["driver"]
    return t["robot"]["r"] * d["supply_voltage"] / (m["gear_ratio"] * m["torque_constant"])


def disturbance_scale(preset: str) -> tuple[float, float]:
    """(σ scale, ρ scale) from the thesis robot to ``preset``: m r / (m r)_thesis and
    r_thesis / r."""
    robot = preset_tables(preset)["robot"]
    mass = robot["m_c"] + 2 * robot["m_w"]
    return mass * robot["r"] / THESIS_M_R, THESIS_R / robot["r"]


def _reference(kind: str, separation: float, speed: float) -> tuple[dict, dict, str]:
    """(reference, initial pose, description) of one kind at ``speed`` [m/s]."""
    if kind in ("circle", "disturbed") + SLIP_KINDS:
        R = 2.0 * separation
        return ({"type": "circle", "center_x": R, "center_y": R, "radius": R,
                 "omega": speed / R, "phase": 0.0}, {"x": 0.0, "y": 0.0, "theta": 0.0},
                f"the thesis circle scaled: radius {R:.3g} m at {speed:.3g} m/s")
    if kind == "figure-eight":
        A = 4.0 * separation
        omega = speed / (math.sqrt(2.0) * A)  # the peak of A Ω sqrt(cos² Ωt + cos² 2Ωt)
        return ({"type": "figure-eight", "center_x": 0.0, "center_y": 0.0, "amplitude": A,
                 "omega": omega}, {"x": -A / 4.0, "y": 0.0, "theta": 0.0},
                f"a figure-eight of amplitude {A:.3g} m, at most {speed:.3g} m/s")
    return ({"type": "line", "x0": 0.0, "y0": 0.0, "heading": 0.0, "speed": speed},
            {"x": 0.0, "y": separation, "theta": 0.0},
            f"a straight line at {speed:.3g} m/s, starting {separation:.3g} m to its left")


def scenario_data(preset: str, kind: str) -> dict[str, Any]:
    """Built-in scenario ``<preset>-<kind>`` as data: the preset robot, the thesis cascade, and
    the reference ``kind`` ("circle", "figure-eight", "line", or "disturbed": the circle with
    Table 5.4's disturbances scaled)."""
    robot = preset_tables(preset)["robot"]
    separation = 2.0 * robot["D"]
    ref, start, text = _reference(kind, separation, 0.5 * top_speed(preset))
    data: dict[str, Any] = {
        "name": scenario_name(preset, kind),
        "description": f"{META[preset]['name']}: thesis cascade on {text}",
        "seed": 0,
        "robot": {"preset": preset},
        "initial": start,
        "sim": {"t_final": T_FINAL, "control_period": 0.001, "substeps": 4},
        "controller": {"type": "cascade"},
        "reference": ref,
    }
    if kind in SLIP_KINDS:
        data["traction"] = traction_table(kind)
        data["description"] += (f"; wheels slipping on a floor of μ = {SLIP_MU:g}" if kind == "slip"
                                else f"; on a split-μ floor, μ = {SPLIT_MU[0]:g} under the "
                                     f"right wheel and {SPLIT_MU[1]:g} under the left")
    if kind == "disturbed":
        sigma, rho = disturbance_scale(preset)
        data["description"] += "; Table 5.4's disturbances at the same accelerations"
        data["disturbance"] = {"matched": {"amplitude": THESIS_RHO * rho, "frequency": 20.0},
                               "external": {"variance": THESIS_SIGMA2 * sigma**2}}
    return data


def builtin_text(preset: str, kind: str) -> str:
    """The built-in file of ``<preset>-<kind>``."""
    head = ("# Generated by `python -m ddmr.config.robot_scenarios` (docs/robots.md, "
            "\"Scenarios\"): do not edit.\n")
    return head + tomli_w.dumps(scenario_data(preset, kind))


def _write(directory: Path) -> None:
    for preset in REAL_PRESETS:
        for kind in KINDS + (SLIP_KINDS if preset in SLIP_PRESETS else ()):
            path = directory / f"{scenario_name(preset, kind)}.toml"
            path.write_text(builtin_text(preset, kind), encoding="utf-8")


if __name__ == "__main__":  # pragma: no cover - a maintainer's tool, checked by the tests
    _write(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("builtin"))
