"""Controllers by name: laws (built-in and plug-in), presets of laws, pairings and aliases.

A controller is named ``"OUTER+INNER"`` (``"kanayama+pid"``) or by an alias (``"thesis"``).
An inner name may be a *preset*: a law with some gains fixed (``smc-sign`` is ``smc`` with
``boundary_layer = 0``). ``controller_config(name)`` returns a validated
``CascadeController`` with the declared default gains.

Plug-ins. A law written outside ddmr (``docs/extending.md``) joins the registry by
``register_controller(law)`` or through the entry-point group ``ddmr.controllers`` (the entry
point names an ``OuterLaw``/``InnerLaw``, a sequence of them, or a module with ``LAW`` or
``LAWS``), loaded on first use. It then runs by name everywhere a built-in does.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import metadata
from types import ModuleType
from typing import Any

from ddmr.errors import ScenarioError, shown
from ddmr.kernel.laws import builtin_inner_laws, builtin_outer_laws
from ddmr.kernel.laws.declaration import InnerLaw, Law, OuterLaw

__all__ = ["ENTRY_POINT_GROUP", "ALIASES", "ControllerName", "register_controller",
           "outer_laws", "inner_laws", "inner_presets", "outer_law", "inner_law",
           "available_controllers", "split_name", "resolve", "controller_config",
           "plugin_errors"]

ENTRY_POINT_GROUP = "ddmr.controllers"
ALIASES: dict[str, str] = {
    "thesis": "thesis-gftsm+gftsmc-qr",
    "thesis-literal": "thesis-gftsm+gftsmc-qr-literal",
    "fierro-lewis": "kanayama+backstepping",
    "gftsm-any": "gftsm-any+gftsmc-qr",
}
DEFAULT_OUTER = "thesis-gftsm"
DEFAULT_INNER = "gftsmc-qr"

_lock = threading.RLock()
_outer: dict[str, OuterLaw] = {}
_inner: dict[str, InnerLaw] = {}
_presets: dict[str, tuple[str, dict[str, Any]]] = {}  # preset name -> (inner law, gain values)
_loaded = False
_plugin_errors: list[str] = []


def _add(law: Law, *, replace: bool) -> None:
    if isinstance(law, OuterLaw):
        table = _outer
    elif isinstance(law, InnerLaw):
        table = _inner
    else:
        raise TypeError(f"not a law declaration: {law!r} (expected an OuterLaw or InnerLaw)")
    if not replace and law.name in table and table[law.name] is not law:
        raise ValueError(f"a {law.kind} law named {law.name!r} is already registered "
                         f"(pass replace=True to replace it)")
    if "+" in law.name or not law.name:
        raise ValueError(f"law name {law.name!r}: must be non-empty and without '+'")
    table[law.name] = law
    for preset, values in law.presets.items():
        if isinstance(law, InnerLaw):
            _presets[preset] = (law.name, dict(values))


def _laws_of(obj: Any) -> list[Law]:
    if isinstance(obj, Law):
        return [obj]
    if isinstance(obj, ModuleType):
        return _laws_of(getattr(obj, "LAWS", getattr(obj, "LAW", None)))
    if isinstance(obj, Iterable) and not isinstance(obj, (str, bytes)):
        return [law for item in obj for law in _laws_of(item)]
    raise TypeError(f"{obj!r} is not a law declaration")


def _ensure_loaded() -> None:
    global _loaded
    if _loaded:
        return
    with _lock:
        if _loaded:
            return
        for law in builtin_outer_laws() + builtin_inner_laws():
            _add(law, replace=True)
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                for law in _laws_of(ep.load()):
                    _add(law, replace=False)
            except Exception as exc:  # a broken plug-in must not break ddmr: report it
                _plugin_errors.append(f"plug-in {ep.name!r} ({ep.value}): {exc}")
        _loaded = True


def plugin_errors() -> list[str]:
    """Messages of entry-point plug-ins that failed to load (they are skipped)."""
    _ensure_loaded()
    return list(_plugin_errors)


def register_controller(*laws: Law, replace: bool = False) -> None:
    """Add outer or inner law declarations (and their presets) to the registry, so that they
    run by name (``"my-outer+pid"``) in scenarios, the CLI and the Python API."""
    _ensure_loaded()
    with _lock:
        for law in laws:
            for one in _laws_of(law):
                _add(one, replace=replace)


def outer_laws() -> dict[str, OuterLaw]:
    """Registered outer laws by name."""
    _ensure_loaded()
    return dict(_outer)


def inner_laws() -> dict[str, InnerLaw]:
    """Registered inner laws by name."""
    _ensure_loaded()
    return dict(_inner)


def inner_presets() -> dict[str, tuple[str, dict[str, Any]]]:
    """Preset inner names -> (law name, fixed gain values)."""
    _ensure_loaded()
    return dict(_presets)


def _unknown(kind: str, name: str, known: Iterable[str]) -> ScenarioError:
    return ScenarioError(f"unknown {kind} law {shown(name)}; known: {', '.join(sorted(known))}")


def outer_law(name: str) -> OuterLaw:
    """The outer law ``name`` (``UserError`` listing the known ones otherwise)."""
    laws = outer_laws()
    if name not in laws:
        raise _unknown("outer", name, laws)
    return laws[name]


def inner_law(name: str) -> InnerLaw:
    """The inner law ``name`` (a preset's law for a preset name)."""
    laws = inner_laws()
    presets = inner_presets()
    if name in presets:
        return laws[presets[name][0]]
    if name not in laws:
        raise _unknown("inner", name, list(laws) + list(presets))
    return laws[name]


@dataclass(frozen=True)
class ControllerName:
    """A resolved controller name: outer and inner law names, and the inner preset's gains."""

    outer: str
    inner: str
    inner_law: str
    inner_values: Mapping[str, Any]


def available_controllers(*, pairings: bool = True) -> list[str]:
    """Every name ``controller_config`` accepts: aliases, then (``pairings``) every
    ``OUTER+INNER`` combination, presets included."""
    names = list(ALIASES)
    if pairings:
        inner = list(inner_laws()) + list(inner_presets())
        names += [f"{o}+{i}" for o in outer_laws() for i in inner]
    return names


def split_name(name: str) -> tuple[str, str]:
    """(outer, inner) names of controller ``name`` (alias resolved); ``UserError`` if unknown."""
    resolved = resolve(name)
    return resolved.outer, resolved.inner


def resolve(name: str) -> ControllerName:
    """The laws behind a controller name (``UserError`` naming what exists otherwise)."""
    full = ALIASES.get(name, name)
    outer, sep, inner = full.partition("+")
    known_inner = list(inner_laws()) + list(inner_presets())
    if not sep or outer not in outer_laws() or inner not in known_inner:
        raise ScenarioError(
            f"unknown controller {shown(name)}: use OUTER+INNER with OUTER in "
            f"{sorted(outer_laws())} and INNER in {sorted(known_inner)}, or an alias in "
            f"{sorted(ALIASES)}")
    preset = inner_presets().get(inner)
    return ControllerName(outer=outer, inner=inner,
                          inner_law=preset[0] if preset else inner,
                          inner_values=preset[1] if preset else {})


def controller_config(name: str, *, torque_limit: float = math.inf, **cascade_options: Any):
    """A validated ``CascadeController`` for ``name`` with default gains (a preset's gains
    applied); ``torque_limit`` [N m] and other ``CascadeController`` fields (``guard_floor``,
    ``derivative_filter``, ``model``) pass through."""
    from ddmr.config.schema import CascadeController

    resolved = resolve(name)
    inner: dict[str, Any] = {"law": resolved.inner_law}
    for dotted, value in resolved.inner_values.items():
        node = inner
        *head, last = dotted.split(".")
        for part in head:
            node = node.setdefault(part, {})
        node[last] = value
    return CascadeController.model_validate({
        "outer": {"law": resolved.outer}, "inner": inner, "torque_limit": torque_limit,
        **cascade_options})
