"""Data out: ``SimResult.to_pandas``, ``ddmr export`` to CSV / Parquet / .mat / netCDF / ROS 2
bag (each read back by its own library, values equal to the run's), units in summary.json,
value equality of results, and overrides given as one string or a list."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import ddmr
from ddmr.cli import app
from ddmr.config import load_scenario, load_scenario_text
from ddmr.errors import ScenarioError, UserError
from ddmr.kernel.model.dynamics import STATE_NAMES
from ddmr.sim import files, simulate
from ddmr.sim.export import FORMATS, export_result, format_for
from ddmr.sim.export.matlab import matlab_name
from ddmr.sim.export.rosbag import WHEEL_JOINTS

# the cascade on the clockwise circle: a wheel torque passes the 1e6 N m bound at t ≈ 9.1 s
DIVERGING = ("thesis-circle", ["reference.omega=-1.0", "sim.t_final=9.5"])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A written run of the thesis cascade with disturbances (reports, reference, torques)."""
    out = tmp_path_factory.mktemp("run")
    result = simulate(load_scenario("thesis-disturbed", ["sim.t_final=0.3"]))
    files.write_result_h5(out / "result.h5", result)
    back, _ = files.read_result_h5(out / "result.h5")
    return out, back


def _export(run, fmt, *extra):
    proc = CliRunner().invoke(app, ["export", str(run), "--format", fmt, *extra])
    assert proc.exit_code == 0, proc.output
    return proc


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# --- to_pandas and equality ------------------------------------------------------------------

def test_to_pandas_is_indexed_by_time_with_units(run_dir):
    _, result = run_dir
    df = result.to_pandas()
    units = result.signal_units()
    assert df.index.name == "t" and df.index.dtype == np.float64
    np.testing.assert_array_equal(df.index.to_numpy(), result.t)
    assert list(df.columns) == [n for n in units if n != "t"]
    assert df.attrs["units"] == units and df.attrs["units"]["tau_r"] == "N m"
    for name in ("x", "theta", "tau_ext_r", "s_r", "v", "omega"):
        np.testing.assert_array_equal(df[name].to_numpy(), result.signal(name))
    assert df.attrs["scenario"] == "thesis-disturbed"
    # time-based selection works on the index
    assert df.loc[0.1:0.2].shape[0] == 101


def test_to_pandas_of_metrics_only_run_is_empty():
    result = simulate(load_scenario("open-loop-forward", ["sim.t_final=0.01"]),
                      record=ddmr.Record.metrics_only())
    df = result.to_pandas()
    assert df.shape == (0, len(result.signal_units()) - 1)


def test_results_compare_by_value(run_dir, tmp_path):
    _, result = run_dir
    again = simulate(load_scenario("thesis-disturbed", ["sim.t_final=0.3"]))
    assert again == result and not (again != result)  # deterministic and read back from h5
    other = simulate(load_scenario("thesis-disturbed", ["sim.t_final=0.3", "seed=1"]))
    assert other != result
    shorter = simulate(load_scenario("thesis-disturbed", ["sim.t_final=0.2"]))
    assert shorter != result
    assert result != "a result" and (result == 1) is False
    diverged = simulate(load_scenario(*DIVERGING))
    files.write_result_h5(tmp_path / "d.h5", diverged)
    assert files.read_result_h5(tmp_path / "d.h5")[0] == diverged  # NaN-free but diverged
    with pytest.raises(TypeError):
        hash(result)


# --- each format read back by its own library ------------------------------------------------

def test_csv_round_trips_exactly_with_units_in_headers(run_dir, tmp_path):
    run, result = run_dir
    out = tmp_path / "r.csv"
    _export(run, "csv", "--out", str(out))
    df = pd.read_csv(out, index_col=0)
    units = result.signal_units()
    assert df.index.name == "t [s]"
    assert list(df.columns) == [f"{n} [{u}]" for n, u in units.items() if n != "t"]
    np.testing.assert_array_equal(df.index.to_numpy(), result.t)
    for name, unit in units.items():
        if name != "t":
            np.testing.assert_array_equal(df[f"{name} [{unit}]"].to_numpy(), result.signal(name))


def test_parquet_round_trips_with_units_and_provenance(run_dir, tmp_path):
    import pyarrow.parquet as pq

    run, result = run_dir
    out = tmp_path / "r.parquet"
    _export(run, "parquet", "--out", str(out))
    df = pd.read_parquet(out)
    assert df.attrs["units"] == result.signal_units()
    assert df.attrs["provenance"]["scenario"] == "thesis-disturbed"
    np.testing.assert_array_equal(df.index.to_numpy(), result.t)
    pd.testing.assert_frame_equal(df, result.to_pandas(), check_flags=False)
    schema = pq.read_schema(out)
    assert schema.field("phi_r_dot").metadata == {b"unit": b"rad/s"}
    meta = json.loads(schema.metadata[b"ddmr"])
    assert load_scenario_text(meta["scenario_toml"]) == result.scenario


def test_mat_round_trips_with_matlab_names_and_units(run_dir, tmp_path):
    from scipy.io import loadmat

    run, result = run_dir
    out = tmp_path / "r.mat"
    _export(run, "mat", "--out", str(out))
    raw = loadmat(out)
    assert raw["x"].shape == (len(result.t), 1)  # column vectors, as MATLAB users expect
    mat = loadmat(out, simplify_cells=True)
    units = result.signal_units()
    for name, unit in units.items():
        assert name == matlab_name(name)  # every trace name already is a MATLAB identifier
        np.testing.assert_array_equal(mat[name], result.signal(name))
        assert mat["units"][name] == unit
    assert mat["info"]["scenario"] == "thesis-disturbed" and mat["info"]["status"] == "ok"
    assert load_scenario_text(mat["info"]["scenario_toml"]) == result.scenario


def test_matlab_names():
    assert matlab_name("phi_r_dot") == "phi_r_dot"
    assert matlab_name("s.outer-1") == "s_outer_1"
    assert matlab_name("_x") == "s__x" and matlab_name("2x") == "s_2x"
    assert len(matlab_name("a" * 100)) == 63


def test_netcdf_round_trips_with_units(run_dir, tmp_path):
    import xarray as xr

    run, result = run_dir
    out = tmp_path / "r.nc"
    _export(run, "netcdf", "--out", str(out))
    with xr.open_dataset(out) as ds:
        assert ds["t"].attrs["units"] == "s" and ds["t"].dtype == np.float64
        np.testing.assert_array_equal(ds["t"].to_numpy(), result.t)
        for name, unit in result.signal_units().items():
            assert ds[name].attrs["units"] == unit
            np.testing.assert_array_equal(ds[name].to_numpy(), result.signal(name))
        assert ds.attrs["status"] == "ok" and ds.attrs["recorded_every"] == 1
        assert load_scenario_text(ds.attrs["scenario_toml"]) == result.scenario


def _bag(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    topics: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        schemas = {ch.topic: reader.get_summary().schemas[ch.schema_id].name
                   for ch in reader.get_summary().channels.values()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        for _, channel, message, decoded in reader.iter_decoded_messages():
            topics.setdefault(channel.topic, []).append((message.log_time, decoded))
    return schemas, topics, meta


def test_mcap_holds_odometry_twist_joints_and_path(run_dir, tmp_path):
    run, result = run_dir
    out = tmp_path / "r.mcap"
    _export(run, "mcap", "--out", str(out))
    schemas, topics, meta = _bag(out)
    assert schemas == {"/odom": "nav_msgs/msg/Odometry", "/tf": "tf2_msgs/msg/TFMessage",
                       "/joint_states": "sensor_msgs/msg/JointState",
                       "/cmd_vel": "geometry_msgs/msg/Twist",
                       "/reference_path": "nav_msgs/msg/Path"}
    n = len(result.t)
    stamps = np.array([t for t, _ in topics["/odom"]])
    # nanosecond stamps: the sample times to half a nanosecond
    assert len(stamps) == n and np.max(np.abs(stamps * 1e-9 - result.t)) <= 0.5e-9
    odom = [m for _, m in topics["/odom"]]
    assert odom[0].header.frame_id == "odom" and odom[0].child_frame_id == "base_link"
    stamp = odom[-1].header.stamp
    assert stamp.sec * 10**9 + stamp.nanosec == stamps[-1]
    np.testing.assert_array_equal([m.pose.pose.position.x for m in odom], result.signal("x"))
    np.testing.assert_array_equal([m.pose.pose.position.y for m in odom], result.signal("y"))
    q = np.array([(m.pose.pose.orientation.z, m.pose.pose.orientation.w) for m in odom])
    np.testing.assert_allclose(np.hypot(q[:, 0], q[:, 1]), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(_wrap(2 * np.arctan2(q[:, 0], q[:, 1]) - result.signal("theta")),
                               0.0, atol=1e-14)
    np.testing.assert_array_equal([m.twist.twist.linear.x for m in odom], result.v)
    np.testing.assert_array_equal([m.twist.twist.angular.z for m in odom], result.omega)
    tf = [m.transforms[0] for _, m in topics["/tf"]]
    np.testing.assert_array_equal([m.transform.translation.x for m in tf], result.signal("x"))
    joints = [m for _, m in topics["/joint_states"]]
    assert list(joints[0].name) == list(WHEEL_JOINTS)
    for i, wheel in enumerate("rl"):
        np.testing.assert_array_equal([m.position[i] for m in joints],
                                      result.signal(f"phi_{wheel}"))
        np.testing.assert_array_equal([m.velocity[i] for m in joints],
                                      result.signal(f"phi_{wheel}_dot"))
        np.testing.assert_array_equal([m.effort[i] for m in joints],
                                      result.signal(f"tau_{wheel}"))
    cmd = [m for _, m in topics["/cmd_vel"]]
    np.testing.assert_array_equal([m.linear.x for m in cmd], result.signal("v_c"))
    np.testing.assert_array_equal([m.angular.z for m in cmd], result.signal("omega_c"))
    (path_time, path), = topics["/reference_path"]
    assert path_time == stamps[0] and len(path.poses) == n
    np.testing.assert_array_equal([p.pose.position.x for p in path.poses], result.signal("x_d"))
    np.testing.assert_array_equal([p.pose.position.y for p in path.poses], result.signal("y_d"))
    assert meta["ddmr"]["scenario"] == "thesis-disturbed" and meta["ddmr"]["status"] == "ok"


def test_mcap_of_open_loop_run_has_no_reference_topics(tmp_path):
    result = simulate(load_scenario("open-loop-ccw", ["sim.t_final=0.05"]))
    export_result(result, tmp_path / "o.mcap", "mcap")
    schemas, topics, _ = _bag(tmp_path / "o.mcap")
    assert set(topics) == {"/odom", "/tf", "/joint_states"}
    assert [m.effort[0] for _, m in topics["/joint_states"]] == result.signal("tau_r").tolist()


def test_mcap_reference_path_of_a_long_run_is_decimated(tmp_path, monkeypatch):
    from ddmr.sim.export import rosbag

    result = simulate(load_scenario("thesis-circle", ["sim.t_final=0.05"]))
    monkeypatch.setattr(rosbag, "PATH_POSES", 10)
    export_result(result, tmp_path / "p.mcap", "mcap")
    _, topics, _ = _bag(tmp_path / "p.mcap")
    (_, path), = topics["/reference_path"]
    # 51 samples, at most 10 poses: every 6th sample
    assert [p.pose.position.x for p in path.poses] == result.signal("x_d")[::6].tolist()
    assert len(topics["/odom"]) == 51


def test_diverged_run_exports_with_its_status(tmp_path):
    import xarray as xr

    result = simulate(load_scenario(*DIVERGING))
    files.write_result_h5(tmp_path / "result.h5", result)
    _export(tmp_path, "netcdf")
    with xr.open_dataset(tmp_path / "result.nc") as ds:
        assert ds.attrs["status"] == "diverged"
        assert ds.attrs["divergence_signal"] == result.divergence.signal
        assert ds.attrs["divergence_time"] == result.divergence.time
        np.testing.assert_array_equal(ds["phi_r_dot"].to_numpy(), result.signal("phi_r_dot"))


def test_result_h5_reads_as_the_docs_say(run_dir):
    import h5py
    import xarray as xr

    run, result = run_dir
    with h5py.File(run / "result.h5", "r") as f:
        np.testing.assert_array_equal(f["traces/x"][()], result.signal("x"))
        assert f["traces/x"].attrs["unit"] == "m"
    ds = xr.open_dataset(run / "result.h5", group="traces", engine="h5netcdf",
                         phony_dims="sort").swap_dims({"phony_dim_0": "t"})
    with ds:
        np.testing.assert_array_equal(ds["t"].to_numpy(), result.t)
        np.testing.assert_array_equal(ds["s_l"].to_numpy(), result.signal("s_l"))
        assert ds["tau_r"].attrs["unit"] == "N m"


def test_same_run_gives_the_same_bytes(run_dir, tmp_path):
    _, result = run_dir
    _, attrs = files.read_result_h5(run_dir[0] / "result.h5")
    for fmt in ("csv", "mcap"):
        a, b = tmp_path / f"a{FORMATS[fmt][0]}", tmp_path / f"b{FORMATS[fmt][0]}"
        export_result(result, a, fmt, attrs)
        export_result(result, b, fmt, attrs)
        assert a.read_bytes() == b.read_bytes(), fmt


# --- the command -----------------------------------------------------------------------------

def test_export_defaults_to_beside_result_h5_and_infers_format(run_dir, tmp_path):
    run, result = run_dir
    proc = _export(run, "csv")
    assert (run / "result.csv").is_file() and f"wrote {run / 'result.csv'}" in proc.output
    proc = CliRunner().invoke(app, ["export", str(run / "result.h5"), "--out",
                                    str(tmp_path / "x.nc")])
    assert proc.exit_code == 0, proc.output
    assert (tmp_path / "x.nc").read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"  # netCDF-4 is HDF5
    assert format_for(None, "a.MAT") == "mat" and format_for("mcap", "a.csv") == "mcap"


@pytest.mark.parametrize("args, needle", [
    (["--format", "xlsx"], "--format 'xlsx': unknown"),
    ([], "--format: not given"),
    (["--out", "a.txt"], "--format: not given"),
    (["--format", "csv", "--out", "no/such/dir/a.csv"], "does not exist"),
])
def test_export_mistakes_exit_2(run_dir, args, needle):
    run, _ = run_dir
    proc = CliRunner().invoke(app, ["export", str(run), *args])
    assert proc.exit_code == 2 and needle in proc.output, proc.output


def test_export_without_a_run_or_traces_exits_2(tmp_path):
    proc = CliRunner().invoke(app, ["export", str(tmp_path), "-f", "csv"])
    assert proc.exit_code == 2 and "no result.h5 there" in proc.output
    result = simulate(load_scenario("open-loop-forward", ["sim.t_final=0.01"]), record=None)
    files.write_result_h5(tmp_path / "result.h5", result)
    proc = CliRunner().invoke(app, ["export", str(tmp_path), "-f", "csv"])
    assert proc.exit_code == 2 and "--metrics-only" in proc.output


def test_missing_library_is_a_user_error(run_dir, tmp_path, monkeypatch):
    _, result = run_dir
    monkeypatch.setitem(sys.modules, "xarray", None)  # as if not installed
    with pytest.raises(UserError, match=r"--format netcdf needs xarray.*pip install"):
        export_result(result, tmp_path / "r.nc", "netcdf")
    assert list(tmp_path.iterdir()) == []  # no partial file


def test_cli_imports_no_export_library():
    code = ("import sys, ddmr.cli; print(sorted(m for m in ('pandas', 'xarray', 'mcap', "
            "'mcap_ros2', 'scipy.io', 'pyarrow', 'h5py') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


# --- summary.json units ----------------------------------------------------------------------

def _leaves(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaves(value, prefix + (key,))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield prefix + (key,)


def test_summary_units_cover_every_number(run_dir):
    _, result = run_dir
    data = files.summary(result, ddmr.compute_metrics(result))
    units = data["units"]
    assert units["t_final"] == "s" and units["final_state"]["phi_r_dot"] == "rad/s"
    assert units["metrics"]["rms_position_error"] == "m"
    assert units["metrics"]["ise_position"] == "m^2 s"
    assert units["metrics"]["thresholds"]["s_band"] == "rad/s"
    assert units["metrics"]["finite_time"]["outer_trans"] == {"x0": "m", "bound": "s",
                                                              "measured": "s"}
    missing = []
    for path in _leaves({k: data[k] for k in ("t_final", "final_state", "metrics")}):
        node = units
        for key in path:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, str):
            missing.append(".".join(path))
    assert not missing, missing
    assert "divergence" not in units and set(STATE_NAMES) == set(units["final_state"])


def test_summary_units_of_diverged_run():
    result = simulate(load_scenario(*DIVERGING))
    units = files.summary(result, {})["units"]
    assert units["divergence"] == {"time": "s",
                                   "value": result.signal_units()[result.divergence.signal]}


# --- overrides: a string or a list; validated copies -----------------------------------------

def test_a_string_override_is_one_override():
    one = load_scenario("thesis-circle", "reference.omega=2")
    assert one.reference.omega == 2.0
    assert one == load_scenario("thesis-circle", ["reference.omega=2"])
    assert load_scenario(one, "sim.t_final=1").sim.t_final == 1.0
    with pytest.raises(ScenarioError, match=r"override 3: expected a 'dotted.key=value'"):
        load_scenario("thesis-circle", [3])


def test_with_overrides_is_a_validated_copy():
    base = load_scenario("thesis-circle")
    copy = base.with_overrides("sim.t_final=2")
    assert copy.sim.t_final == 2.0 and base.sim.t_final == 10.0
    both = base.with_overrides(["sim.t_final=2", "robot.r=0.06"],
                               controller=ddmr.controller_config("kanayama+pid"))
    assert (both.robot.r, both.controller) == (0.06, ddmr.controller_config("kanayama+pid"))
    assert base.with_overrides(disturbance={"matched": {"amplitude": 1.0}}).disturbance \
        .matched.amplitude == 1.0
    with pytest.raises(ScenarioError, match=r"^thesis-circle: robot.r: must be positive"):
        base.with_overrides("robot.r=-1")
    with pytest.raises(ScenarioError, match=r"sim.t_final"):
        base.with_overrides(sim={"t_final": -1.0})
    with pytest.raises(ScenarioError, match=r"^bogus: not a scenario field"):
        base.with_overrides(bogus=1)
    assert base.with_overrides() == base and math.isfinite(base.robot.r)
