"""Variations of a scenario: dotted-key overrides applied and validated, fast.

A *variation* is a dict of dotted keys (``{"initial.x": 0.3, "robot.m_c": 7.2}``, plus an
optional ``"seed"``: an int or a ``numpy.random.SeedSequence``). ``scenario_for`` applies one
to a scenario and validates the result exactly as loading the overridden file would; when the
overrides touch only sections that no scenario-level rule reads, only those sections are
validated again (a sweep validates thousands of variations).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from pydantic import ValidationError

from ddmr.config.loader import deep_copy, set_dotted
from ddmr.config.messages import describe_validation_error
from ddmr.config.numbers import validate_seed
from ddmr.config.schema import Scenario, check_held_samples
from ddmr.errors import ScenarioError, shown

__all__ = ["scenario_for", "split_seed"]


def _set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".") if isinstance(key, str) else []
    if not parts or any(not p for p in parts):
        raise ScenarioError(f"variation key {shown(key)}: expected a dotted key such as "
                            f"initial.x")
    set_dotted(data, parts, value, f"variation key {shown(key)}")


def split_seed(variation: Mapping[str, Any]) -> tuple[dict[str, Any], Any]:
    """(overrides without "seed", the seed: None, an int, or a fresh copy of a SeedSequence)."""
    overrides = {k: v for k, v in variation.items() if k != "seed"}
    seed = variation.get("seed")
    if isinstance(seed, np.random.SeedSequence):
        # a fresh copy: ``SeedSequence.spawn`` (used by the disturbance) counts its children, so
        # reusing the caller's object would give a second batch different streams
        return overrides, np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key,
                                                 pool_size=seed.pool_size)
    if seed is None:
        return overrides, seed
    return overrides, validate_seed(seed, "variation seed")


# Scenario-level validators read only these top-level fields (and ``_held_samples`` the
# disturbance, checked below by ``check_held_samples``); an override confined to other sections
# can be validated section by section (every field and sub-model validator still runs)
_WHOLE_SCENARIO_FIELDS = frozenset({"name", "reference", "sim"})
_KNOWN_SCENARIO_VALIDATORS = frozenset({"_reference_feasible", "_held_samples"})
_section_adapters: dict[str, Any] = {}


def _sectionwise_ok() -> bool:
    decorators = Scenario.__pydantic_decorators__
    return (set(decorators.model_validators) <= _KNOWN_SCENARIO_VALIDATORS
            and not decorators.field_validators)


def _section_adapter(name: str):
    if name not in _section_adapters:
        from typing import Annotated

        from pydantic import TypeAdapter

        info = Scenario.model_fields[name]
        _section_adapters[name] = TypeAdapter(Annotated[info.annotation, info])
    return _section_adapters[name]


def _full_validate(scenario: Scenario, overrides: Mapping[str, Any],
                   base: dict[str, Any]) -> Scenario:
    data = deep_copy(base)
    for key, value in overrides.items():
        _set_dotted(data, key, value)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(describe_validation_error(exc, data, shown(scenario.name))
                            ) from None


def scenario_for(scenario: Scenario, overrides: Mapping[str, Any],
                 base: dict[str, Any] | None = None) -> Scenario:
    """``scenario`` with dotted-key ``overrides`` applied and validated (``ScenarioError`` on a
    bad key or value). ``base`` is ``scenario.model_dump()`` when the caller already has it.

    Equal to validating the whole overridden dict; when the overrides touch only sections that
    no scenario-level validator reads (robot, initial, controller, disturbance, …), only those
    sections are re-validated (the reference feasibility check costs ~1 ms per scenario).
    """
    if not overrides:
        return scenario
    if base is None:
        base = scenario.model_dump(mode="python")
    sections: dict[str, dict[str, Any]] = {}
    for key in overrides:
        head, _, rest = key.partition(".")
        if (not rest or head in _WHOLE_SCENARIO_FIELDS or head not in Scenario.model_fields
                or not isinstance(base.get(head), dict)):
            return _full_validate(scenario, overrides, base)
        sections.setdefault(head, {})[rest] = overrides[key]
    if not _sectionwise_ok():
        return _full_validate(scenario, overrides, base)
    updates = {}
    for head, items in sections.items():
        data = deep_copy(base[head])
        try:
            for rest, value in items.items():
                _set_dotted(data, rest, value)
            updates[head] = _section_adapter(head).validate_python(data)
            if head == "disturbance":
                check_held_samples(scenario.sim, updates[head])
        except (ValidationError, ScenarioError, ValueError):
            return _full_validate(scenario, overrides, base)  # for its error message
    return scenario.model_copy(update=updates)
