"""The pydantic model of a law's table (``[controller.outer]``, ``[controller.inner]``),
generated from the law's declaration (``ddmr.kernel.laws.declaration``).

Each declared gain becomes a field with its default and valid range (within a magnitude of
``GAIN_LIMIT``; numbers strictly numbers, ``ddmr.config.numbers``); dotted names
(``surface.alpha``) become nested tables. Integers must be integers (with the declared parity),
choices one of their names. The law's own cross-field rule (``Law.check``) runs last. The model
knows how to hand its values to the kernel (``kernel_gains``).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, create_model, field_validator, model_validator

from ddmr.config.numbers import GAIN_LIMIT, INTEGER_GAIN_LIMIT, integer, real
from ddmr.kernel.laws.declaration import Gain, Law

__all__ = ["LawConfig", "law_model", "kernel_gains", "gain_values", "gains_table",
           "write_gains_tables"]


class LawConfig(BaseModel):
    """Base class of every generated law model (and of its nested groups).

    A law's model is made at run time, so it pickles by value: its law's kind and name and its
    values, validated again by the model of that law in the unpickling process (which must know
    the law: built-ins and entry-point plug-ins always do)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    def __reduce__(self):
        law = getattr(self, "law", None)
        if law is None:
            raise TypeError("a law's gain group pickles with its law's table, not alone")
        return (_rebuild, (self._law_kind, law, self.model_dump(mode="python")))


def _rebuild(kind: str, name: str, values: dict) -> LawConfig:
    from ddmr.config import registry

    law = registry.outer_law(name) if kind == "outer" else registry.inner_law(name)
    return law_model(law).model_validate(values)


def _field(gain: Gain) -> tuple[Any, Any]:
    """The field of ``gain``: its declared bounds, within ±``GAIN_LIMIT`` (±
    ``INTEGER_GAIN_LIMIT`` for an integer) whatever the declaration says, so that every gain
    converts to a finite float64 (``kernel_gains``)."""
    if gain.choices:
        return Literal[gain.choices], gain.default  # type: ignore[valid-type]
    limit = INTEGER_GAIN_LIMIT if gain.integer is not None else GAIN_LIMIT
    constraints: dict[str, Any] = {}
    if gain.low > -limit:
        constraints["gt" if gain.low_open else "ge"] = gain.low
    else:
        constraints["ge"] = -limit
    if gain.high < limit:
        constraints["lt" if gain.high_open else "le"] = gain.high
    else:
        constraints["le"] = limit
    if gain.integer is not None:
        return Annotated[integer(**constraints), Field(description=gain.doc)], gain.default
    return Annotated[real(**constraints), Field(description=gain.doc)], gain.default


def _parity_validator(names_rules: dict[str, tuple[str, bool]]):
    def check(cls, value, info):
        rule, positive = names_rules[info.field_name]
        if (rule == "even" and value % 2) or (rule == "odd" and value % 2 == 0):
            raise ValueError(f"must be a {'positive ' if positive else ''}{rule} integer, "
                             f"got {value}")
        return value
    return check


def _group_model(name: str, gains: list[tuple[str, Gain]]) -> type[LawConfig]:
    """A (nested) model for gains given as (local name, gain); local names may be dotted."""
    fields: dict[str, Any] = {}
    groups: dict[str, list[tuple[str, Gain]]] = {}
    parity = {}
    for local, gain in gains:
        head, dot, rest = local.partition(".")
        if dot:
            groups.setdefault(head, []).append((rest, gain))
        else:
            fields[local] = _field(gain)
            if gain.integer in ("even", "odd"):
                parity[local] = (gain.integer, gain.low == 0.0 and gain.low_open)
    for head, members in groups.items():
        sub = _group_model(f"{name}_{head}", members)
        fields[head] = (sub, sub())
    validators = {}
    if parity:
        validators["_parity"] = field_validator(*parity)(_parity_validator(parity))
    return create_model(name, __base__=LawConfig, __validators__=validators, **fields)


@lru_cache(maxsize=None)
def _law_model(law: Law) -> type[LawConfig]:
    title = "".join(part.capitalize() for part in law.name.replace("+", "-").split("-"))
    base = _group_model(f"{title}{law.kind.capitalize()}Law", [(g.name, g) for g in law.gains])

    def check(self):
        if law.check is not None:
            message = law.check(gain_values(law, self))
            if message:
                raise ValueError(message)
        return self

    model = create_model(
        base.__name__, __base__=base, __doc__=f"{law.title} ({law.kind} law {law.name!r}).",
        __validators__={"_law_check": model_validator(mode="after")(check)},
        law=(Literal[law.name], law.name))  # type: ignore[valid-type]
    model._law_kind = law.kind
    return model


def law_model(law: Law) -> type[LawConfig]:
    """The pydantic model that validates ``law``'s table (cached per law object)."""
    return _law_model(law)


def _lookup(config: Any, dotted: str) -> Any:
    value = config
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def gain_values(law: Law, config: Any) -> dict[str, Any]:
    """Gain name (dotted) -> the validated value, for every declared gain."""
    return {g.name: _lookup(config, g.name) for g in law.gains}


def kernel_gains(law: Law, config: Any) -> np.ndarray:
    """The gains as the kernel's float vector, in declaration order."""
    return np.array([g.kernel_value(_lookup(config, g.name)) for g in law.gains],
                    dtype=np.float64)


def gains_table(law: Law) -> str:
    """The Markdown table of ``law``'s gains (name, unit, default, valid range, tuning range,
    meaning), as docs/controllers.md shows it (``tests/test_docs.py`` keeps the docs in step)."""
    lines = ["| gain | unit | default | valid | search (scale) | meaning |",
             "|---|---|---|---|---|---|"]
    for g in law.gains:
        search = "" if g.search is None else f"{g.search[0]:g} … {g.search[1]:g} ({g.scale})"
        default = repr(g.default) if isinstance(g.default, str) else f"{g.default:g}"
        cells = (f"`{g.name}`", g.unit or "—", default, g.bounds_text(), search or "—", g.doc)
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def write_gains_tables(text: str, laws: dict[str, Law]) -> str:
    """``text`` with every block between ``<!-- gains: KIND/NAME -->`` and
    ``<!-- /gains -->`` replaced by the current table of that law."""
    import re

    def table(match: re.Match) -> str:
        law = laws[match.group(1)]
        return f"{match.group(0).split(chr(10))[0]}\n{gains_table(law)}\n<!-- /gains -->"

    return re.sub(r"<!-- gains: ([a-z]+/[A-Za-z0-9_.-]+) -->\n.*?<!-- /gains -->", table, text,
                  flags=re.S)
