"""Robot presets in a scenario: ``[robot] preset = "turtlebot3-burger"`` (docs/robots.md).

A preset gives the robot's parameters and, for a real robot, what bounds it: its motors and
drivers (``[actuators]``), its drive limits (``[limits]``) and the cascade's torque limit (its
stall torque). The values come from ``ddmr.config.robot_data``, each cited, derived or
estimated. Whatever a scenario writes itself wins: the preset only fills what is left out.
Setting ``robot.preset`` with ``--set`` (or ``Scenario.with_overrides``) starts the robot, its
``[actuators]``, its ``[limits]`` and the torque limit afresh from the preset; later overrides
apply on top.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ddmr.config.robot_data import CASTERS, META, PRESETS, values

__all__ = ["PRESET_NAMES", "preset_tables", "robot_values", "expand_preset", "reset_for_preset",
           "describe_presets"]

PRESET_NAMES = tuple(PRESETS)


def robot_values(name: str) -> dict[str, float]:
    """The ``RobotParams`` fields of preset ``name``."""
    return values(PRESETS[name]["robot"])


def preset_tables(name: str) -> dict[str, Any]:
    """Preset ``name`` as scenario data: ``robot``, and where the robot has them ``actuators``
    (``motor``, ``driver``), ``limits``, the controller's ``torque_limit`` [N m] and the
    contact geometry a ``[traction]`` table takes (``traction``: caster_x, com_height [m])."""
    data = PRESETS[name]
    out: dict[str, Any] = {"robot": robot_values(name)}
    if data.get("motor"):
        out["actuators"] = {"motor": values(data["motor"]), "driver": values(data["driver"])}
    if data.get("limits"):
        out["limits"] = values(data["limits"])
    if name in CASTERS:  # the contact's geometry, used by a [traction] table
        out["traction"] = values(CASTERS[name])
    torque = data.get("controller", {}).get("torque_limit")
    if torque is not None:
        out["torque_limit"] = torque.value
    return out


def _merged(base: Mapping[str, Any], top: Any) -> Any:
    """``top`` over ``base``, table by table (``top`` wins; a non-table ``top`` replaces)."""
    if not isinstance(top, Mapping):
        return top
    out = dict(base)
    for key, value in top.items():
        out[key] = _merged(base[key], value) if isinstance(base.get(key), Mapping) else value
    return out


def _preset_name(data: Mapping[str, Any]) -> str | None:
    robot = data.get("robot")
    name = robot.get("preset") if isinstance(robot, Mapping) else None
    return name if isinstance(name, str) and name in PRESETS else None


def expand_preset(data: Any) -> Any:
    """Scenario data with its robot preset's tables filled in under what it writes itself
    (unknown or absent presets: unchanged; the ``preset`` field's validator names them)."""
    if not isinstance(data, Mapping):
        return data
    name = _preset_name(data)
    if name is None:
        return data
    tables = preset_tables(name)
    out = dict(data)
    out["robot"] = {**tables["robot"], **data["robot"]}
    for key in ("actuators", "limits"):
        if key in tables:
            out[key] = _merged(tables[key], data.get(key) or {})
    if "traction" in tables and isinstance(data.get("traction"), Mapping):  # slip is asked for
        out["traction"] = {**tables["traction"], **data["traction"]}
    ctrl = data.get("controller")
    if ("torque_limit" in tables and isinstance(ctrl, Mapping)
            and ctrl.get("type") == "cascade" and "torque_limit" not in ctrl):
        out["controller"] = {**ctrl, "torque_limit": tables["torque_limit"]}
    return out


def reset_for_preset(data: dict[str, Any]) -> None:
    """Before ``robot.preset`` is set by an override: drop what the preset provides (the robot's
    fields, ``actuators``, ``limits``, the cascade's ``torque_limit``) so that it fills them."""
    data["robot"] = {}
    data.pop("actuators", None)
    data.pop("limits", None)
    ctrl = data.get("controller")
    if isinstance(ctrl, dict):
        ctrl.pop("torque_limit", None)


def describe_presets() -> str:
    """One line per preset: its name and description."""
    return "\n".join(f"{name}: {META.get(name, {}).get('description', '')}"
                     for name in PRESET_NAMES)
