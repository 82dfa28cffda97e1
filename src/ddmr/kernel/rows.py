"""Tuples in and out of a structure-of-arrays buffer, for the loops over fast mode's lanes.

A lane group keeps each signal of its runs in one row of ``LANES`` consecutive floats of a single
float64 buffer ``W``; signal j of a block starting at ``base`` lives at ``W[base + j * stride +
i]`` for lane i. ``load_rows(W, base + i, n, stride)`` returns those n values of lane i as a
tuple, ``store_rows(W, base + i, values, stride)`` writes a tuple back. n and stride must be
compile-time constants (module-level integers), so that each access is a constant offset from
``W``: LLVM then sees that rows do not overlap and vectorises the loop over i without run-time
aliasing checks. Both are generated for each (n, stride) at compile time (numba ``overload``):
the start is an ordinary integer, so one compiled helper serves every block of that shape.
"""

from __future__ import annotations

from numba import errors, types
from numba.extending import overload

__all__ = ["load_rows", "store_rows", "tuple_sum", "tuple_max_abs", "first_nonfinite",
           "tuple_get"]

_JIT_OPTIONS = {"forceinline": True, "error_model": "numpy", "_nrt": False}


def load_rows(W, start, n, stride):  # pragma: no cover - replaced by the overload in jit code
    """(W[start], W[start + stride], …): n values."""
    return tuple(W[start + j * stride] for j in range(n))


def store_rows(W, start, values, stride):  # pragma: no cover - replaced in jit code
    """W[start + j * stride] = values[j] for every j."""
    for j, value in enumerate(values):
        W[start + j * stride] = value


def tuple_sum(values):  # pragma: no cover - replaced in jit code
    """Σ values, left to right (0.0 for an empty tuple)."""
    return sum(values, 0.0)


def tuple_max_abs(values):  # pragma: no cover - replaced in jit code
    """max |values| (0.0 for an empty tuple)."""
    return max((abs(v) for v in values), default=0.0)


def first_nonfinite(values):  # pragma: no cover - replaced in jit code
    """Index of the first NaN or infinity among values, or −1."""
    import math
    return next((j for j, v in enumerate(values) if not math.isfinite(v)), -1)


def tuple_get(values, index):  # pragma: no cover - replaced in jit code
    """values[index] (NaN when out of range) for a tuple indexed at run time."""
    return values[index] if 0 <= index < len(values) else float("nan")


def _literal(value, what: str) -> int:
    if not isinstance(value, types.IntegerLiteral):
        raise errors.RequireLiteralValue(f"{what} must be a compile-time constant")
    return value.literal_value


def _compile(source: str):
    namespace: dict = {}
    exec(source, namespace)  # noqa: S102 - generated from integers only
    return namespace["impl"]


@overload(load_rows, jit_options=_JIT_OPTIONS)
def _load_rows(W, start, n, stride):
    count, step = _literal(n, "n"), _literal(stride, "stride")
    items = "".join(f"W[start + {j * step}], " for j in range(count))
    return _compile(f"def impl(W, start, n, stride):\n    return ({items})\n")


@overload(store_rows, jit_options=_JIT_OPTIONS)
def _store_rows(W, start, values, stride):
    step = _literal(stride, "stride")
    if not isinstance(values, types.BaseTuple):
        raise errors.TypingError("store_rows takes a tuple of values")
    lines = [f"    W[start + {j * step}] = values[{j}]" for j in range(len(values))]
    return _compile("def impl(W, start, values, stride):\n" + ("\n".join(lines) or "    pass")
                    + "\n")


# Loops over a tuple's items index it at run time, which numba compiles to a switch that stops
# LLVM's vectoriser; these are unrolled instead.

@overload(tuple_sum, jit_options=_JIT_OPTIONS)
def _tuple_sum(values):
    terms = "".join(f" + values[{j}]" for j in range(len(values)))
    return _compile(f"def impl(values):\n    return 0.0{terms}\n")


@overload(tuple_max_abs, jit_options=_JIT_OPTIONS)
def _tuple_max_abs(values):
    body = "    m = 0.0\n" + "".join(f"    m = max(m, abs(values[{j}]))\n"
                                    for j in range(len(values)))
    return _compile(f"def impl(values):\n{body}    return m\n")


@overload(first_nonfinite, jit_options=_JIT_OPTIONS)
def _first_nonfinite(values):
    body = "".join(f"    if not math.isfinite(values[{j}]):\n        return {j}\n"
                   for j in range(len(values)))
    return _compile(f"import math\ndef impl(values):\n{body}    return -1\n")


@overload(tuple_get, jit_options=_JIT_OPTIONS)
def _tuple_get(values, index):
    body = "".join(f"    if index == {j}:\n        return values[{j}]\n"
                   for j in range(len(values)))
    return _compile(f"import math\ndef impl(values, index):\n{body}    return math.nan\n")
