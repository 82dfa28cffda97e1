"""A pydantic ``ValidationError`` of a scenario as one line naming each dotted field.

Discriminated-union tags that pydantic puts in error locations (``controller.cascade.inner``)
are left out, since users never write them; keys and values from the input are echoed escaped
and cut short (``ddmr.errors.shown``).
"""

from __future__ import annotations

import re
import typing
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

from pydantic import ValidationError

from ddmr.config.schema import Scenario
from ddmr.errors import shown

__all__ = ["describe_validation_error", "field_path", "MAX_ERRORS_SHOWN"]

MAX_ERRORS_SHOWN = 8  # problems listed on the one line; the rest are counted
_PLAIN_KEY = re.compile(r"[A-Za-z0-9_+-]{1,60}")


def _members(annotation: Any) -> list[type]:
    """The models of a (possibly Annotated) union annotation."""
    out = []
    for arg in typing.get_args(annotation) or (annotation,):
        if typing.get_origin(arg) is typing.Annotated:
            arg = typing.get_args(arg)[0]
        if isinstance(arg, type) and "type" in getattr(arg, "model_fields", {}):
            out.append(arg)
    return out


@lru_cache(maxsize=1)
def _union_tags() -> dict[str, tuple[str, ...]]:
    """Top-level field -> the ``type`` tags of its discriminated union (controller, reference)."""
    tags = {}
    for name, info in Scenario.model_fields.items():
        members = _members(info.annotation)
        if members:
            tags[name] = tuple(m.model_fields["type"].default for m in members)
    return tags


def _part(item: Any) -> str:
    text = str(item)
    return text if _PLAIN_KEY.fullmatch(text) else shown(text)


def field_path(loc: tuple) -> str:
    """Dotted path of a pydantic error location, union tags left out, odd keys escaped.

    Pydantic inserts a member's tag right after the union's field (``("reference", "circle",
    "radius")``) for every error inside that member, and none for errors of the union itself."""
    parts = list(loc)
    if len(parts) >= 2 and parts[1] in _union_tags().get(str(parts[0]), ()):
        del parts[1]
    return ".".join(_part(p) for p in parts) or "scenario"


def _message(err: dict) -> str:
    kind = err["type"]
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "missing":
        return "required field is missing"
    if kind == "union_tag_not_found":
        tags = _union_tags().get(str(err["loc"][0]), ()) if len(err["loc"]) == 1 else ()
        return "needs a type" + (f" (one of {', '.join(map(repr, tags))})" if tags else "")
    if kind == "union_tag_invalid":
        ctx = err.get("ctx", {})
        given = err.get("input")
        key = next((k for k, v in given.items() if v == ctx.get("tag")), "type") if isinstance(
            given, Mapping) else "type"
        return f"unknown {_part(key)} {shown(ctx.get('tag'))}; expected one of " \
               f"{ctx.get('expected_tags')}"
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    given = err.get("input")
    if "got " not in msg and not isinstance(given, Mapping):  # a whole table speaks for itself
        msg = f"{msg}, got {shown(given)}"
    return msg[:1].lower() + msg[1:]


def describe_validation_error(exc: ValidationError, data: Any = None, origin: str = "") -> str:
    """One line: ``origin: path: problem; path: problem…`` (``data``, the validated input, is
    accepted for compatibility and not needed)."""
    errors = exc.errors()
    # a scenario-wide rule (empty location) names its fields in its own message
    lines = [f"{field_path(e['loc'])}: {_message(e)}" if e["loc"] else _message(e)
             for e in errors[:MAX_ERRORS_SHOWN]]
    if len(errors) > MAX_ERRORS_SHOWN:
        lines.append(f"and {len(errors) - MAX_ERRORS_SHOWN} more problems")
    head = f"{origin}: " if origin else ""
    return " ".join((head + "; ".join(lines)).splitlines())
