"""Result files: atomic writes, provenance, HDF5 traces, JSON summaries.

``result.h5`` layout: one dataset per trace under ``/traces`` (name as in
``SimResult.signal_units()``, attribute ``unit``); the root group's attributes hold the
provenance (resolved scenario TOML, versions, git commit, seed, UTC timestamp), the run's
status (``"ok"`` or ``"diverged"``, plus ``divergence_signal``/``_time``/``_value``) and what the
traces hold (``recorded_every``: 1 every sample, k every k-th, 0 none; ``samples`` simulated;
``final_state``; and, when not every sample is kept, ``kernel_metrics`` with their
``kernel_thresholds``, the metrics the loop accumulated over every sample).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import platform
import subprocess
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

import ddmr
from ddmr.errors import UserError
from ddmr.kernel.model.dynamics import STATE_NAMES
from ddmr.config.loader import load_scenario_text, scenario_to_toml
from ddmr.sim.results import Divergence, SimResult
from ddmr.sim.units import summary_units

__all__ = ["atomic_path", "atomic_write_text", "git_commit", "provenance", "write_result_h5",
           "read_result_h5", "summary", "write_summary", "jsonable", "check_text",
           "FORMAT_VERSION"]

FORMAT_VERSION = 1  # bump when the layout of result.h5 / summary.json changes
_TORQUES = ("tau_r", "tau_l", "tau_ext_r", "tau_ext_l")


# ---------------------------------------------------------------------------------------------
# atomic writes

@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` in one step.

    If the body raises, the temporary file is removed and an existing ``path`` is untouched,
    so a reader never sees a half-written file.
    """
    path = Path(path)
    # keep the real suffix last: writers such as Pillow pick the format from it
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}",
                               dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give what open() would
        yield tmp_path
        _fsync_file(tmp_path)  # the data reach the disk before the name points at them
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# provenance

def git_commit() -> str | None:
    """The commit of the ddmr source tree (with ``+dirty`` if it has local changes), or None
    when it is not a git checkout or git is unavailable."""
    where = Path(ddmr.__file__).resolve().parent
    try:
        top, commit = subprocess.run(
            ["git", "rev-parse", "--show-toplevel", "HEAD"], cwd=where, capture_output=True,
            text=True, timeout=5, check=True).stdout.splitlines()
        # an installed copy inside some other repository must not report that repository
        if (Path(top) / "src" / "ddmr").resolve() != where:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=where, capture_output=True, text=True, timeout=5,
                               check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    return commit + "+dirty" if dirty else commit


def _version(module: str) -> str | None:
    try:
        return __import__(module).__version__
    except (ImportError, AttributeError):
        return None


def provenance(result: SimResult) -> dict[str, Any]:
    """Where a result came from: resolved scenario, software versions, seed, time of writing."""
    return {
        "format_version": FORMAT_VERSION,
        "scenario_toml": scenario_to_toml(result.scenario),
        "ddmr_version": ddmr.__version__,
        "git_commit": git_commit(),
        "python_version": platform.python_version(),
        "numpy_version": _version("numpy"),
        "numba_version": _version("numba"),
        "h5py_version": _version("h5py"),
        "seed": result.scenario.seed,
        "seed_spawn_key": list(result.seed_spawn_key),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def check_text(data: Any, where: str = "") -> None:
    """``UserError`` naming the dotted field of the first string in ``data`` (a scenario's
    ``model_dump()``) that cannot be written as UTF-8: text read with undecodable bytes, which
    Python keeps as lone surrogates."""
    if isinstance(data, Mapping):
        for key, value in data.items():
            check_text(value, f"{where}.{key}" if where else str(key))
    elif isinstance(data, (list, tuple)):
        for i, value in enumerate(data):
            check_text(value, f"{where}[{i}]")
    elif isinstance(data, str):
        try:
            data.encode("utf-8")
        except UnicodeEncodeError as exc:
            raise UserError(f"{where}: not valid UTF-8 text ({data!r}: the input holds the "
                            f"byte 0x{ord(data[exc.start]) & 0xFF:02x}); save it as UTF-8"
                            ) from None


# ---------------------------------------------------------------------------------------------
# HDF5 traces

def _status_attrs(divergence: Divergence | None) -> dict[str, Any]:
    if divergence is None:
        return {"status": "ok"}
    return {"status": "diverged", "divergence_signal": divergence.signal,
            "divergence_time": divergence.time, "divergence_value": divergence.value}


def _recording_attrs(result: SimResult) -> dict[str, Any]:
    """What the traces hold: every how many samples (0: none), how many samples ran, the
    final state, and the loop's metrics when the traces do not hold every sample."""
    attrs: dict[str, Any] = {
        "recorded_every": 0 if result.every is None else int(result.every),
        "samples": int(result.samples),
        "final_state": np.asarray(result.final, dtype=float),
        "sliding_channels": json.dumps(list(result.sliding)),
    }
    if result.kernel_metrics is not None:
        attrs["kernel_metrics"] = np.asarray(result.kernel_metrics, dtype=float)
        attrs["kernel_thresholds"] = np.asarray(result.kernel_thresholds, dtype=float)
    return attrs


def write_result_h5(path: str | os.PathLike, result: SimResult,
                    prov: Mapping[str, Any] | None = None) -> None:
    """Write every trace of ``result`` with its unit, plus provenance, to ``path`` atomically."""
    import h5py  # imported here: only writing results needs it

    prov = provenance(result) if prov is None else prov
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        traces = f.create_group("traces")
        for name, unit in result.signal_units().items():
            ds = traces.create_dataset(name, data=np.asarray(result.signal(name), dtype=float),
                                       compression="gzip", compression_opts=4, shuffle=True)
            ds.attrs["unit"] = unit
        attrs = {**prov, **_status_attrs(result.divergence), **_recording_attrs(result)}
        attrs["report_names"] = json.dumps(list(result.report_names))
        for key, value in attrs.items():
            if value is None:
                continue  # HDF5 attributes have no null; absent means unknown
            if isinstance(value, str):  # variable-length UTF-8, whatever h5py's default
                f.attrs.create(key, value, dtype=h5py.string_dtype("utf-8"))
            else:
                f.attrs[key] = (np.asarray(value, dtype=np.int64) if key == "seed_spawn_key"
                                else value)


def _attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_result_h5(path: str | os.PathLike) -> tuple[SimResult, dict[str, Any]]:
    """Read a ``result.h5`` back into a ``SimResult`` and its attributes (provenance, status)."""
    import h5py

    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise UserError(f"{path}: cannot open as HDF5: {exc}") from None
    with f:
        attrs = {k: _attr(v) for k, v in f.attrs.items()}
        tr = f["traces"]
        units = {name: _attr(tr[name].attrs["unit"]) for name in tr}
        arrays = {name: tr[name][()] for name in tr}
    scenario = load_scenario_text(attrs["scenario_toml"], origin=f"{path}:scenario_toml")
    report_names = tuple(json.loads(attrs["report_names"]))
    n = len(arrays["t"])
    divergence = None
    if attrs.get("status") == "diverged":
        divergence = Divergence(signal=attrs["divergence_signal"],
                                time=float(attrs["divergence_time"]),
                                value=float(attrs["divergence_value"]))
    spawn = attrs.get("seed_spawn_key", np.zeros(0, dtype=np.int64))
    every = int(attrs.get("recorded_every", 1))
    kernel_metrics = attrs.get("kernel_metrics")
    result = SimResult(
        scenario=scenario, t=arrays["t"],
        states=np.column_stack([arrays[s] for s in STATE_NAMES]),
        tau=np.column_stack([arrays["tau_r"], arrays["tau_l"]]),
        tau_ext=np.column_stack([arrays["tau_ext_r"], arrays["tau_ext_l"]]),
        reports=(np.column_stack([arrays[r] for r in report_names]) if report_names
                 else np.zeros((n, 0))),
        report_names=report_names, report_units=tuple(units[r] for r in report_names),
        divergence=divergence, seed_spawn_key=tuple(int(k) for k in np.atleast_1d(spawn)),
        every=every or None, samples=int(attrs.get("samples", n)),
        final=(np.asarray(attrs["final_state"], dtype=float) if "final_state" in attrs
               else None),
        kernel_metrics=None if kernel_metrics is None else np.asarray(kernel_metrics),
        kernel_thresholds=tuple(float(x) for x in attrs.get("kernel_thresholds",
                                                            (0.01, 0.01, 0.1))),
        sliding=tuple(json.loads(attrs.get("sliding_channels", "[]"))))
    return result, attrs


# ---------------------------------------------------------------------------------------------
# JSON summary

def jsonable(value: Any) -> Any:
    """``value`` as strict-JSON data: numpy scalars/arrays to Python, non-finite floats to None
    (strict JSON has no NaN or Infinity)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary(result: SimResult, metrics: Mapping[str, Any],
            prov: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The contents of ``summary.json`` for ``result``; ``units`` gives the unit of every
    number, in a map of the same shape (``ddmr.sim.units.summary_units``)."""
    div = result.divergence
    return jsonable({
        "scenario": result.scenario.name,
        "t_final": float((result.samples - 1) * result.scenario.sim.control_period),
        "samples": int(result.samples),
        "recorded_every": 0 if result.every is None else int(result.every),
        "final_state": result.final_state(),
        "metrics": dict(metrics),
        "diverged": div is not None,
        "divergence": None if div is None else {
            "signal": div.signal, "time": div.time, "value": div.value,
            "message": div.message()},
        "provenance": provenance(result) if prov is None else dict(prov),
        "units": summary_units(metrics, None if div is None else
                               result.signal_units().get(div.signal, "")),
    })


def write_summary(path: str | os.PathLike, data: Mapping[str, Any]) -> None:
    """Write ``data`` as indented strict JSON to ``path`` atomically."""
    atomic_write_text(path, json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
