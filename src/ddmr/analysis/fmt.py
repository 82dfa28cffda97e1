"""Numbers as text for tables, reports and messages (one format for every study)."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["number"]


def number(x: Any, digits: int = 4, *, unit: str = "", missing: str = "—") -> str:
    """``x`` with ``digits`` significant digits (and `` unit``); ``missing`` for None, NaN and
    infinities; anything that is not a number as ``str(x)``."""
    if x is None:
        return missing
    if isinstance(x, bool) or not isinstance(x, (int, float)) and not hasattr(x, "__float__"):
        return str(x)
    value = float(x)
    if not math.isfinite(value):
        return missing
    return f"{value:.{digits}g}" + (f" {unit}" if unit else "")
