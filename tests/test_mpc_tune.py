"""Tuning the MPC baseline (docs/mpc.md, docs/tuning.md): its declared weights searched through
the Python loop with the same objectives, samples, seeds and storage as the other laws; the
same seed gives the same trials, a rerun resumes, the front's and the comparison's scenario
files reproduce their objectives through `ddmr run`, and `compare --tuned` tunes the MPC."""

from __future__ import annotations

import csv
import json
import math
import tomllib
from pathlib import Path

import pytest

pytest.importorskip("casadi", reason="the MPC needs CasADi (pip install casadi)")

import numpy as np  # noqa: E402
import optuna  # noqa: E402
import pandas as pd  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from ddmr.cli import app  # noqa: E402
from ddmr.config import load_scenario, scenario_to_toml  # noqa: E402
from ddmr.config.mpc import MPC_GAINS, MPCController  # noqa: E402
from ddmr.errors import UserError  # noqa: E402
from ddmr.studies.tune import make_plan, open_study, run_search  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:controller type 'mpc':RuntimeWarning")
T_F = 0.5  # [s]: ten MPC solves of 50 ms per run, ~0.1 s
WEIGHTS = ("controller.q_pos", "controller.q_theta", "controller.q_speed",
           "controller.terminal")


@pytest.fixture(scope="module")
def short(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mpc-tune") / "short.toml"
    path.write_text(scenario_to_toml(load_scenario("thesis-circle", [f"sim.t_final={T_F}"])))
    return path


def _plan(short: Path, seed: int = 3, **kw):
    return make_plan("mpc", [load_scenario(str(short))],
                     objectives="final_position_error,energy", robust=("initial.x=-0.5:0.5",),
                     samples=2, seed=seed, **kw)


def _trials(url: str) -> list[tuple]:
    study = optuna.load_study(study_name="ddmr-tune", storage=url)
    return [(t.number, t.state.name, t.params, t.values) for t in study.get_trials()]


def test_declared_weights_match_the_controller_fields():
    fields = MPCController.model_fields
    for g in MPC_GAINS.gains:
        assert g.default == fields[g.name].default
        if g.search is not None:  # both ends valid values of the field, on a log scale
            assert g.scale == "log"
            MPCController(**{g.name: g.search[0]})
            MPCController(**{g.name: g.search[1]})
    searched = tuple(f"controller.{g.name}" for g in MPC_GAINS.gains if g.search)
    assert searched == WEIGHTS


def test_plan_searches_the_weights_and_bound_adds_or_refuses(short):
    plan = _plan(short)
    assert plan.controller == "mpc" and plan.scenarios[0].controller.type == "mpc"
    assert [(p.key, p.low, p.high, p.log, p.integer) for p in plan.params] == [
        ("controller.q_pos", 1.0, 1e4, True, False), ("controller.q_theta", 0.1, 1e3, True, False),
        ("controller.q_speed", 1e-4, 10.0, True, False),
        ("controller.terminal", 0.1, 1e3, True, False)]
    assert plan.defaults() == {"controller.q_pos": 100.0, "controller.q_theta": 10.0,
                               "controller.q_speed": 0.01, "controller.terminal": 10.0}
    more = _plan(short, bounds=("controller.horizon=5:15", "controller.r_tau=0.001:0.1"))
    added = {p.key: p for p in more.params}
    assert added["controller.horizon"].integer and added["controller.horizon"].default == 10
    assert added["controller.r_tau"].log and added["controller.r_tau"].default == 0.01
    with pytest.raises(UserError, match=r"controller.q_pos's valid values \[0, 1e\+12\] \(and "
                                        r"a log-scale gain needs LOW > 0\)"):
        _plan(short, bounds=("controller.q_pos=0:10",))
    with pytest.raises(UserError, match="controller.nope is not a gain of this controller; use "
                                        "one of controller.q_pos, "):
        _plan(short, bounds=("controller.nope=1:2",))


def test_a_scenario_that_runs_an_mpc_keeps_its_settings(short, tmp_path):
    own = tmp_path / "own.toml"
    own.write_text(scenario_to_toml(load_scenario("thesis-circle", [
        f"sim.t_final={T_F}", "controller.type=mpc", "controller.horizon=6", "controller.q_pos=50"])))
    plan = make_plan("mpc", [load_scenario(str(own))], objectives="final_position_error")
    assert plan.scenarios[0].controller.horizon == 6
    assert plan.defaults()["controller.q_pos"] == 50.0
    limited = load_scenario("thesis-circle", ["controller.torque_limit=2.5"])
    mpc = make_plan("mpc", [limited], objectives="energy").scenarios[0].controller
    assert mpc.torque_limit == 2.5 and mpc.horizon == 10


def test_same_seed_same_trials_and_a_rerun_resumes(short, tmp_path):
    plan = _plan(short)
    urls = [f"sqlite:///{tmp_path / f's{k}.db'}" for k in range(3)]
    for url in urls[:2]:
        stats = run_search(plan, url, 3, heartbeat=1.0)
        assert stats.trials == 3 and stats.runs == 3 * 2
    first = _trials(urls[0])
    assert first == _trials(urls[1]) and len(first) == 3
    assert all(state == "COMPLETE" and set(params) == set(WEIGHTS) and len(values) == 2
               and all(math.isfinite(v) for v in values) for _, state, params, values in first)
    assert run_search(plan, urls[0], 3, heartbeat=1.0).trials == 0  # nothing left to run
    extended = run_search(plan, urls[0], 4, heartbeat=1.0)  # a larger budget extends
    assert extended.trials == 1 and _trials(urls[0])[:3] == first
    run_search(_plan(short, seed=4), urls[2], 3, heartbeat=1.0)
    assert [p for _, _, p, _ in _trials(urls[2])] != [p for _, _, p, _ in first]


def test_ddmr_tune_mpc_writes_a_front_that_ddmr_run_reproduces(short, tmp_path):
    out = tmp_path / "tune"
    argv = ["tune", "mpc", "--scenario", str(short), "--objective",
            "final_position_error,energy", "--trials", "3", "--seed", "5", "--out", str(out),
            "--heartbeat", "1", "--quiet"]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    assert "mpc: 3 trial(s) run now, 3 feasible in the study" in result.output
    front = pd.read_csv(out / "front.csv")
    best = front[front.best_compromise].iloc[0]
    run = CliRunner().invoke(app, ["run", str(out / best["scenario_file"]),
                                   "--out", str(tmp_path / "r"), "--no-figures"])
    assert run.exit_code == 0, run.output
    metrics = json.loads((tmp_path / "r" / "summary.json").read_text())["metrics"]
    assert best["nominal_final_position_error"] == metrics["final_position_error"]
    assert best["nominal_energy"] == metrics["energy"]
    # no robust ranges, one sample: the search's objective is the nominal run's (no noise)
    assert best["cvar_final_position_error"] == metrics["final_position_error"]
    again = CliRunner().invoke(app, argv)  # the same command resumes: no new trial
    assert again.exit_code == 0 and "mpc: 0 trial(s) run now, 3 feasible" in again.output


@pytest.mark.parametrize(("args", "named"), [
    (["--bound", "controller.q_pos=0:10"],
     "--bound 'controller.q_pos=0:10': outside controller.q_pos's"),
    (["--bound", "controller.inner.k1=1:2"],
     "controller.inner.k1 is not a gain of this controller"),
    (["--bound", "controller.horizon=1:20"], "--bound 'controller.horizon=1:20': outside"),
    (["--objective", "energy,peak_current"],
     "--objective peak_current: an MPC's runs do not measure the drive metrics"),
    (["--constraint", "copper_loss<=3"],
     "--constraint copper_loss: an MPC's runs do not measure the drive metrics"),
])
def test_bad_mpc_options_exit_2_naming_them(short, tmp_path, args, named):
    opts = {"--objective": "energy", **dict(zip(args[::2], args[1::2]))}
    argv = ["tune", "mpc", "--scenario", str(short), "--trials", "2", "--out",
            str(tmp_path / "o")] + [a for kv in opts.items() for a in kv]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 2, result.output
    assert named in result.output and "Traceback" not in result.output
    assert not (tmp_path / "o").exists()  # refused before any run


def test_compare_thesis_tuned_includes_the_mpc():
    from ddmr.commands.compare import _selection

    configs, _ = _selection("thesis", None, None, True)
    assert configs["mpc"] == MPCController()


def test_compare_tuned_tunes_the_mpc_and_ddmr_run_reproduces_its_row(short, tmp_path):
    out = tmp_path / "cmp"
    result = CliRunner().invoke(app, [
        "compare", "--controllers", "thesis,mpc", "--scenario", "thesis-circle", "--set",
        f"sim.t_final={T_F}", "--no-figures", "--jobs", "1", "--quiet", "--tuned",
        "--tune-trials", "3", "--tune-samples", "2", "--seed", "7", "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = tomllib.loads((out / "tuned_gains.toml").read_text())
    mpc = data["controllers"]["mpc"]
    assert 0 <= mpc["trial"] < 3 and mpc["feasible_trials"] == 3
    assert set(mpc["gains"]) == {k.split(".")[1] for k in WEIGHTS}
    assert mpc["default_gains"]["q_pos"] == 100.0 and mpc["gains"]["q_pos"] != 100.0
    assert "| mpc | " in (out / "ranking.md").read_text()
    run = CliRunner().invoke(app, ["run", str(out / "tuned-scenarios" / "mpc.toml"),
                                   "--out", str(tmp_path / "r"), "--no-figures"])
    assert run.exit_code == 0, run.output
    metrics = json.loads((tmp_path / "r" / "summary.json").read_text())["metrics"]
    with open(out / "tuned" / "comparison.csv", newline="") as f:
        row = next(r for r in csv.DictReader(f) if r["controller"] == "mpc")
    assert float(row["final_position_error [m]"]) == metrics["final_position_error"]
    assert float(row["energy [J]"]) == metrics["energy"]
    tuned = load_scenario(str(out / "tuned-scenarios" / "mpc.toml")).controller
    assert tuned.q_pos == mpc["gains"]["q_pos"] and tuned.terminal == mpc["gains"]["terminal"]


def test_processes_give_the_serial_loop_s_metrics_in_order(short):
    from ddmr.studies.tune.mpc_runs import mpc_batch, mpc_jobs

    plan = _plan(short)
    variations = [{**plan.defaults(), **plan.sample(j)} for j in range(3)]
    serial = mpc_batch(plan.scenarios[0], variations, threads=1)
    shared = mpc_batch(plan.scenarios[0], variations, threads=2)
    assert mpc_jobs(2, 3) == 2 and mpc_jobs(8, 3) == 3 and mpc_jobs(1, 3) == 1
    assert serial.metric_names == shared.metric_names and "share_torque_limit" not in serial.metric_names
    np.testing.assert_array_equal(serial.metrics, shared.metrics)
    assert serial.seed_spawn_keys == shared.seed_spawn_keys == [(0,), (1,), (2,)]
    assert np.all(serial.bad_signal == -1) and np.all(np.isfinite(serial.metrics[:, 0]))
