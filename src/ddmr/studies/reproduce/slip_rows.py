"""The reproduction report's section on wheel slip: the thesis cascade, as published and with
conditional anti-windup, and two baselines on the circle when the wheels slip (docs/traction.md):
the thesis robot and both TurtleBots on a floor of μ = 0.3 and on a split-μ floor, each beside
the same run on rolling wheels."""

from __future__ import annotations

from typing import Any

import numpy as np

from ddmr.analysis.metrics import compute_metrics
from ddmr.config import load_scenario
from ddmr.config.loader import with_controller
from ddmr.config.registry import controller_config
from ddmr.config.robot_scenarios import SLIP_KINDS, SLIP_PRESETS, scenario_name
from ddmr.sim.simulate import simulate

__all__ = ["SLIP_COLUMNS", "SLIP_LABELS", "SLIP_CONTROLLERS", "slip_scenarios", "slip_rows"]

SLIP_CONTROLLERS = ("thesis", "thesis-aw", "kanayama+pid", "fierro-lewis")
SLIP_LABELS = ("scenario", "controller")
SLIP_COLUMNS = (("rolling_final_position_error", "final position error, rolling [m]"),
                ("final_position_error", "final position error, slipping [m]"),
                ("rms_position_error", "RMS position error, slipping [m]"),
                ("sliding_share", "share of time a wheel slides"),
                ("peak_slip", "peak slip speed [m/s]"))


def slip_scenarios() -> list[str]:
    """The built-in slip scenarios: the thesis robot's, then each TurtleBot's."""
    return (["thesis-circle-slip", "thesis-circle-split-mu"]
            + [scenario_name(p, k) for p in SLIP_PRESETS for k in SLIP_KINDS])


def _controller(name: str):
    if name == "thesis-aw":
        return controller_config("thesis", anti_windup="conditional")
    return controller_config(name)


def slip_rows() -> list[dict[str, Any]]:
    """One row per slip scenario × controller: the metrics of ``SLIP_COLUMNS`` (None where
    undefined) and whether the run diverged."""
    rows = []
    for name in slip_scenarios():
        base = load_scenario(name)
        for ctrl in SLIP_CONTROLLERS:
            slipping = with_controller(base, _controller(ctrl))  # as ddmr compare does
            result = simulate(slipping)
            rolling = compute_metrics(simulate(slipping.with_overrides([], traction=None),
                                               record=None))
            m = compute_metrics(result)
            slip = np.maximum(np.abs(result.signal("slip_r")), np.abs(result.signal("slip_l")))
            rows.append({"scenario": name, "controller": ctrl, "diverged": bool(result.diverged),
                         "rolling_final_position_error": rolling.get("final_position_error"),
                         "final_position_error": m.get("final_position_error"),
                         "rms_position_error": m.get("rms_position_error"),
                         "sliding_share": float(np.mean(result.signal("slipping"))),
                         "peak_slip": float(np.max(slip))})
    return rows
