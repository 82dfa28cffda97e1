"""What the translator knows about a Python value while it writes C (``ddmr.codegen.translate``).

* ``Const``: a value known while translating (a literal, a module constant such as ``LIMITS``,
  a module, a function, ``mvec.PACKED``). Arithmetic on constants is done in Python, so a
  composition flag or a ``kind == CIRCLE`` test picks its branch at translation time.
* ``Scalar``: a C expression of type ``real`` (``double`` or ``float``) or ``bool``.
* ``Tup``: a tuple of values, known element by element (the kernel's gains, states and memory
  are all tuples; indices and slices must be constants).

``CodegenError`` says why a construct cannot be translated; the command shows it as one line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ddmr.codegen.floatmath import OWN
from ddmr.errors import UserError

__all__ = ["PRECISIONS", "CodegenError", "Const", "Real", "Scalar", "Tup", "Value"]

PRECISIONS = ("double", "float")


class CodegenError(UserError):
    """A construct of a law that the C translator does not handle (the message says which)."""


@dataclass(frozen=True)
class Const:
    value: Any


@dataclass(frozen=True)
class Scalar:
    expr: str
    type: str = "real"  # or "bool"


@dataclass(frozen=True)
class Tup:
    items: tuple


Value = Const | Scalar | Tup

_FLT_MAX = 3.4028234663852886e38


class Real:
    """How numbers and libm functions are spelled in one precision."""

    def __init__(self, precision: str):
        if precision not in PRECISIONS:
            raise UserError(f"unknown precision {precision!r}: use double or float")
        self.precision = precision
        self.single = precision == "float"
        self.suffix = "f" if self.single else ""

    def literal(self, x: float) -> str:
        """A C literal that reads back as ``x`` (rounded to float in single precision; values
        beyond float's range become ±INFINITY there)."""
        x = float(x)
        if math.isnan(x):
            return "NAN"
        if math.isinf(x) or (self.single and abs(x) > _FLT_MAX):
            return "INFINITY" if x > 0 else "(-INFINITY)"
        text = repr(x)
        if "e" not in text and "." not in text:
            text += ".0"
        if "e" in text and "." not in text.split("e")[0]:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"
        return f"({text}{self.suffix})" if x < 0 else f"{text}{self.suffix}"

    def fn(self, name: str) -> str:
        """libm's ``name`` in this precision (``exp`` in double; in float ``ddmr_expf``, the
        library's own, for the functions ``ddmr.codegen.floatmath`` has, else ``fabsf`` …)."""
        if self.single and name in OWN:
            return f"ddmr_{name}f"
        return name + self.suffix


def as_expr(value: Value, real: Real) -> Scalar:
    """A scalar value as a C expression (constants become literals)."""
    if isinstance(value, Scalar):
        return value
    if isinstance(value, Const):
        v = value.value
        if isinstance(v, bool):
            return Scalar("true" if v else "false", "bool")
        if isinstance(v, (int, float)):
            return Scalar(real.literal(v))
        raise CodegenError(f"the constant {v!r} has no C value")
    raise CodegenError("a tuple where a number is needed")


def leaves(value: Value) -> list[Value]:
    """The scalars of a (nested) value, in order."""
    if isinstance(value, Tup):
        out: list[Value] = []
        for item in value.items:
            out += leaves(item)
        return out
    return [value]
