"""Scenario files: TOML text -> dict -> ``--set`` overrides -> validated ``Scenario``.

Every failure raises ``ScenarioError`` with one line naming what is wrong: the dotted path of
the field, the TOML line, the missing file or the unknown built-in.
"""

from __future__ import annotations

import sys
import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any, get_args

import tomli_w
from pydantic import ValidationError

from ddmr.errors import ScenarioError
from ddmr.config.schema import Scenario

__all__ = ["builtin_names", "builtin_description", "load_scenario", "load_scenario_text",
           "parse_override", "parse_literal", "apply_overrides", "scenario_to_toml", "scenario_to_dict",
           "set_dotted", "deep_copy", "describe_validation_error", "override_list",
           "override_scenario"]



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
    key, sep, raw = item.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not key or any(not p.strip() for p in parts):
        raise ScenarioError(f"--set {item!r}: expected dotted.key=value, e.g. robot.r=0.06")
    return [p.strip() for p in parts], parse_literal(raw)


def parse_literal(raw: str) -> Any:
    """A TOML literal (``1e-3``, ``true``, ``"text"``, ``[1, 2]``, ``inf``) as its value, or
    else the stripped text itself as a bare string."""
    raw = raw.strip()
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def set_dotted(data: dict[str, Any], path: list[str], value: Any, label: str) -> None:
    """Set ``data[path[0]][path[1]]… = value`` in place, creating tables on the way; ``label``
    names the override in the error raised when a prefix of the path is a value."""
    node = data
    for depth, part in enumerate(path[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif not isinstance(child, dict):
            where = ".".join(path[:depth + 1])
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
        set_dotted(out, path, value, f"--set {item!r}")
    return out


def deep_copy(data: Any) -> Any:
    """A copy of nested dicts and lists (the leaves are immutable TOML values)."""
    if isinstance(data, Mapping):
        return {k: deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [deep_copy(v) for v in data]
    return data


# ---------------------------------------------------------------------------------------------
# validation errors -> one line

def _field_path(loc: tuple, data: Any) -> str:
    """Dotted path of a pydantic error location, without discriminated-union tags."""
    parts: list[str] = []
    node = data
    for i, item in enumerate(loc):
        if isinstance(node, Mapping):
            if item in node:
                node = node[item]
            elif i < len(loc) - 1:
                continue  # a union tag ("cascade"): pydantic inserts it, users never write it
            else:
                node = None
        elif isinstance(node, list) and isinstance(item, int) and 0 <= item < len(node):
            node = node[item]
        else:
            node = None
        parts.append(str(item))
    return ".".join(parts) or "scenario"


def _union_tags(loc: tuple) -> str:
    """The accepted ``type`` values of a top-level discriminated union such as ``controller``."""
    field = Scenario.model_fields.get(str(loc[0])) if len(loc) == 1 else None
    if field is None:
        return ""
    members = get_args(field.annotation) or (field.annotation,)  # a one-member union collapses
    tags = [m.model_fields["type"].default for m in members if hasattr(m, "model_fields")]
    return ", ".join(repr(t) for t in tags)


def _message(err: dict) -> str:
    kind = err["type"]
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "missing":
        return "required field is missing"
    if kind == "union_tag_not_found":
        tags = _union_tags(err["loc"])
        return "needs a type" + (f" (one of {tags})" if tags else "")
    if kind == "union_tag_invalid":
        ctx = err.get("ctx", {})
        given = err.get("input")
        key = next((k for k, v in given.items() if v == ctx.get("tag")), "type") if isinstance(
            given, Mapping) else "type"
        return f"unknown {key} {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    given = err.get("input")
    if "got " not in msg and not isinstance(given, Mapping):  # a whole table speaks for itself
        shown = repr(given)
        msg = f"{msg}, got {shown if len(shown) <= 60 else shown[:57] + '...'}"
    return msg[:1].lower() + msg[1:]


def describe_validation_error(exc: ValidationError, data: Any, origin: str) -> str:
    errors = exc.errors()
    lines = [f"{_field_path(e['loc'], data)}: {_message(e)}" for e in errors]
    head = f"{origin}: " if origin else ""
    return head + "; ".join(lines)


# ---------------------------------------------------------------------------------------------
# loading

def _parse_toml(text: str, origin: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # tomllib's message already ends "(at line N, column M)"
        raise ScenarioError(f"{origin}: invalid TOML: {exc}") from None


def _validate(data: dict[str, Any], origin: str) -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(describe_validation_error(exc, data, origin)) from None


def load_scenario_text(text: str, overrides: str | Iterable[str] = (), *, origin: str = "<text>",
                       default_name: str | None = None) -> Scenario:
    """Validate the TOML scenario ``text`` after applying ``--set`` style ``overrides``.

    ``origin`` prefixes error messages (a file name); ``default_name`` fills ``name`` when the
    text has none.
    """
    data = _parse_toml(text, origin)
    if default_name is not None:
        data.setdefault("name", default_name)
    return _validate(apply_overrides(data, overrides), origin)


def load_scenario(source: str | Path | Scenario,
                  overrides: str | Iterable[str] = ()) -> Scenario:
    """A validated scenario from a built-in name, a TOML file path, or ``"-"`` (stdin).

    A file without a ``name`` is named after its stem. ``overrides`` (one ``dotted.key=value``
    string or a list of them) are applied before validation. Raises ``ScenarioError`` (a ``UserError``).
    """
    overrides = override_list(overrides)
    if isinstance(source, Scenario):
        if not overrides:
            return source
        return _validate(apply_overrides(scenario_to_dict(source), overrides), source.name)
    if isinstance(source, str) and source == "-":
        return load_scenario_text(sys.stdin.read(), overrides, origin="<stdin>")
    if isinstance(source, str) and source in builtin_names():
        return load_scenario_text(_builtin_text(source), overrides, origin=source,
                                  default_name=source)
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"{path}: cannot read: {exc}") from None
        return load_scenario_text(text, overrides, origin=str(path), default_name=path.stem)
    if path.exists():
        raise ScenarioError(f"{path}: not a file")
    if isinstance(source, Path) or "/" in str(source) or str(source).endswith(".toml"):
        raise ScenarioError(f"{path}: no such file")
    raise ScenarioError(f"unknown scenario {str(source)!r}: not a file, and not a built-in "
                        f"({', '.join(builtin_names())})")


def override_scenario(scenario: Scenario, overrides: str | Iterable[str] = (),
                      fields: Mapping[str, Any] | None = None) -> Scenario:
    """A validated copy of ``scenario`` with whole top-level ``fields`` replaced (models or
    plain data) and then ``overrides`` applied (``Scenario.with_overrides``)."""
    data = scenario_to_dict(scenario)
    for key, value in (fields or {}).items():
        if key not in Scenario.model_fields:
            raise ScenarioError(f"{key}: not a scenario field (one of "
                                f"{', '.join(Scenario.model_fields)})")
        data[key] = (value.model_dump(mode="python", exclude_none=True)
                     if hasattr(value, "model_dump") else value)
    return _validate(apply_overrides(data, overrides), scenario.name)


# ---------------------------------------------------------------------------------------------
# writing back

def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The fully resolved scenario as plain data (None fields left out)."""
    return scenario.model_dump(mode="python", exclude_none=True)


def scenario_to_toml(scenario: Scenario) -> str:
    """The fully resolved scenario as TOML that ``load_scenario_text`` reads back to an equal
    scenario (``inf`` is valid TOML)."""
    return tomli_w.dumps(scenario_to_dict(scenario))


