"""Result files: atomic writes, HDF5 traces with units and provenance, summary JSON."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import os
import re
import subprocess

import h5py
import numpy as np
import pytest

import ddmr
from ddmr.sim import files as io
from ddmr.errors import UserError
from ddmr.kernel.model.dynamics import STATE_NAMES
from ddmr.config import load_scenario, load_scenario_text
from ddmr.sim import simulate


@pytest.fixture(scope="module")
def cascade_result():
    return simulate(load_scenario("thesis-disturbed", ["sim.t_final=0.05"]))


@pytest.fixture(scope="module")
def diverged_result():
    # 1e6 N m per wheel of a 12 g robot: wheel speeds pass the kernel's 1e10 rad/s state limit
    # within 1 s
    return simulate(load_scenario("open-loop-forward", [
        "controller.torque_right=1e6", "controller.torque_left=1e6", "sim.t_final=1",
        "robot={m_c=0.01, m_w=0.001, I_w=1e-6}"]))


def _leftovers(directory):
    return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


# --- atomic writes ---------------------------------------------------------------------------

def test_atomic_write_replaces_and_leaves_no_temp(tmp_path):
    target = tmp_path / "a.json"
    io.atomic_write_text(target, "first")
    io.atomic_write_text(target, "second")
    assert target.read_text() == "second"
    assert _leftovers(tmp_path) == []


def test_failed_write_keeps_the_old_file_and_no_temp(tmp_path):
    target = tmp_path / "summary.json"
    io.atomic_write_text(target, "good")
    with pytest.raises(RuntimeError, match="disk on fire"):
        with io.atomic_path(target) as tmp:
            tmp.write_text("half a fi")
            raise RuntimeError("disk on fire")
    assert target.read_text() == "good"
    assert _leftovers(tmp_path) == []


def test_atomic_file_mode_follows_umask(tmp_path):
    old = os.umask(0o027)
    try:
        io.atomic_write_text(tmp_path / "f.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "f.txt").stat().st_mode & 0o777 == 0o640


def test_temp_name_keeps_suffix_for_format_sniffing(tmp_path):
    with io.atomic_path(tmp_path / "robot.gif") as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".gif" and tmp.name.startswith(".")
        tmp.write_bytes(b"GIF89a")
    assert (tmp_path / "robot.gif").read_bytes() == b"GIF89a"


def test_failed_h5_write_does_not_clobber_good_file(tmp_path, cascade_result):
    target = tmp_path / "result.h5"
    io.write_result_h5(target, cascade_result)
    before = target.read_bytes()
    # a report name with no column: signal() fails half-way through writing the traces
    broken = dataclasses.replace(cascade_result,
                                 report_names=cascade_result.report_names + ("ghost",),
                                 report_units=cascade_result.report_units + ("m",))
    with pytest.raises(IndexError):
        io.write_result_h5(target, broken)
    assert target.read_bytes() == before
    assert _leftovers(tmp_path) == []


# --- HDF5 -------------------------------------------------------------------------------------

def test_h5_holds_every_trace_with_unit_and_equal_values(tmp_path, cascade_result):
    path = tmp_path / "result.h5"
    io.write_result_h5(path, cascade_result)
    units = cascade_result.signal_units()
    with h5py.File(path, "r") as f:
        assert set(f["traces"]) == set(units)
        for name, unit in units.items():
            ds = f["traces"][name]
            assert ds.attrs["unit"] == unit
            np.testing.assert_array_equal(ds[()], cascade_result.signal(name))
        assert f.attrs["status"] == "ok"
    assert {"x_e", "s_r", "tau_ext_l"} <= set(units)  # cascade reports and disturbances


def test_h5_provenance(tmp_path, cascade_result):
    path = tmp_path / "result.h5"
    start = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    io.write_result_h5(path, cascade_result)
    _, attrs = io.read_result_h5(path)
    assert load_scenario_text(attrs["scenario_toml"]) == cascade_result.scenario
    assert attrs["ddmr_version"] == ddmr.__version__
    assert attrs["numpy_version"] == np.__version__
    assert attrs["h5py_version"] == h5py.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", attrs["python_version"])
    assert attrs["seed"] == cascade_result.scenario.seed == 0
    assert list(attrs["seed_spawn_key"]) == []
    created = dt.datetime.fromisoformat(attrs["created_utc"])
    assert start <= created <= dt.datetime.now(dt.timezone.utc)
    commit = attrs.get("git_commit")
    assert (commit is None) == (io.git_commit() is None)  # absent exactly when git can't tell
    assert commit is None or re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", commit)


def test_read_back_equals_result(tmp_path, cascade_result):
    path = tmp_path / "result.h5"
    io.write_result_h5(path, cascade_result)
    back, _ = io.read_result_h5(path)
    assert back.scenario == cascade_result.scenario
    assert back.report_names == cascade_result.report_names
    assert back.report_units == cascade_result.report_units
    for field in ("t", "states", "tau", "tau_ext", "reports"):
        np.testing.assert_array_equal(getattr(back, field), getattr(cascade_result, field))
    assert back.divergence is None


def test_diverged_status_round_trips(tmp_path, diverged_result):
    div = diverged_result.divergence
    assert div is not None and div.signal in STATE_NAMES and div.time < 1.0
    path = tmp_path / "result.h5"
    io.write_result_h5(path, diverged_result)
    back, attrs = io.read_result_h5(path)
    assert attrs["status"] == "diverged"
    assert back.divergence == div
    np.testing.assert_array_equal(back.states, diverged_result.states)


def test_git_commit_is_none_without_git(monkeypatch):
    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")
    monkeypatch.setattr(subprocess, "run", no_git)
    assert io.git_commit() is None


def test_read_of_non_h5_is_a_user_error(tmp_path):
    bad = tmp_path / "result.h5"
    bad.write_text("not hdf5")
    with pytest.raises(UserError, match="cannot open as HDF5"):
        io.read_result_h5(bad)


# --- summary ----------------------------------------------------------------------------------

def test_summary_has_named_final_state_and_strict_json(tmp_path, cascade_result):
    metrics = {"final_position_error": np.float64(0.25), "peak": float("nan"),
               "nested": {"arr": np.array([1.0, np.inf])}}
    data = io.summary(cascade_result, metrics)
    path = tmp_path / "summary.json"
    io.write_summary(path, data)

    def refuse(token):
        raise AssertionError(f"non-standard JSON constant {token}")
    back = json.loads(path.read_text(), parse_constant=refuse)
    assert back["scenario"] == "thesis-disturbed"
    assert back["t_final"] == pytest.approx(0.05)
    assert list(back["final_state"]) == list(STATE_NAMES)
    assert back["final_state"] == dict(zip(STATE_NAMES, cascade_result.states[-1].tolist()))
    assert back["metrics"] == {"final_position_error": 0.25, "peak": None,
                               "nested": {"arr": [1.0, None]}}
    assert back["diverged"] is False and back["divergence"] is None
    assert back["provenance"]["ddmr_version"] == ddmr.__version__


def test_summary_of_diverged_run(diverged_result):
    data = io.summary(diverged_result, {})
    div = diverged_result.divergence
    assert data["diverged"] is True
    assert data["divergence"]["signal"] == div.signal
    assert data["divergence"]["time"] == div.time == data["t_final"]
    assert data["divergence"]["message"] == div.message()


def test_git_commit_ignores_a_foreign_repository(monkeypatch, tmp_path):
    # ddmr installed inside someone else's checkout must not report that checkout's commit
    real = subprocess.run

    def foreign(args, **kwargs):
        if args[:2] == ["git", "rev-parse"]:
            return subprocess.CompletedProcess(args, 0, stdout=f"{tmp_path}\n{'a' * 40}\n")
        return real(args, **kwargs)
    monkeypatch.setattr(subprocess, "run", foreign)
    assert io.git_commit() is None
