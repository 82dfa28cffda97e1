"""Names made safe for use in file and directory names."""

from __future__ import annotations

import re

__all__ = ["safe_name"]


def safe_name(name: str, fallback: str = "custom", *, keep: str = "._-") -> str:
    """``name`` with every run of characters other than letters, digits and ``keep`` replaced
    by ``_`` and leading/trailing dots and underscores removed; ``fallback`` if nothing is
    left."""
    pattern = "[^A-Za-z0-9" + re.escape(keep) + "]+"
    return re.sub(pattern, "_", name).strip("._") or fallback
