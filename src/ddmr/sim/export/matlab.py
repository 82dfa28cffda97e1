"""MATLAB .mat (version 5, compressed) by ``scipy.io.savemat``.

Each trace is a column vector named as the trace (``t``, ``x``, ``y``, ``theta``, ``phi_r_dot``,
``tau_r``, ``x_e``, …: valid MATLAB identifiers), ``units`` a struct with the same field names
(``units.x`` is ``'m'``), and ``info`` a struct of provenance and status (``info.scenario``,
``info.scenario_toml``, ``info.ddmr_version``, ``info.status``, …).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from ddmr.sim.results import SimResult

__all__ = ["write_mat", "matlab_name"]

_MAX_NAME = 63  # MATLAB's namelengthmax
_RESERVED = {"units", "info"}


def matlab_name(name: str) -> str:
    """``name`` as a MATLAB identifier: a letter first, then letters, digits and ``_``, at most
    63 characters (other characters become ``_``)."""
    ident = re.sub(r"\W", "_", name, flags=re.ASCII)
    if not ident or not ident[0].isalpha():
        ident = "s_" + ident
    return ident[:_MAX_NAME]


def write_mat(result: SimResult, path: Path, meta: dict[str, Any]) -> None:
    """Every trace as an N×1 double, plus the ``units`` and ``info`` structs."""
    from scipy.io import savemat

    variables: dict[str, Any] = {}
    units: dict[str, str] = {}
    for name, unit in result.signal_units().items():
        key = matlab_name(name)
        if key in variables or key in _RESERVED:
            raise ValueError(f"trace {name!r} maps to the MATLAB name {key!r}, already used")
        variables[key] = np.asarray(result.signal(name), dtype=np.float64)
        units[key] = unit
    variables["units"] = units
    variables["info"] = {matlab_name(k): v for k, v in meta.items()}
    savemat(path, variables, appendmat=False, format="5", oned_as="column",
            do_compression=True)
