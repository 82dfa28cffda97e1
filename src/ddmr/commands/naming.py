"""Default output directories: one root, ``runs/``, for every command.

* ``ddmr run``: ``runs/<scenario>``, or ``runs/<scenario>-<digest>`` when ``--set`` changes
  fields other than ``name`` and ``description``; the digest covers each such key with its
  value in the resolved scenario, so ``--set reference.omega=2`` and ``--set
  reference.omega=2.0`` share a directory and different values get different ones.
* ``ddmr compare``: ``runs/compare-<preset or controllers>``, plus a digest of the
  ``--scenario`` and ``--set`` arguments when there are any.
* ``ddmr sweep``: ``runs/sweep-<scenario>-<digest>`` of the parameters ``sweep.json`` keeps,
  so the same command resumes in the same directory.
* ``ddmr reproduce``: ``runs/reproduce-<target>``.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ddmr.paths import safe_name

__all__ = ["OUTPUT_ROOT", "DIGEST_CHARS", "digest", "run_dir", "compare_dir", "sweep_dir",
           "UNNAMED_KEYS"]

OUTPUT_ROOT = Path("runs")
DIGEST_CHARS = 8  # hex digits of SHA-256: 4e9 values, no clash among one user's runs
UNNAMED_KEYS = ("name", "description")  # overrides that do not change what is simulated


def digest(value: Any) -> str:
    """A short hex digest of ``value``'s canonical JSON (sorted keys)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:DIGEST_CHARS]


def _resolved_value(data: dict[str, Any], key: str) -> Any:
    """The value at dotted ``key`` in the scenario dict ``data`` (None where unset)."""
    value: Any = data
    for part in key.split("."):
        value = value.get(part.strip()) if isinstance(value, dict) else None
    return value


def run_dir(name: str, overrides: Sequence[str] = (), resolved: dict[str, Any] | None = None
            ) -> Path:
    """``runs/<name>``, with ``-<digest>`` of the overridden keys' resolved values in
    ``resolved`` (the scenario as a dict) when ``overrides`` change anything simulated."""
    keys = sorted({item.partition("=")[0].strip() for item in overrides}
                  - set(UNNAMED_KEYS))
    base = safe_name(name)
    if not keys:
        return OUTPUT_ROOT / base
    values = [[k, _resolved_value(resolved or {}, k)] for k in keys]
    return OUTPUT_ROOT / f"{base}-{digest(values)}"


def compare_dir(label: str, scenarios: Sequence[str] = (), overrides: Sequence[str] = ()
                ) -> Path:
    """``runs/compare-<label>``, with ``-<digest>`` of the scenario and override arguments
    when there are any (their order kept: it orders the tables)."""
    base = "compare-" + safe_name(label, keep="._+-")
    if not scenarios and not overrides:
        return OUTPUT_ROOT / base
    return OUTPUT_ROOT / f"{base}-{digest([list(scenarios), list(overrides)])}"


def sweep_dir(scenario_name: str, record: dict[str, Any]) -> Path:
    """``runs/sweep-<scenario>-<digest>`` of a sweep's ``sweep.json`` parameters."""
    return OUTPUT_ROOT / f"sweep-{safe_name(scenario_name)}-{digest(record)}"
