"""What a comparison runs: controller names resolved to configurations, scenarios resolved
(including the ones ``thesis_scenarios`` builds), and a scenario with its controller replaced.

Only ``[controller]`` of a scenario is replaced (``with_controller``), keeping the scenario's
``torque_limit`` when finite and ``model`` when set; everything else (robot, reference, initial
state, disturbance, timing, seed) stays as the scenario has it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ddmr.config import builtin_names, load_scenario, scenario_to_dict
from ddmr.config.loader import with_controller  # noqa: F401 - compare's API
from ddmr.config.schema import (CircleReference, FigureEightReference, LineReference,
                                Scenario)
from ddmr.errors import UserError

__all__ = ["THESIS_SCENARIOS", "resolve_controllers", "thesis_controllers", "with_controller",
           "thesis_scenarios", "resolve_scenario", "unique_names", "realistic_controllers",
           "realistic_scenarios", "ANTI_WINDUP_NAME", "interface"]

THESIS_SCENARIOS = ("thesis-circle", "thesis-circle-from-1-1-0", "thesis-circle-from-2-1-30deg",
                    "thesis-circle-from-1-0-60deg", "thesis-circle-omega2")
_DISTURBED_BUILTIN = "thesis-disturbed"  # = thesis-circle with Table 5.4's disturbances


# ---------------------------------------------------------------------------------------------
# controllers

def resolve_controllers(names: Sequence[str]) -> dict[str, Any]:
    """Name -> validated ``CascadeController`` for each name (``ddmr.config.registry``);
    ``UserError`` naming the unknown one."""
    from ddmr.config.registry import controller_config

    out: dict[str, Any] = {}
    for name in names:
        name = name.strip()
        if not name:
            raise UserError("empty controller name in --controllers")
        if name in out:
            continue
        if name == "mpc":  # the nonlinear MPC baseline (docs/mpc.md)
            from ddmr.config.mpc import MPCController
            out[name] = MPCController()
            continue
        try:
            out[name] = controller_config(name)
        except ValueError as exc:
            raise UserError(str(exc).splitlines()[0]) from None
    if not out:
        raise UserError("no controllers to compare")
    return out


def thesis_controllers() -> list[str]:
    """Every distinct available controller: the aliases first, then each ``OUTER+INNER``
    pairing whose configuration no earlier name already gives."""
    from ddmr.config.registry import available_controllers, controller_config

    names: list[str] = []
    seen: list[dict] = []
    for name in available_controllers():
        dump = controller_config(name).model_dump()
        if dump not in seen:
            seen.append(dump)
            names.append(name)
    return names


ANTI_WINDUP_NAME = "thesis-aw"  # the thesis cascade with conditional anti-windup (docs/limits.md)


def realistic_controllers() -> dict[str, Any]:
    """``ddmr compare realistic``'s controllers: every one of ``thesis_controllers`` (torque-level
    cascades, and ``OUTER+pid``: a PI velocity loop as a servo runs it, the velocity-commanded
    interface), and the thesis cascade with conditional anti-windup (``thesis-aw``)."""
    from ddmr.config.registry import controller_config

    configs = resolve_controllers(thesis_controllers())
    configs[ANTI_WINDUP_NAME] = controller_config("thesis", anti_windup="conditional")
    return configs


def interface(controller: str) -> str:
    """"velocity" for a PI velocity loop (``OUTER+pid``, ``OUTER+velocity-servo``), else
    "torque"."""
    return "velocity" if controller.endswith(("+pid", "+velocity-servo")) else "torque"


# ---------------------------------------------------------------------------------------------
# scenarios

def _disturbed(scenario: Scenario, template: Scenario) -> Scenario:
    data = scenario_to_dict(scenario)
    data["name"] = f"{scenario.name}+disturbed"
    data["description"] = f"{scenario.description}; with Table 5.4's disturbances"
    data["disturbance"] = scenario_to_dict(template)["disturbance"]
    data["seed"] = template.seed
    return Scenario.model_validate(data)


def _new_reference_scenarios(base: Scenario) -> list[Scenario]:
    """Clockwise circle, straight line and figure-eight on the thesis robot and timing."""
    data = scenario_to_dict(base)
    specs = [
        ("circle-cw",
         "Clockwise circle (omega = -1 rad/s), centre (1, 1), radius 1, from (0, 0, 0)",
         CircleReference(omega=-1.0), {"x": 0.0, "y": 0.0, "theta": 0.0}, 10.0),
        ("line", "Straight line y = 0 at 0.5 m/s, starting 0.5 m to its left, heading along it",
         LineReference(), {"x": 0.0, "y": 0.5, "theta": 0.0}, 10.0),
        ("figure-eight", "Figure-eight (Gerono, A = 2 m, omega = 0.5 rad/s, one period), "
         "from (-0.5, 0, 0)", FigureEightReference(), {"x": -0.5, "y": 0.0, "theta": 0.0}, 12.5),
    ]
    out = []
    for name, desc, ref, start, t_final in specs:
        d = dict(data, name=name, description=desc,
                 reference=ref.model_dump(mode="python"),
                 initial=dict(data.get("initial", {}), **start),
                 sim=dict(data.get("sim", {}), t_final=t_final))
        out.append(Scenario.model_validate(d))
    return out


def thesis_scenarios() -> list[Scenario]:
    """The built-in comparison: the thesis scenarios and the clockwise circle, straight line and
    figure-eight, each without and with Table 5.4's disturbances (16 scenarios)."""
    plain = [load_scenario(n) for n in THESIS_SCENARIOS]
    plain += _new_reference_scenarios(plain[0])
    template = load_scenario(_DISTURBED_BUILTIN)
    out = []
    for sc in plain:
        out.append(sc)
        out.append(template if sc.name == "thesis-circle" else _disturbed(sc, template))
    return out


def realistic_scenarios() -> list[Scenario]:
    """``ddmr compare realistic``'s scenarios: each real robot preset on the thesis circle, a
    figure-eight and a line scaled to it, and the circle with Table 5.4's disturbances scaled
    (``ddmr.config.robot_scenarios``; 12 scenarios), and the circle on a slippery and on a
    split-μ floor for the TurtleBots (4 scenarios, docs/traction.md)."""
    from ddmr.config.robot_scenarios import all_names

    return [load_scenario(name) for name in all_names()]


def resolve_scenario(source: Scenario | str, overrides: Sequence[str] = ()) -> Scenario:
    """``load_scenario(source, overrides)``, also accepting the names of the scenarios that
    ``thesis_scenarios`` builds (``circle-cw``, ``line+disturbed``, …)."""
    if (isinstance(source, str) and source != "-" and source not in builtin_names()
            and not Path(source).exists()):
        extra = {sc.name: sc for sc in thesis_scenarios()}
        if source in extra:
            return load_scenario(extra[source], overrides)
        if "/" not in source and not source.endswith(".toml"):
            raise UserError(f"unknown scenario {source!r}: not a file, and not a built-in "
                            f"({', '.join(builtin_names())}) or comparison scenario "
                            f"({', '.join(n for n in extra if n not in builtin_names())})")
    return load_scenario(source, overrides)


def unique_names(scenarios: Sequence[Scenario]) -> list[Scenario]:
    """``scenarios`` with repeated names made unique (``name#2``, ``name#3``, …)."""
    seen: dict[str, int] = {}
    out = []
    for sc in scenarios:
        n = seen.get(sc.name, 0) + 1
        seen[sc.name] = n
        out.append(sc if n == 1 else sc.model_copy(update={"name": f"{sc.name}#{n}"}))
    return out
