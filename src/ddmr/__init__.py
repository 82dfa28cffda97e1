"""ddmr: motion control of differential-drive mobile robots.

The public API, re-exported here: scenarios (``load_scenario``, ``Scenario``, ``RobotParams``),
simulation (``simulate``, ``simulate_batch``, ``Record``), metrics (``compute_metrics``) and the
controller registry (``controller_config``, ``available_controllers``,
``register_controller``). Figures live in ``ddmr.analysis``, studies (reproduce, compare,
sweep) in ``ddmr.studies``. Importing ddmr compiles nothing; names load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from ddmr._version import __version__

_EXPORTS = {
    "BatchResult": "ddmr.sim.batch", "simulate_batch": "ddmr.sim.batch",
    "Divergence": "ddmr.sim.results", "Record": "ddmr.sim.results",
    "SimResult": "ddmr.sim.results", "SimulationDiverged": "ddmr.sim.results",
    "simulate": "ddmr.sim.simulate",
    "RobotParams": "ddmr.config.params", "Scenario": "ddmr.config.schema",
    "load_scenario": "ddmr.config.loader", "builtin_names": "ddmr.config.loader",
    "available_controllers": "ddmr.config.registry",
    "controller_config": "ddmr.config.registry",
    "register_controller": "ddmr.config.registry",
    "compute_metrics": "ddmr.analysis.metrics",
    "UserError": "ddmr.errors", "ScenarioError": "ddmr.errors",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ddmr' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
