"""Every figure ddmr draws for a run, a comparison and a sweep keeps its titles, labels, tick
labels and legends inside the canvas and its legends off the data; diverged and lost runs are
marked; a log panel shows runs whose error is 0; drawing a comparison's figures warns
nothing."""

from __future__ import annotations

import warnings

import numpy as np
import pyarrow.parquet as pq
import pytest
from matplotlib.transforms import Bbox

from ddmr.analysis import plots
from ddmr.config import load_scenario
from ddmr.config.params import RobotParams
from ddmr.config.registry import controller_config
from ddmr.config.schema import OpenLoopController, Scenario, SimSettings
from ddmr.sim import simulate
from ddmr.studies import compare as cmp
from ddmr.studies.compare import figures as cmp_figures
from ddmr.studies.compare.plan import with_controller
from ddmr.studies.compare.records import make_record
from ddmr.studies.sweep import figures as sweep_figures
from ddmr.studies.sweep import plan_from_options, run_sweep
from ddmr.studies.sweep.summary import SUMMARY_METRICS

T_FINAL = 2.0  # [s] 2,001 samples: long enough for the torque panels' bands

# a controller that believes the wheel inertia is 1000x larger: diverges within 2 periods
WRONG_MODEL = RobotParams(I_w=1000 * RobotParams().I_w)


def _controllers() -> dict:
    return {"thesis": controller_config("thesis"),
            "kanayama+pid": controller_config("kanayama+pid"),
            "wrong-model": controller_config("thesis", model=WRONG_MODEL)}


def _scenarios() -> list:
    line = next(s for s in cmp.thesis_scenarios() if s.name == "line")
    return [load_scenario("thesis-circle", [f"sim.t_final={T_FINAL}"]),
            line.model_copy(update={"sim": line.sim.model_copy(update={"t_final": T_FINAL})})]


@pytest.fixture(scope="module")
def compared():
    """scenario -> (results by controller, records): thesis ok on the circle and lost on the
    line (its heading error stays exactly 0 there), kanayama+pid ok, wrong-model diverged."""
    out = {}
    for sc in _scenarios():
        results = {n: simulate(with_controller(sc, c)) for n, c in _controllers().items()}
        records = [make_record(sc.name, n, r, cmp.DEFAULT_LOST_TOL) for n, r in results.items()]
        out[sc.name] = (results, records)
    return out


@pytest.fixture(scope="module")
def run_results(compared):
    open_loop = simulate(Scenario(name="open", controller=OpenLoopController(torque_right=0.78),
                                  sim=SimSettings(t_final=1.0)))
    results = compared["thesis-circle"][0]
    slipping = simulate(load_scenario("thesis-circle-slip", ["sim.t_final=2"]))
    return {"closed": results["thesis"], "diverged": results["wrong-model"],
            "open": open_loop, "slipping": slipping}


def _text_artists(fig):
    """(what, artist) of every non-empty title, axis label and legend of ``fig`` and its
    insets; tick labels are checked through each axis's tight bbox."""
    found = [("suptitle", fig._suptitle)] if fig._suptitle is not None else []
    found += [("figure legend", leg) for leg in fig.legends]
    for ax in fig.axes + [c for a in fig.axes for c in a.child_axes]:
        if not ax.get_visible():
            continue
        found += [("title", t) for t in (ax.title, ax._left_title, ax._right_title)
                  if t.get_text()]
        found += [("axis label", a.label) for a in (ax.xaxis, ax.yaxis) if a.label.get_text()]
        if ax.get_legend() is not None:
            found.append(("legend", ax.get_legend()))
    return found


def assert_inside(fig, name: str) -> int:
    """Every title, label, tick label and legend lies inside the canvas (1 px tolerance) and
    no legend covers a panel; returns how many artists were checked."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    canvas = fig.bbox.padded(1.0)
    checked = 0
    for what, artist in _text_artists(fig):
        ext = artist.get_window_extent(renderer)
        text = getattr(artist, "get_text", lambda: "")()
        assert canvas.contains(ext.x0, ext.y0) and canvas.contains(ext.x1, ext.y1), \
            f"{name}: {what} {text!r} at {ext} leaves the canvas {fig.bbox}"
        checked += 1
        if "legend" in what:
            for ax in fig.axes:
                overlap = Bbox.intersection(ext, ax.get_window_extent(renderer))
                assert overlap is None or overlap.width * overlap.height <= 1.0, \
                    f"{name}: {what} covers a panel"
    for ax in fig.axes + [c for a in fig.axes for c in a.child_axes]:
        for axis in (ax.xaxis, ax.yaxis):
            if not ax.get_visible():
                continue
            ext = axis.get_tightbbox(renderer)  # drawn tick labels, label and offset text
            if ext is not None:
                assert canvas.contains(ext.x0, ext.y0) and canvas.contains(ext.x1, ext.y1), \
                    f"{name}: tick labels of {axis.axis_name} at {ext} leave the canvas"
                checked += 1
    return checked


def test_run_figures_inside_the_canvas(run_results):
    counts = {}
    for kind, result in run_results.items():
        for stem, fig in plots.run_figures(result).items():
            assert fig.get_layout_engine() is not None
            counts[f"{kind}/{stem}"] = assert_inside(fig, f"{kind}/{stem}")
    assert len(counts) == 8 + 8 + 3 + 9  # the slipping run adds slip.png
    assert min(counts.values()) >= 5  # a title, labels, a legend and both axes at least


def test_comparison_figures_inside_the_canvas_and_silent(compared, tmp_path):
    for scenario, (results, records) in compared.items():
        names = list(results)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            figs = cmp_figures.overlay_figures(results, records, names)
            for kind, fig in figs.items():
                assert_inside(fig, f"{scenario}/{kind}")
            # only runs whose heading error is 0 on a log axis: no "no positive values"
            lone = cmp_figures.overlay_figures(results, records, ["thesis"]) \
                if scenario == "line" else {}
            for kind, fig in lone.items():
                assert_inside(fig, f"{scenario}/thesis only/{kind}")
            written = cmp_figures.write_figures(results, records, names, tmp_path / scenario)
        assert [str(w.message) for w in caught] == []
        assert sorted(written) == ["errors", "paths", "torques"]


def test_diverged_and_lost_runs_are_marked(compared, run_results):
    results, records = compared["line"]
    div = results["wrong-model"].divergence
    assert div is not None and div.time < 0.01
    figs = cmp_figures.overlay_figures(results, records, list(results))
    marked = f"wrong-model (diverged at t = {div.time:.4g} s)"
    for kind, fig in figs.items():
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert labels[:3] == ["thesis (lost track)", "kanayama+pid", marked], kind
    for ax in figs["errors"].axes + figs["torques"].axes:  # a dotted line at the divergence
        assert any(list(line.get_xdata()) == [div.time, div.time] for line in ax.lines)
    crosses = [line for line in figs["paths"].axes[0].lines if line.get_marker() == "X"]
    assert len(crosses) == 1
    single = plots.run_figures(run_results["diverged"])
    text = f"diverged at t = {div.time:.4g} s ({div.signal})"
    for stem in ("states", "torques", "tracking_errors"):
        for ax in single[stem].axes:
            assert text in [t.get_text() for t in ax.get_legend().get_texts()], stem
    # the y-range of a time panel is fitted to the samples before the blow-up
    tau = run_results["diverged"].tau
    lo, hi = single["torques"].axes[0].get_ylim()
    assert lo <= tau[0].min() and hi >= tau[0].max() and lo > tau[-1].min()


def test_log_heading_panel_shows_a_run_whose_error_is_zero(compared):
    results, records = compared["line"]
    heading = results["thesis"].signal("theta")
    assert np.all(heading == 0.0)  # the thesis law never turns on the straight line
    fig = cmp_figures.overlay_figures(results, records, ["thesis"])["errors"]
    ax = fig.axes[1]
    assert ax.get_yscale() == "log"
    floor_lines = [line for line in ax.lines if "drawn here" in line.get_label()]
    assert len(floor_lines) == 1
    floor = floor_lines[0].get_ydata()[0]
    drawn = np.asarray(ax.lines[0].get_ydata(), dtype=float)
    assert np.all(drawn == floor) and floor > 0  # every 0 drawn at the floor, on screen
    lo, hi = ax.get_ylim()
    assert lo < floor < hi


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    scenario = load_scenario("thesis-disturbed", ["sim.t_final=0.5"])
    plan = plan_from_options(scenario, runs=4, seed=3, vary=["initial.x=-0.3:0.3"],
                             grid=[f"controller.model.I_w={RobotParams().I_w},"
                                   f"{WRONG_MODEL.I_w}"], chunk_size=8, mode="exact")
    out = tmp_path_factory.mktemp("sweep")
    run_sweep(plan, out, workers=1, progress=False)
    return plan, out, pq.read_table(out / "runs.parquet").to_pandas()


def test_sweep_writes_a_table_per_grid_point(sweep):
    import pandas as pd

    plan, out, df = sweep
    table = pd.read_csv(out / "grid_points.csv")
    assert list(table["grid_point"]) == [0, 1] and list(table["runs"]) == [4, 4]
    assert list(table["diverged"]) == [0, 4]  # the 1000x inertia diverges every run
    assert list(table["controller.model.I_w"]) == [RobotParams().I_w, WRONG_MODEL.I_w]
    ok = df[df["grid_point"] == 0]["final_position_error"].to_numpy()
    assert table.loc[0, "final_position_error_mean"] == pytest.approx(ok.mean(), rel=1e-12)
    assert table.loc[0, "final_position_error_median"] == pytest.approx(np.median(ok))
    assert table.loc[0, "final_position_error_p95"] == pytest.approx(np.percentile(ok, 95))
    assert np.isnan(table.loc[1, "final_position_error_mean"])  # no run finished
    assert {f"{m}_{s}" for m in SUMMARY_METRICS for s in ("mean", "median", "p95")} \
        <= set(table.columns)
    md = (out / "grid_points.md").read_text()
    assert f"| 1 | {WRONG_MODEL.I_w} | 4 | 4 | 0 | — / — / — |" in md  # runs, diverged, lost
    summary = (out / "summary.md").read_text()
    assert "[grid_points.csv](grid_points.csv)" in summary
    assert "](vs_controller.model.I_w.png)" in summary and "](vs_initial.x.png)" in summary
    for name in ("vs_controller.model.I_w.png", "vs_initial.x.png", "final_errors.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_figures_inside_the_canvas(sweep):
    plan, _, df = sweep
    fig = sweep_figures.metric_figure(df, "initial.x", grid_levels=None, grid=False)
    assert_inside(fig, "vs initial.x")
    ax = fig.axes[0]  # final position error: every finished run a dot, diverged a cross
    dots = ax.lines[0]
    assert len(dots.get_xdata()) == int((~df["diverged"]).sum())
    crosses = [line for line in ax.lines if line.get_marker() == "x"]
    assert len(crosses) == 1 and len(crosses[0].get_xdata()) == int(df["diverged"].sum())
    grid = plan.grid[0]
    fig = sweep_figures.metric_figure(df, grid.key, grid_levels=list(grid.values), grid=True)
    assert_inside(fig, f"vs {grid.key}")
    for col in ("final_position_error", "time_position_within"):
        hist = sweep_figures.histogram_figure(df, col, f"{col} [m]", col)
        if hist is not None:
            assert_inside(hist, f"histogram {col}")
