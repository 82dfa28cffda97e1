"""Plug-in controllers: the example package under examples/ runs like a built-in, registered by
a call or found through its entry point, in the Python API and through the CLI (run, compare,
sweep); its gains validate like a built-in's; it runs in fast mode bit-equal to exact mode; and
an edited plug-in never runs stale compiled code."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ddmr
from ddmr.config.registry import controller_config, register_controller
from ddmr.errors import ScenarioError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "ddmr-pd-plugin"
PACKAGE = EXAMPLE / "src" / "ddmr_pd_plugin"


@pytest.fixture(scope="module")
def pd_law():
    sys.path.insert(0, str(EXAMPLE / "src"))
    try:
        import ddmr_pd_plugin
    finally:
        sys.path.remove(str(EXAMPLE / "src"))
    register_controller(ddmr_pd_plugin.LAW, replace=True)
    return ddmr_pd_plugin.LAW


def _scenario(name: str, **overrides) -> ddmr.Scenario:
    sc = ddmr.load_scenario("thesis-circle", [f"{k}={v}" for k, v in overrides.items()])
    return sc.model_copy(update={"controller": controller_config(name)})


def test_registered_plugin_runs_by_name_and_validates_like_a_builtin(pd_law):
    assert "kanayama+pd" in ddmr.available_controllers()
    result = ddmr.simulate(_scenario("kanayama+pd"))
    m = ddmr.compute_metrics(result)
    assert not result.diverged and m["final_position_error"] < 0.01
    assert result.sliding == ("s_r", "s_l") and result.has("s_r")
    # the law's own equations: u = φ̈_d + k_d ė + k_p e through computed torque, s reported
    e = result.signal("e_r")
    e_dot = result.signal("phi_r_d_dot") - result.states[:, 5]
    np.testing.assert_allclose(result.signal("s_r"), e_dot + (225.0 / 30.0) * e, rtol=1e-12,
                               atol=1e-12)
    with pytest.raises(ScenarioError, match=r"controller.inner.kp: input should be greater"):
        ddmr.load_scenario("thesis-circle", ['controller.inner.law="pd"',
                                             "controller.inner.kp=-1"])
    with pytest.raises(ScenarioError, match=r"controller.inner.k1: unknown field"):
        ddmr.load_scenario("thesis-circle", ['controller.inner.law="pd"',
                                             "controller.inner.k1=2"])


def test_plugin_runs_in_fast_mode_bit_for_bit(pd_law):
    sc = _scenario("thesis-gftsm+pd", **{"sim.t_final": 2.0})
    variations = [{"initial.x": 0.1 * i, "initial.y": -0.05 * i} for i in range(13)]
    exact = ddmr.simulate_batch(sc, variations, workers=1)
    fast = ddmr.simulate_batch(sc, variations, mode="fast", workers=1)
    assert fast.lane_runs == 13
    np.testing.assert_array_equal(fast.metrics, exact.metrics)


def _installed(tmp_path: Path, package: Path) -> Path:
    """A site directory holding the example as pip would install it: the package and a
    .dist-info whose entry_points.txt names the law (what importlib.metadata reads)."""
    site = tmp_path / "site"
    shutil.copytree(package, site / "ddmr_pd_plugin")
    info = site / "ddmr_pd_plugin-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ddmr-pd-plugin\n"
                                   "Version: 0.1.0\n")
    (info / "entry_points.txt").write_text("[ddmr.controllers]\npd = ddmr_pd_plugin:LAW\n")
    return site


def _ddmr(args, site: Path, cache: Path | None, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m ddmr args`` with the plug-in installed; compiled code in ``cache`` (None:
    this process's cache, so that only what involves the plug-in compiles)."""
    from ddmr.kernel.cache import cache_root

    env = dict(os.environ, PYTHONPATH=str(site), MPLBACKEND="Agg",
               NUMBA_CACHE_DIR=str(cache if cache is not None else cache_root()))
    return subprocess.run([sys.executable, "-m", "ddmr", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)


def test_entry_point_plugin_through_the_cli(tmp_path):
    site = _installed(tmp_path, PACKAGE)
    cache = None
    toml = tmp_path / "pd.toml"
    toml.write_text('name = "pd-circle"\n[sim]\nt_final = 4.0\n[controller]\ntype = "cascade"\n'
                    '[controller.outer]\nlaw = "kanayama"\n[controller.inner]\nlaw = "pd"\n'
                    'kp = 400.0\nkd = 40.0\n')
    out = _ddmr(["controllers"], site, cache, tmp_path)
    assert out.returncode == 0 and "pd " in out.stdout and "plug-in: ddmr_pd_plugin" in out.stdout
    out = _ddmr(["run", str(toml), "--no-figures", "--out", str(tmp_path / "run")], site, cache,
                tmp_path)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["metrics"]["final_position_error"] < 0.01
    out = _ddmr(["compare", "--controllers", "kanayama+pd,kanayama+computed-torque",
                 "--scenario", str(toml), "--out", str(tmp_path / "cmp"), "--no-figures"],
                site, cache, tmp_path)
    assert out.returncode == 0, out.stderr
    assert "kanayama+pd" in (tmp_path / "cmp" / "comparison.csv").read_text()
    out = _ddmr(["sweep", str(toml), "--runs", "16", "--seed", "1", "--vary",
                 "initial.x=-0.5:0.5", "--out", str(tmp_path / "sw"), "--no-progress"],
                site, cache, tmp_path)
    assert out.returncode == 0, out.stderr
    assert "16 runs" in out.stdout and "0 diverged" in out.stdout


def test_an_edited_plugin_never_runs_stale(tmp_path):
    """The compiled loop of a composition with a plug-in is keyed on the plug-in's sources: edit
    the law and the next run compiles and runs the new code (same cache directory)."""
    site = _installed(tmp_path, PACKAGE)
    cache = None
    args = ["run", "thesis-circle", "--no-figures", "--set", 'controller.inner.law="pd"',
            "--set", "sim.t_final=1.0", "--out", str(tmp_path / "run")]

    def final_error():
        out = _ddmr(args, site, cache, tmp_path)
        assert out.returncode == 0, out.stderr
        return json.loads((tmp_path / "run" / "summary.json").read_text())[
            "metrics"]["final_position_error"]

    before = final_error()
    source = site / "ddmr_pd_plugin" / "__init__.py"
    text = source.read_text()
    source.write_text(text.replace("u_r = acc_r + kd * e_r_dot + kp * e_r",
                                   "u_r = acc_r + kd * e_r_dot + 0.5 * kp * e_r"))
    after = final_error()
    assert after != before and math.isfinite(after)
    source.write_text(text)
    assert final_error() == before  # and back again


def test_a_law_without_lanes_takes_the_exact_loop_and_says_so_once(pd_law):
    import dataclasses
    import warnings

    no_lanes = dataclasses.replace(pd_law, name="pd-no-lanes", lanes=False)
    register_controller(no_lanes, replace=True)
    sc = _scenario("kanayama+pd-no-lanes", **{"sim.t_final": 0.5})
    variations = [{"initial.x": 0.05 * i} for i in range(13)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fast = ddmr.simulate_batch(sc, variations, mode="fast", workers=1)
        ddmr.simulate_batch(sc, variations, mode="fast", workers=1)
    said = [w for w in caught if "lanes=False" in str(w.message)]
    assert len(said) == 1 and "kanayama+pd-no-lanes" in str(said[0].message)
    assert fast.lane_runs == 0
    np.testing.assert_array_equal(fast.metrics,
                                  ddmr.simulate_batch(sc, variations, workers=1).metrics)
