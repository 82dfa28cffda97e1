"""Exceptions for mistakes a user can make (bad scenario file, bad value, unknown name).

The CLI turns a ``UserError`` into one line ``error: <message>`` on stderr and exit status 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import functools
import math
import reprlib
import sys
from collections.abc import Callable
from typing import ParamSpec, TypeVar

__all__ = ["UserError", "ScenarioError", "EXIT_OK", "EXIT_USAGE", "EXIT_DIVERGED",
           "exit_on_user_error", "shown", "SHOWN_LIMIT"]

P = ParamSpec("P")
R = TypeVar("R")

EXIT_OK = 0
EXIT_USAGE = 2  # a user's mistake: bad file, value, name or option
EXIT_DIVERGED = 3  # the simulation produced a NaN/Inf or left the state bounds


SHOWN_LIMIT = 60  # [characters] of a user's text echoed in an error message


class UserError(Exception):
    """A mistake in what the user asked for; its message is one line meant for them."""


class ScenarioError(UserError, ValueError):
    """A scenario that cannot be read, parsed or validated."""


def exit_on_user_error(func: Callable[P, R]) -> Callable[P, R]:
    """Decorate a CLI command: a ``UserError`` becomes ``error: <message>`` on stderr and exit
    status 2 instead of a traceback."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return func(*args, **kwargs)
        except UserError as exc:
            print(f"error: {exc}", file=sys.stderr)
            raise SystemExit(EXIT_USAGE) from None

    return wrapper


class _Short(reprlib.Repr):
    """``reprlib.Repr`` that also shortens huge integers (whose ``repr`` Python refuses past
    4,300 digits)."""

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() <= 128:
            return repr(x)
        digits = int(x.bit_length() * math.log10(2)) + 1
        return f"{'-' if x < 0 else ''}<an integer of about {digits} digits>"


def shown(value: object, limit: int = SHOWN_LIMIT) -> str:
    """A short ``repr`` of ``value`` (at most ``limit`` characters, ``…`` marking a cut): what
    an error message echoes of a user's input, so that control characters (ANSI escapes,
    newlines) come out escaped and a megabyte-long key or a deep table does not come out whole."""
    short = _Short()  # Python 3.11's Repr takes no keyword arguments
    short.maxlevel, short.maxstring, short.maxother, short.maxlong = 3, limit, limit, limit
    short.maxlist = short.maxtuple = short.maxdict = 6
    try:
        text = short.repr(value)
    except Exception:  # a repr that fails must not hide the message it is part of
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[:limit - 1] + "…"
