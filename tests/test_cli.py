"""`ddmr run`, `ddmr show`, `ddmr scenarios`, mostly as real subprocesses (exit codes, stderr)."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys

import h5py
import matplotlib.pyplot as plt
import pytest
from typer.testing import CliRunner

from ddmr.cli import app
from ddmr.analysis.metrics import compute_metrics
from ddmr.kernel.model.dynamics import STATE_NAMES
from ddmr.config import builtin_description, builtin_names, load_scenario, load_scenario_text
from ddmr.sim import simulate

DDMR = [sys.executable, "-c", "from ddmr.cli import main; main()"]
SHORT = "sim.t_final=0.05"  # [s] keeps each subprocess run well under a second of simulation


@pytest.fixture(scope="module", autouse=True)
def warm_numba_cache():
    """Compile (and cache on disk) the kernel and metrics once, so subprocesses load them."""
    compute_metrics(simulate(load_scenario("thesis-circle", [SHORT])))


def ddmr(*args, stdin=None, cwd=None):
    return subprocess.run(DDMR + list(args), input=stdin, capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def _check_run_dir(out_dir, name, stdout):
    """A `run` of built-in ``name`` shortened by SHORT wrote its files into ``out_dir``."""
    assert stdout.startswith(f"{name}: simulated 0.05 s (51 samples)")
    with h5py.File(out_dir / "result.h5", "r") as f:
        recorded = load_scenario_text(f.attrs["scenario_toml"])
        assert f["traces/t"].shape == (51,)
    assert recorded == load_scenario(name, [SHORT])
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["scenario"] == name and summary["diverged"] is False
    assert list(summary["final_state"]) == list(STATE_NAMES)
    assert sorted(p.name for p in out_dir.iterdir() if p.name.startswith(".")) == []


@pytest.mark.parametrize("name", builtin_names())
def test_show_then_run_round_trips(name, tmp_path):
    # in-process for speed; the real pipe between two processes is tested below
    runner = CliRunner()
    show = runner.invoke(app, ["show", name])
    assert show.exit_code == 0, show.output
    assert load_scenario_text(show.stdout) == load_scenario(name)
    run = runner.invoke(app, ["run", "-", "--set", SHORT, "--out", str(tmp_path),
                              "--no-figures"], input=show.stdout)
    assert run.exit_code == 0, run.output
    _check_run_dir(tmp_path, name, run.stdout)
    assert not any(p.suffix == ".png" for p in tmp_path.iterdir())
    if name.startswith("thesis"):
        assert "final position error" in run.stdout
    else:
        assert "final position error" not in run.stdout


@pytest.mark.parametrize("name", ["open-loop-cw", "thesis-disturbed"])
def test_show_piped_into_run_between_processes(name, tmp_path):
    shell = (f"{shlex.join(DDMR)} show {name} | "
             f"{shlex.join(DDMR)} run - --set {SHORT} --out {tmp_path}")
    result = subprocess.run(["bash", "-o", "pipefail", "-c", shell], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    _check_run_dir(tmp_path, name, result.stdout)
    assert (tmp_path / "path.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_scenarios_lists_every_builtin_with_description():
    result = ddmr("scenarios")
    assert result.returncode == 0
    lines = result.stdout.splitlines()
    assert len(lines) == len(builtin_names())
    for line, name in zip(lines, builtin_names()):
        assert line.split()[0] == name
        assert line.endswith(builtin_description(name))


BAD_FILES = {
    "wrong-type.toml": ('[robot]\nr = "big"\n', "robot.r: input should be a valid number"),
    "negative-radius.toml": ("[robot]\nr = -0.05\n", "robot.r: must be positive and finite"),
    "nan.toml": ("[initial]\ntheta = nan\n", "initial.theta: input should be a finite number"),
    "unknown-key.toml": ('[controller]\ntype = "cascade"\n[controller.inner]\nk9 = 1.0\n',
                         "controller.inner.k9: unknown field"),
    "broken.toml": ('name = "x"\n[sim]\nt_final = = 3\n', "line 3"),
}


@pytest.mark.parametrize("fname", sorted(BAD_FILES))
def test_malformed_file_exits_2_with_one_line(fname, tmp_path):
    text, expected = BAD_FILES[fname]
    path = tmp_path / fname
    path.write_text(text)
    result = ddmr("run", str(path), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    assert expected in result.stderr and str(path) in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()  # nothing is written for a rejected scenario


@pytest.mark.parametrize("args, expected", [
    (["run", "/nonexistent/s.toml"], "/nonexistent/s.toml: no such file"),
    (["run", "thesis-cirlce"], "unknown scenario 'thesis-cirlce'"),
    (["run", "--set", "robot.r"], "expected dotted.key=value"),
    (["show", "thesis-circle", "--set", "controller.inner.rho=3"],
     "controller.inner.rho: must be a positive even integer, got 3"),
    (["run", "-"], "<stdin>: robot.D: must be positive and finite, got 0.0"),
])
def test_user_mistakes_exit_2_with_one_line(args, expected):
    result = ddmr(*args, stdin="[robot]\nD = 0.0\n")
    assert result.returncode == 2
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    assert expected in result.stderr
    assert "Traceback" not in result.stderr


def test_out_that_is_a_file_exits_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = ddmr("run", "open-loop-cw", "--set", SHORT, "--out", str(blocker))
    assert result.returncode == 2 and "exists and is not a directory" in result.stderr
    assert "Traceback" not in result.stderr


def test_default_scenario_and_output_dir(tmp_path):
    result = ddmr("run", "--set", SHORT, "--no-figures", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "runs" / "thesis-circle" / "summary.json").read_text())
    assert summary["scenario"] == "thesis-circle"
    assert summary["t_final"] == pytest.approx(0.05)


def test_divergent_run_exits_3_and_keeps_partial_results(tmp_path):
    # 1e6 N m (the largest torque a scenario takes) on each wheel of a 12 g robot drives the
    # wheel speeds past the kernel's 1e10 rad/s limit
    result = ddmr("run", "open-loop-forward", "--out", str(tmp_path), "--set", "sim.t_final=1",
                  "--set", "controller.torque_right=1e6", "--set", "controller.torque_left=1e6",
                  "--set", "robot={m_c=0.01, m_w=0.001, I_w=1e-6}")
    assert result.returncode == 3
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "signal 'phi_r_dot'" in result.stderr and "at t = " in result.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["diverged"] is True
    assert summary["divergence"]["signal"] == "phi_r_dot"
    t_div = summary["divergence"]["time"]
    assert 0.0 < t_div < 1.0
    assert f"t = {t_div:.6g} s" in result.stderr
    with h5py.File(tmp_path / "result.h5", "r") as f:
        assert f.attrs["status"] == "diverged"
        n = f["traces/t"].shape[0]
        assert f["traces/t"][-1] == pytest.approx(t_div)
        assert abs(f["traces/phi_r_dot"][-1]) > 1e10
    assert 1 < n < 1001
    assert any(p.suffix == ".png" for p in tmp_path.iterdir())


def test_animate_writes_gif_and_closes_figures(tmp_path):
    plt.close("all")
    runner = CliRunner()
    result = runner.invoke(app, ["run", "open-loop-ccw", "--set", "sim.t_final=0.2",
                                 "--out", str(tmp_path), "--animate"])
    assert result.exit_code == 0, result.output
    gif = tmp_path / "robot.gif"
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    pngs = sorted(p for p in tmp_path.iterdir() if p.suffix == ".png")
    assert pngs and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert plt.get_fignums() == []
    assert f"wrote {tmp_path}/:" in result.output and "robot.gif" in result.output
