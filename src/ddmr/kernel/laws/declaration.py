"""What a control law declares about itself, once, beside its step function.

A law is one module holding a compiled ``step`` (and optionally ``prepare``) and a ``LAW`` object
built from the classes here. Everything else about it derives from that declaration:

* ``ddmr.config`` turns its ``gains`` into the pydantic model that validates its
  ``[controller.outer]`` / ``[controller.inner]`` table (units, bounds, integer rules);
* the compiled loop (``ddmr.kernel.loop``) lays out its gains, prepared constants, memory and
  output channels in the kernel's tuples and fast mode's lane buffers by their counts;
* result files name and unit its output channels;
* docs/controllers.md's gains tables are generated from it (``tests/test_docs.py`` keeps them
  in step), and ``ddmr tune`` searches its ``search`` ranges on its ``scale``.

The step functions' signatures (all arguments tuples of floats, SI units):

    outer:  step(vm, g, k, x, m, c) -> (v_c, ω_c, outputs, m′)
        x = (x_e, y_e, θ_e, cos θ_e, sin θ_e, v_d, ω_d, v, ω),  c = (t, T)
    inner:  step(vm, g, k, x, m, c, Pn) -> (command_r, command_l, outputs, m′, guard_acts)
        x = (e_r, e_l, ė_r, ė_l, φ̈_rd, φ̈_ld, φ̇_r, φ̇_l, v_c, ω_c),
        c = (t, T, guard_floor, torque_limit), Pn = the controller's robot model
        (``ddmr.kernel.model.parameters`` layout); the command is a wheel acceleration
        [rad/s²] when ``commands == "acceleration"`` (the cascade applies τ = M̄u + V̄η with Pn)
        or a torque [N m] when ``commands == "torque"``.
    prepare(g, c) -> k: constants computed once per run from the gains (default: none).
    outer, optional: rates(vm, g, k, x, ref_rates, m, c) -> (v̇_c, ω̇_c), the time derivative
        of the command along the measured motion, ref_rates = (v̇_d, ω̇_d), c = (t, T,
        guard_floor): what the cascade's analytic φ̈_d needs (absent: only the filtered one).

vm is ``ddmr.kernel.mvec.PACKED`` in a single run and ``LANEWISE`` over fast mode's lanes (a law
hands it to ``mvec.each_*`` to evaluate several transcendental values at once, or ignores it);
g holds the gains in declaration order (integers and choices as floats), m the memory in
declaration order (zeros at the start), ``outputs`` one value per declared output.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Gain", "Memory", "Output", "OuterLaw", "InnerLaw", "Law", "INTEGER_RULES"]

INTEGER_RULES = ("any", "even", "odd")


@dataclass(frozen=True)
class Gain:
    """One tunable parameter of a law.

    ``name`` may be dotted (``rotational.alpha``): the scenario file then nests it in a table.
    ``low``/``high`` bound the valid values (``low_open``/``high_open``: the bound itself is
    invalid); ``search`` is the range a tuner explores, on ``scale`` ("linear" or "log").
    ``integer``: None for a real gain, else "any", "even" or "odd". ``choices``: for a setting
    with named values (stored as the index of the value, a float, in the kernel).
    """

    name: str
    unit: str
    default: Any
    doc: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    search: tuple[float, float] | None = None
    scale: str = "linear"
    integer: str | None = None
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.scale not in ("linear", "log"):
            raise ValueError(f"gain {self.name}: scale must be 'linear' or 'log'")
        if self.integer is not None and self.integer not in INTEGER_RULES:
            raise ValueError(f"gain {self.name}: integer must be one of {INTEGER_RULES}")
        if self.choices and self.default not in self.choices:
            raise ValueError(f"gain {self.name}: default {self.default!r} is not a choice")
        if self.search is not None:
            lo, hi = self.search
            if not lo < hi or (self.scale == "log" and lo <= 0.0):
                raise ValueError(f"gain {self.name}: bad search range {self.search}")

    @property
    def is_choice(self) -> bool:
        return bool(self.choices)

    def kernel_value(self, value: Any) -> float:
        """The float the kernel sees for a validated value."""
        if self.choices:
            return float(self.choices.index(value))
        return float(value)

    def bounds_text(self) -> str:
        """The valid range as text, e.g. ``(0, inf)`` or ``[0, 1)``."""
        if self.choices:
            return " or ".join(self.choices)
        left = "(" if self.low_open or self.low == -math.inf else "["
        right = ")" if self.high_open or self.high == math.inf else "]"
        text = f"{left}{_num(self.low)}, {_num(self.high)}{right}"
        if self.integer == "even":
            text += ", even integer"
        elif self.integer == "odd":
            text += ", odd integer"
        elif self.integer == "any":
            text += ", integer"
        return text


def _num(x: float) -> str:
    if x == math.inf:
        return "inf"
    if x == -math.inf:
        return "-inf"
    return f"{x:g}"


@dataclass(frozen=True)
class Memory:
    """One float of a law's internal state (zero at the start of a run)."""

    name: str
    unit: str
    doc: str


@dataclass(frozen=True)
class Output:
    """One signal a law reports every control period (a trace in result.h5)."""

    name: str
    unit: str
    doc: str


@dataclass(frozen=True, eq=False)
class Law:
    """Common part of outer and inner law declarations.

    ``name``: the registry name (``kanayama``). ``title``: one line for tables. ``reference``:
    where the law comes from. ``step``/``prepare``: the compiled functions (module docstring).
    ``check``: an optional cross-field rule, values by gain name -> an error message or None.
    ``lanes``: whether fast mode may run the law (a plug-in whose step does not vectorise, or
    is not numba code, says False; then sweeps take the exact loop for it).
    ``source_files``: the files whose contents key the compiled code (default: the module of
    ``step``).
    """

    name: str
    title: str
    gains: tuple[Gain, ...]
    step: Callable[..., Any]
    memory: tuple[Memory, ...] = ()
    outputs: tuple[Output, ...] = ()
    prepare: Callable[..., Any] | None = None
    n_prepared: int = 0
    reference: str = ""
    check: Callable[[Mapping[str, Any]], str | None] | None = None
    lanes: bool = True
    module: str = ""
    extra_doc: str = ""
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    kind = "law"

    def __post_init__(self) -> None:
        names = [g.name for g in self.gains]
        if len(set(names)) != len(names):
            raise ValueError(f"law {self.name}: duplicate gain names")
        if (self.prepare is None) != (self.n_prepared == 0):
            raise ValueError(f"law {self.name}: give prepare and n_prepared together")
        if not self.module:
            object.__setattr__(self, "module", getattr(self.step, "__module__", "") or "")

    @property
    def gain_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gains)

    def defaults(self) -> dict[str, Any]:
        return {g.name: g.default for g in self.gains}

    def gain(self, name: str) -> Gain:
        for g in self.gains:
            if g.name == name:
                return g
        raise KeyError(name)


@dataclass(frozen=True, eq=False)
class OuterLaw(Law):
    """A kinematic law: posture error in, commanded body speeds (v_c, ω_c) out. ``rates``: the
    optional compiled derivative of (v_c, ω_c) (module docstring)."""

    rates: Callable[..., Any] | None = None

    kind = "outer"


@dataclass(frozen=True, eq=False)
class InnerLaw(Law):
    """A dynamic law: wheel-angle errors in, wheel accelerations or torques out.

    ``commands``: "acceleration" or "torque". ``sliding``: the names of the two outputs that the
    sliding metrics (switching rate, reaching time) read, or () when it has none.
    """

    commands: str = "acceleration"
    sliding: tuple[str, ...] = ()

    kind = "inner"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.commands not in ("acceleration", "torque"):
            raise ValueError(f"law {self.name}: commands must be 'acceleration' or 'torque'")
        names = {o.name for o in self.outputs}
        if self.sliding and (len(self.sliding) != 2 or not set(self.sliding) <= names):
            raise ValueError(f"law {self.name}: sliding must name two of its outputs")
