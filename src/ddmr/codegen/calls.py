"""The calls the translator knows (``ddmr.codegen.translate``): Python's ``abs``, ``min``,
``max``, ``int``, ``float``; ``math``'s functions; ``ddmr.kernel.mvec``'s (libmvec in the
simulator, libm in C: a few ulp apart); and any other Python function, which is inlined."""

from __future__ import annotations

import builtins
import math

from ddmr.codegen.values import CodegenError, Const, Scalar, Tup, Value, as_expr

__all__ = ["LIBM", "call", "power"]

# math's functions that C's <math.h> has under the same name, with their number of arguments
LIBM = {"exp": 1, "log": 1, "sqrt": 1, "tanh": 1, "cos": 1, "sin": 1, "tan": 1, "atan": 1,
        "atan2": 2, "floor": 1, "ceil": 1, "fabs": 1, "pow": 2, "asin": 1, "acos": 1,
        "sinh": 1, "cosh": 1, "log1p": 1, "expm1": 1, "hypot": 2, "copysign": 2}


def _mvec_functions() -> dict:
    """mvec's objects -> (libm name, arguments, element-wise over tuples)."""
    from ddmr.kernel import mvec

    table = {getattr(mvec, n): (n, 2 if n == "pow" else 1, False)
             for n in ("exp", "log", "tanh", "pow", "cos", "sin")}
    table[mvec.libm_atan] = ("atan", 1, False)
    for n in ("exp", "log", "tanh", "pow"):
        table[getattr(mvec, f"each_{n}")] = (n, 2 if n == "pow" else 1, True)
    return table


_MVEC: dict | None = None
# the modules whose plain Python functions are inlined: the kernel's, and the board's stand-ins
# for what the simulator measures itself (ddmr.codegen.board)
_INLINED = ("ddmr.kernel", "ddmr.codegen.board")


def call(tr, fn, args: list[Value], where: str) -> Value:
    """The value of ``fn(*args)``, writing C into ``tr`` as needed."""
    global _MVEC
    if _MVEC is None:
        _MVEC = _mvec_functions()
    if fn in _MVEC:
        name, n_args, each = _MVEC[fn]
        return _each(tr, name, n_args, args[1:], where) if each else _libm(tr, name, args, where)
    if fn is getattr(math, fn.__name__, None) and fn.__name__ in LIBM:
        return _libm(tr, fn.__name__, args, where)
    if fn is builtins.abs:
        return _libm(tr, "fabs", args, where)
    if fn is builtins.round:
        return _round(tr, args, where)
    if fn in (builtins.min, builtins.max):
        return _minmax(tr, fn is builtins.min, args, where)
    if fn in (builtins.int, builtins.float, builtins.bool):
        return _convert(tr, fn, args, where)
    if fn is builtins.len and len(args) == 1 and isinstance(args[0], Tup):
        return Const(len(args[0].items))
    module = getattr(fn, "__module__", "") or ""
    if hasattr(fn, "py_func") or (callable(fn) and module.startswith(_INLINED)
                                  and hasattr(fn, "__code__")):
        return tr.call(fn, args)
    raise CodegenError(f"{where}: a call to {getattr(fn, '__name__', fn)!r} is not translated "
                       f"(not a kernel function, math or mvec)")


def _libm(tr, name: str, args: list[Value], where: str) -> Value:
    if len(args) != LIBM[name] or any(isinstance(a, Tup) for a in args):
        raise CodegenError(f"{where}: {name} takes {LIBM[name]} numbers")
    if all(isinstance(a, Const) for a in args):
        return Const(getattr(math, name)(*(a.value for a in args)))
    exprs = ", ".join(as_expr(a, tr.real).expr for a in args)
    return Scalar(f"{tr.real.fn(name)}({exprs})")


def _round(tr, args: list[Value], where: str) -> Value:
    """round(x): to the nearest integer, ties to even (Python's and numba's rule), which is C's
    rint in the default rounding mode (exact: the same bits on every IEEE target)."""
    if len(args) != 1 or isinstance(args[0], Tup):
        raise CodegenError(f"{where}: round() of one number (no digits) is translated")
    if isinstance(args[0], Const):
        return Const(round(args[0].value))
    return Scalar(f"{tr.real.fn('rint')}({as_expr(args[0], tr.real).expr})")


def _each(tr, name: str, n_args: int, args: list[Value], where: str) -> Value:
    if len(args) != n_args or not all(isinstance(a, Tup) for a in args):
        raise CodegenError(f"{where}: mvec.each_{name} takes {n_args} tuples")
    columns = zip(*(a.items for a in args))
    return Tup(tuple(_libm(tr, name, list(col), where) for col in columns))


def _minmax(tr, is_min: bool, args: list[Value], where: str) -> Value:
    if len(args) == 1 and isinstance(args[0], Tup):
        args = list(args[0].items)
    if len(args) < 2 or any(isinstance(a, Tup) for a in args):
        raise CodegenError(f"{where}: min/max of numbers only")
    result = args[0]
    for other in args[1:]:  # Python's rule: the first of equal values; b replaces a if b < a
        if isinstance(result, Const) and isinstance(other, Const):
            result = Const((min if is_min else max)(result.value, other.value))
            continue
        a = tr.materialise(result, "m")
        b = tr.materialise(other, "m")
        ea, eb = as_expr(a, tr.real).expr, as_expr(b, tr.real).expr
        result = Scalar(f"(({eb} {'<' if is_min else '>'} {ea}) ? {eb} : {ea})")
    return result


def _convert(tr, fn, args: list[Value], where: str) -> Value:
    if len(args) != 1 or isinstance(args[0], Tup):
        raise CodegenError(f"{where}: {fn.__name__}() of one number")
    value = args[0]
    if isinstance(value, Const):
        return Const(fn(value.value))
    e = as_expr(value, tr.real)
    if fn is builtins.bool:
        return Scalar(tr.truth(e), "bool")
    if e.type == "bool":
        return Scalar(f"({e.expr} ? {tr.real.literal(1.0)} : {tr.real.literal(0.0)})")
    return Scalar(f"{tr.real.fn('trunc')}({e.expr})") if fn is builtins.int else e


def power(tr, base: Value, exponent: Value) -> Value:
    """base ** exponent as numba computes it: a constant integer exponent by repeated
    multiplication (numba's unrolled square-and-multiply), anything else by libm's pow."""
    if isinstance(exponent, Const) and isinstance(exponent.value, int) \
            and not isinstance(exponent.value, bool) and 0 <= exponent.value <= 64:
        n = exponent.value
        val = as_expr(tr.materialise(base, "p"), tr.real).expr
        result = None
        while n:
            if n & 1:
                result = val if result is None else f"({result} * {val})"
            n >>= 1
            if n:
                val = as_expr(tr.materialise(Scalar(f"({val} * {val})"), "p"), tr.real).expr
        return Scalar(result) if result is not None else Const(1.0)
    a, b = as_expr(base, tr.real).expr, as_expr(exponent, tr.real).expr
    return Scalar(f"{tr.real.fn('pow')}({a}, {b})")
