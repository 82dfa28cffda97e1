"""Names made safe for use in file and directory names."""

from __future__ import annotations

import hashlib
import re

__all__ = ["safe_name", "MAX_NAME"]

MAX_NAME = 100  # characters; file systems allow 255 bytes, and siblings add suffixes


def safe_name(name: str, fallback: str = "custom", *, keep: str = "._-") -> str:
    """``name`` with every run of characters other than ASCII letters, digits and ``keep``
    replaced by ``_`` and leading/trailing dots and underscores removed; ``fallback`` if nothing
    is left. A result over ``MAX_NAME`` characters is cut and ends in 8 hex digits of the
    name's hash, so that long names stay distinct."""
    pattern = "[^A-Za-z0-9" + re.escape(keep) + "]+"
    safe = re.sub(pattern, "_", name, flags=re.ASCII).strip("._") or fallback
    if len(safe) > MAX_NAME:
        digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        safe = f"{safe[:MAX_NAME - 9].rstrip('._')}-{digest}"
    return safe
