"""A run's traces in the formats other tools read: CSV, Parquet, MATLAB .mat, netCDF and a
ROS 2 bag (.mcap).

``export_result(result, path, fmt)`` writes one file atomically. Each writer imports its
library (pandas, pyarrow, scipy.io, xarray, mcap-ros2-support) only when called, so importing
this package costs nothing. Every format keeps the values as float64 and names each trace's
unit; docs/export.md says where each format puts the units and the provenance.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ddmr.errors import UserError
from ddmr.sim.results import SimResult

__all__ = ["FORMATS", "export_result", "format_for", "metadata"]

# format -> (file suffix, module.function that writes it, what it needs installed)
FORMATS: dict[str, tuple[str, str, str]] = {
    "csv": (".csv", "tables.write_csv", "pandas"),
    "parquet": (".parquet", "tables.write_parquet", "pandas, pyarrow"),
    "mat": (".mat", "matlab.write_mat", "scipy"),
    "netcdf": (".nc", "netcdf.write_netcdf", "xarray, h5netcdf"),
    "mcap": (".mcap", "rosbag.write_mcap", "mcap-ros2-support"),
}

# provenance and status attributes of result.h5 that travel with an export (scalars only)
_META_KEYS = ("format_version", "ddmr_version", "git_commit", "python_version", "numpy_version",
              "numba_version", "seed", "created_utc", "status", "divergence_signal",
              "divergence_time", "divergence_value", "recorded_every", "samples",
              "scenario_toml")


def format_for(fmt: str | None, out: str | os.PathLike | None) -> str:
    """The format named by ``fmt``, or else by the suffix of ``out``; a UserError names
    ``--format`` when neither gives a known one."""
    known = ", ".join(FORMATS)
    if fmt is not None:
        if fmt not in FORMATS:
            raise UserError(f"--format {fmt!r}: unknown; choose one of {known}")
        return fmt
    suffix = Path(out).suffix.lower() if out is not None else ""
    for name, (ext, _, _) in FORMATS.items():
        if suffix == ext:
            return name
    raise UserError(f"--format: not given and not implied by --out; choose one of {known}")


def metadata(result: SimResult, attrs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Scalar provenance and status for an export: the ``attrs`` read from result.h5 (or a
    fresh ``provenance`` when None), with the scenario's name."""
    from ddmr.sim import files

    if attrs is None:
        attrs = {**files.provenance(result), "status": "diverged" if result.diverged else "ok",
                 "recorded_every": 0 if result.every is None else int(result.every),
                 "samples": int(result.samples)}
    meta: dict[str, Any] = {"scenario": result.scenario.name}
    for key in _META_KEYS:
        value = attrs.get(key)
        if value is not None:
            meta[key] = value.item() if hasattr(value, "item") else value
    return meta


def export_result(result: SimResult, path: str | os.PathLike, fmt: str,
                  attrs: Mapping[str, Any] | None = None) -> Path:
    """Write ``result``'s traces to ``path`` in format ``fmt`` (a key of ``FORMATS``)
    atomically; ``attrs`` are result.h5's attributes (provenance), when the result came from
    one. Returns the path written."""
    from ddmr.sim.files import atomic_path

    if fmt not in FORMATS:
        raise UserError(f"--format {fmt!r}: unknown; choose one of {', '.join(FORMATS)}")
    if len(result.t) == 0:
        raise UserError("the run kept no traces (recorded with --metrics-only): nothing to "
                        "export")
    _, target, needs = FORMATS[fmt]
    module_name, func_name = target.split(".")
    try:
        writer = getattr(importlib.import_module(f"{__name__}.{module_name}"), func_name)
        path = Path(path)
        with atomic_path(path) as tmp:
            writer(result, tmp, metadata(result, attrs))
    except ModuleNotFoundError as exc:
        raise UserError(f"--format {fmt} needs {needs} ({exc.name} is not installed): "
                        f"pip install 'ddmr[export]'") from None
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path
