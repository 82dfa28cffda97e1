"""Scenario files: TOML text -> dict -> ``--set`` overrides -> validated ``Scenario``.

Every failure raises ``ScenarioError`` with one line naming what is wrong: the dotted path of
the field, the TOML line, the missing file or the unknown built-in, or the input limit
(``ddmr.config.limits``: size, nesting, key length) that the text exceeds.
"""

from __future__ import annotations

import math
import sys
import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import ValidationError

from ddmr.config.limits import (MAX_KEY_LENGTH, MAX_NESTING, MAX_OVERRIDE_LENGTH, check_size,
                                check_text, check_tree, read_limited)
from ddmr.config.messages import describe_validation_error, field_path
from ddmr.config.presets import reset_for_preset
from ddmr.config.schema import Scenario
from ddmr.errors import ScenarioError, shown

__all__ = ["builtin_names", "builtin_description", "load_scenario", "load_scenario_text",
           "parse_override", "parse_literal", "apply_overrides", "scenario_to_toml",
           "scenario_to_dict", "set_dotted", "deep_copy", "describe_validation_error",
           "override_list", "override_scenario", "with_controller"]


def _builtin_dir():
    return resources.files("ddmr.config").joinpath("builtin")


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with ddmr, sorted."""
    return sorted(p.name[:-5] for p in _builtin_dir().iterdir() if p.name.endswith(".toml"))


def _builtin_text(name: str) -> str:
    return _builtin_dir().joinpath(f"{name}.toml").read_text(encoding="utf-8")


def builtin_description(name: str) -> str:
    """The one-line ``description`` of built-in scenario ``name``."""
    return str(tomllib.loads(_builtin_text(name)).get("description", ""))


# ---------------------------------------------------------------------------------------------
# --set overrides

def parse_override(item: str) -> tuple[list[str], Any]:
    """``"a.b.c=value"`` -> (["a", "b", "c"], value); value is a TOML literal (``1e-3``,
    ``true``, ``"text"``, ``[1, 2]``, ``inf``) or else taken as a bare string."""
    label = f"--set {shown(item)}"
    if len(item) > MAX_OVERRIDE_LENGTH:
        head = item.partition("=")[0].strip()
        raise ScenarioError(f"--set {shown(head)}=…: longer than {MAX_OVERRIDE_LENGTH} "
                            f"characters")
    check_size(item, label)  # lone surrogates (undecodable bytes in argv) are refused
    key, sep, raw = item.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not key or any(not p.strip() for p in parts):
        raise ScenarioError(f"{label}: expected dotted.key=value, e.g. robot.r=0.06")
    if len(parts) > MAX_NESTING or any(len(p.strip()) > MAX_KEY_LENGTH for p in parts):
        raise ScenarioError(f"{label}: a key of at most {MAX_NESTING} parts of at most "
                            f"{MAX_KEY_LENGTH} characters is expected")
    return [p.strip() for p in parts], parse_literal(raw, label)


def parse_literal(raw: str, label: str = "value") -> Any:
    """A TOML literal (``1e-3``, ``true``, ``"text"``, ``[1, 2]``, ``inf``) as its value, or
    else the stripped text itself as a bare string. ``label`` names the literal in errors
    (nesting beyond ``MAX_NESTING``, an integer of more than 4,300 digits)."""
    raw = raw.strip()
    text = check_text(f"v = {raw}", label)
    try:
        return tomllib.loads(text)["v"]
    except tomllib.TOMLDecodeError:
        return raw
    except ValueError as exc:  # Python refuses to convert integers of over 4,300 digits
        raise ScenarioError(f"{label}: {_first_sentence(exc)}") from None


def _first_sentence(exc: Exception) -> str:
    return str(exc).split(";")[0].splitlines()[0] if str(exc) else type(exc).__name__


def set_dotted(data: dict[str, Any], path: list[str], value: Any, label: str) -> None:
    """Set ``data[path[0]][path[1]]… = value`` in place, creating tables on the way; ``label``
    names the override in the error raised when a prefix of the path is a value."""
    node = data
    for depth, part in enumerate(path[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif not isinstance(child, dict):
            where = field_path(tuple(path[:depth + 1]))
            raise ScenarioError(f"{label}: {where} is a value, not a table")
        node = child
    node[path[-1]] = value


def override_list(overrides: str | Iterable[str] | None) -> list[str]:
    """``overrides`` as a list: one ``dotted.key=value`` string, an iterable of them, or None
    (a lone string is one override, not its characters)."""
    if overrides is None:
        return []
    items = [overrides] if isinstance(overrides, str) else list(overrides)
    for item in items:
        if not isinstance(item, str):
            raise ScenarioError(f"override {item!r}: expected a 'dotted.key=value' string")
    return items


def apply_overrides(data: dict[str, Any], overrides: str | Iterable[str]) -> dict[str, Any]:
    """A copy of the scenario dict ``data`` with each ``dotted.key=value`` override applied."""
    out = deep_copy(data)
    for item in override_list(overrides):
        path, value = parse_override(item)
        if tuple(path) == ("robot", "preset"):  # a new robot: start from its preset
            reset_for_preset(out)
        set_dotted(out, path, value, f"--set {shown(item)}")
    return out


def deep_copy(data: Any) -> Any:
    """A copy of nested dicts and lists (the leaves are immutable TOML values); the depth is
    bounded by ``check_tree`` before any scenario data gets here."""
    if isinstance(data, Mapping):
        return {k: deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [deep_copy(v) for v in data]
    return data


# ---------------------------------------------------------------------------------------------
# loading

def _parse_toml(text: str, origin: str) -> dict[str, Any]:
    text = check_text(text, origin)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # tomllib's message already ends "(at line N, column M)"
        raise ScenarioError(f"{origin}: invalid TOML: {exc}") from None
    except ValueError as exc:  # an integer of over 4,300 digits
        raise ScenarioError(f"{origin}: invalid TOML: {_first_sentence(exc)}") from None
    check_tree(data, origin)
    return data


def _validate(data: dict[str, Any], origin: str) -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(describe_validation_error(exc, data, origin)) from None


def load_scenario_text(text: str, overrides: str | Iterable[str] = (), *, origin: str = "<text>",
                       default_name: str | None = None) -> Scenario:
    """Validate the TOML scenario ``text`` after applying ``--set`` style ``overrides``.

    ``origin`` prefixes error messages (a file name); ``default_name`` fills ``name`` when the
    text has none. The text is checked against ``ddmr.config.limits`` before it is parsed.
    """
    data = _parse_toml(text, origin)
    if default_name is not None:
        data.setdefault("name", default_name)
    return _validate(apply_overrides(data, overrides), origin)


def _not_empty(text: str, origin: str, hint: str = "") -> str:
    if not text.strip():
        raise ScenarioError(f"{origin}: empty input, expected a TOML scenario{hint}")
    return text


def _read_file(path: Path, origin: str) -> str:
    try:
        with path.open("rb") as stream:
            return _not_empty(read_limited(stream, origin), origin)
    except OSError as exc:
        raise ScenarioError(f"{origin}: cannot read: {exc.strerror or exc}") from None


def load_scenario(source: str | Path | Scenario,
                  overrides: str | Iterable[str] = ()) -> Scenario:
    """A validated scenario from a built-in name, a TOML file path, or ``"-"`` (stdin).

    A file without a ``name`` is named after its stem. ``overrides`` (one ``dotted.key=value``
    string or a list of them) are applied before validation. Empty stdin or an empty file is an
    error (``ddmr show typo | ddmr run -`` must not run the defaults). Raises ``ScenarioError``
    (a ``UserError``).
    """
    overrides = override_list(overrides)
    if isinstance(source, Scenario):
        if not overrides:
            return source
        return _validate(apply_overrides(scenario_to_dict(source), overrides), source.name)
    if isinstance(source, str) and source == "-":
        text = read_limited(sys.stdin, "<stdin>")
        _not_empty(text, "<stdin>", " (did the command before the pipe fail?)")
        return load_scenario_text(text, overrides, origin="<stdin>")
    if isinstance(source, str) and source in builtin_names():
        return load_scenario_text(_builtin_text(source), overrides, origin=source,
                                  default_name=source)
    path = Path(source)
    origin = _part(str(path))
    try:
        is_file, exists = path.is_file(), path.exists()
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte
        raise ScenarioError(f"{origin}: cannot read: {getattr(exc, 'strerror', None) or exc}"
                            ) from None
    if is_file:
        text = _read_file(path, origin)
        return load_scenario_text(text, overrides, origin=origin, default_name=path.stem)
    if exists:
        raise ScenarioError(f"{origin}: not a file")
    if isinstance(source, Path) or "/" in str(source) or str(source).endswith(".toml"):
        raise ScenarioError(f"{origin}: no such file")
    raise ScenarioError(f"unknown scenario {shown(str(source))}: not a file, and not a built-in "
                        f"({', '.join(builtin_names())})")


def override_scenario(scenario: Scenario, overrides: str | Iterable[str] = (),
                      fields: Mapping[str, Any] | None = None) -> Scenario:
    """A validated copy of ``scenario`` with whole top-level ``fields`` replaced (models or
    plain data) and then ``overrides`` applied (``Scenario.with_overrides``)."""
    data = scenario_to_dict(scenario)
    for key, value in (fields or {}).items():
        if key not in Scenario.model_fields:
            raise ScenarioError(f"{_part(str(key))}: not a scenario field (one of "
                                f"{', '.join(Scenario.model_fields)})")
        data[key] = (value.model_dump(mode="python", exclude_none=True)
                     if hasattr(value, "model_dump") else value)
    return _validate(apply_overrides(data, overrides), scenario.name)


def _part(text: str) -> str:
    """``text`` as is when printable and short, else escaped and cut (``shown``)."""
    return text if text.isprintable() and len(text) <= 200 else shown(text, 200)


# ---------------------------------------------------------------------------------------------
# writing back

def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The fully resolved scenario as plain data (None fields left out)."""
    return scenario.model_dump(mode="python", exclude_none=True)


def with_controller(scenario: Scenario, controller: Any) -> Scenario:
    """``scenario`` with its ``[controller]`` replaced by ``controller``, keeping the scenario's
    ``torque_limit`` (when finite) and ``model`` (when set)."""
    old = scenario.controller
    update: dict[str, Any] = {}
    limit = getattr(old, "torque_limit", math.inf)
    if math.isfinite(limit) and "torque_limit" in type(controller).model_fields:
        update["torque_limit"] = limit
    if getattr(old, "model", None) is not None and "model" in type(controller).model_fields:
        update["model"] = old.model
    ctrl = controller.model_copy(update=update) if update else controller
    data = scenario_to_dict(scenario)
    data["controller"] = ctrl.model_dump(mode="python", exclude_none=True)
    return Scenario.model_validate(data)


def scenario_to_toml(scenario: Scenario) -> str:
    """The fully resolved scenario as TOML that ``load_scenario_text`` reads back to an equal
    scenario (``inf`` is valid TOML)."""
    return tomli_w.dumps(scenario_to_dict(scenario))


