"""Figures draw the run's own signals; run_figures picks the right set; the GIF animates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image, ImageChops

from ddmr.analysis import overlays, plots
from ddmr.analysis.animation import frame_indices, robot_outline, write_gif
from ddmr.config.schema import (
    CascadeController, CircleReference, OpenLoopController, Scenario, SimSettings,
)
from ddmr.sim import simulate


@pytest.fixture(scope="module")
def closed():
    return simulate(Scenario(name="cascade", controller=CascadeController(),
                             sim=SimSettings(t_final=1.5)))


@pytest.fixture(scope="module")
def closed2():
    return simulate(Scenario(name="omega2", controller=CascadeController(),
                             reference=CircleReference(omega=2.0), sim=SimSettings(t_final=1.5)))


@pytest.fixture(scope="module")
def open_loop():
    return simulate(Scenario(name="open", controller=OpenLoopController(torque_right=0.78),
                             sim=SimSettings(t_final=1.0)))


def _eq(line, x, y):
    np.testing.assert_array_equal(np.asarray(line.get_xdata(), dtype=float), x)
    np.testing.assert_array_equal(np.asarray(line.get_ydata(), dtype=float), y)


def _units_on_axes(fig):
    """Every panel: a y label with a bracketed unit, a grid, a legend (its own, or the
    figure's below it); the bottom panel an x label with a unit; the figure a title."""
    for ax in fig.axes:
        assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel()
        assert ax.xaxis.get_gridlines()[0].get_visible()
        assert ax.get_legend() is not None or fig.legends
    assert "[" in fig.axes[-1].get_xlabel()
    assert fig.axes[0].get_title()


def test_plot_states_closed_loop(closed):
    r = closed
    fig = plots.plot_states(r)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    ax_x, ax_y, ax_th = fig.axes
    _eq(ax_x.lines[0], r.t, r.signal("x"))
    _eq(ax_x.lines[1], r.t, r.signal("x_d"))
    _eq(ax_y.lines[0], r.t, r.signal("y"))
    _eq(ax_y.lines[1], r.t, r.signal("y_d"))
    _eq(ax_th.lines[0], r.t, r.signal("theta"))
    # θ_d is unwrapped: consecutive values never jump, and wrapping it back gives the report
    th_d = np.asarray(ax_th.lines[1].get_ydata())
    assert np.max(np.abs(np.diff(th_d))) < 0.1
    np.testing.assert_allclose(np.arctan2(np.sin(th_d), np.cos(th_d)),
                               np.arctan2(np.sin(r.signal("theta_d")),
                                          np.cos(r.signal("theta_d"))), atol=1e-12)
    assert ax_th.get_ylabel() == "θ [rad]" and fig.axes[-1].get_xlabel() == "t [s]"
    _units_on_axes(fig)


def test_plot_states_open_loop_has_wheel_angles(open_loop):
    r = open_loop
    fig = plots.plot_states(r)
    assert len(fig.axes) == 4
    assert len(fig.axes[0].lines) == 1
    _eq(fig.axes[2].lines[0], r.t, r.signal("theta"))
    _eq(fig.axes[3].lines[0], r.t, r.signal("phi_r"))
    _eq(fig.axes[3].lines[1], r.t, r.signal("phi_l"))


def test_plot_velocities(closed, open_loop):
    r = closed
    fig = plots.plot_velocities(r)
    ax_v, ax_w = fig.axes
    p = r.scenario.robot
    v = 0.5 * p.r * (r.signal("phi_r_dot") + r.signal("phi_l_dot"))
    w = 0.5 * p.r * (r.signal("phi_r_dot") - r.signal("phi_l_dot")) / p.D
    np.testing.assert_allclose(ax_v.lines[0].get_ydata(), v, rtol=1e-15)
    np.testing.assert_allclose(ax_w.lines[0].get_ydata(), w, rtol=1e-15)
    _eq(ax_v.lines[1], r.t, r.signal("v_c"))
    _eq(ax_v.lines[2], r.t, r.signal("v_d"))
    _eq(ax_w.lines[1], r.t, r.signal("omega_c"))
    _eq(ax_w.lines[2], r.t, r.signal("omega_d"))
    assert ax_v.get_ylabel() == "v [m/s]" and ax_w.get_ylabel() == "ω [rad/s]"
    ol = plots.plot_velocities(open_loop)
    assert [len(ax.lines) for ax in ol.axes] == [1, 1]


def test_plot_path(closed, open_loop):
    r = closed
    fig = plots.plot_path(r)
    (ax,) = fig.axes
    _eq(ax.lines[0], r.signal("x"), r.signal("y"))
    _eq(ax.lines[1], r.signal("x")[:1], r.signal("y")[:1])
    _eq(ax.lines[2], r.signal("x_d"), r.signal("y_d"))
    _eq(ax.lines[3], r.signal("x_d")[:1], r.signal("y_d")[:1])
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert len(plots.plot_path(open_loop).axes[0].lines) == 2


def test_plot_wheel_errors_and_rotations(closed, open_loop):
    r = closed
    (ax,) = plots.plot_wheel_errors(r).axes
    _eq(ax.lines[0], r.t, r.signal("e_r"))
    _eq(ax.lines[1], r.t, r.signal("e_l"))
    ax_r, ax_l = plots.plot_wheel_rotations(r).axes
    _eq(ax_r.lines[0], r.t, r.signal("phi_r"))
    _eq(ax_r.lines[1], r.t, r.signal("phi_r_d"))
    _eq(ax_l.lines[0], r.t, r.signal("phi_l"))
    _eq(ax_l.lines[1], r.t, r.signal("phi_l_d"))
    # e = φ_d − φ: the two figures are consistent
    np.testing.assert_allclose(r.signal("phi_r_d") - r.signal("phi_r"), r.signal("e_r"),
                               atol=1e-9)
    with pytest.raises(ValueError, match="e_r"):
        plots.plot_wheel_errors(open_loop)


def test_plot_torques_panels(closed):
    r = closed  # 1,501 samples: fewer than 4 x BAND_BUCKETS, so every sample is drawn
    fig = plots.plot_torques(r, settle=0.5)
    full, after, steady, last = fig.axes
    _eq(full.lines[0], r.t, r.tau[:, 0])
    _eq(full.lines[1], r.t, r.tau[:, 1])
    _eq(after.lines[0], r.t[1:], r.tau[1:, 0])
    _eq(after.lines[1], r.t[1:], r.tau[1:, 1])
    k = int(round(0.5 / r.scenario.sim.control_period))
    _eq(steady.lines[0], r.t[k:], r.tau[k:, 0])
    _eq(last.lines[0], r.t[-50:], r.tau[-50:, 0])
    _eq(last.lines[1], r.t[-50:], r.tau[-50:, 1])
    assert last.lines[0].get_drawstyle() == "steps-post"
    # the zoomed panels exclude the first sample's spike from their y-range
    assert after.get_ylim()[1] < abs(r.tau[0, 0])
    lo, hi = steady.get_ylim()
    assert lo <= r.tau[k:].min() and hi >= r.tau[k:].max()
    assert hi - lo < 1.2 * (r.tau[k:].max() - r.tau[k:].min()) + 1e-9
    # the first 0.1 s, every sample, in an inset of the first panel
    (inset,) = full.child_axes
    n = int(round(0.1 / r.scenario.sim.control_period)) + 1
    _eq(inset.lines[0], r.t[:n], r.tau[:n, 0])
    _eq(inset.lines[1], r.t[:n], r.tau[:n, 1])
    assert inset.get_title() == "first 0.1 s, every sample"
    # legends sit right of the panels, outside the data
    for ax in fig.axes:
        assert ax.get_legend().get_bbox_to_anchor().x0 > ax.get_window_extent().x1


def test_bands_draw_bucket_means_over_min_max_on_top():
    """A long chattering signal: its bucket mean as the line (above every band) and its
    per-bucket min and max as a light band of its colour; short signals stay sample by
    sample."""
    from matplotlib.collections import PolyCollection

    from ddmr.analysis.figstyle import BAND_BUCKETS, band_size, bands, bucket_stats, new_figure

    n = 10_001  # 10 s at 1 kHz
    t = np.arange(n) * 1e-3
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    right, left = 0.3 + 2.0 * sign, -0.2 + 0.5 * sign
    left[500] = np.nan
    k = band_size(n)
    assert k == n // BAND_BUCKETS == 25 and band_size(4 * BAND_BUCKETS - 1) == 1
    tm, mean, lo, hi = bucket_stats(t, right, k)
    assert tm.size == n // k and np.all(np.diff(tm) > 0)
    starts = np.arange(n // k) * n // (n // k)
    ends = np.r_[starts[1:], n]
    np.testing.assert_allclose(mean, [right[a:b].mean() for a, b in zip(starts, ends)])
    np.testing.assert_array_equal(lo, [right[a:b].min() for a, b in zip(starts, ends)])
    np.testing.assert_array_equal(hi, [right[a:b].max() for a, b in zip(starts, ends)])
    assert np.all(np.abs(mean - 0.3) < 2.0 / k + 1e-12)  # the chattering averages out
    assert np.all(np.isfinite(bucket_stats(t, left, k)[1]))  # a NaN sample is skipped
    fig, (ax,) = new_figure(1)
    assert bands(ax, [(t, right, {"color": "C0", "label": "a"}),
                      (t, left, {"color": "C3", "label": "b"})], label_bands=True) == k
    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(polys) == 2 and [line.get_label() for line in ax.lines] == ["a, mean", "b, mean"]
    assert min(line.get_zorder() for line in ax.lines) > max(c.get_zorder() for c in polys)
    assert all(c.get_alpha() < 0.5 for c in polys)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), mean)
    verts = polys[0].get_paths()[0].vertices
    assert verts[:, 1].max() == pytest.approx(2.3) and verts[:, 1].min() == pytest.approx(-1.7)
    fig, (ax,) = new_figure(1)
    assert bands(ax, [(t[:1000], right[:1000], {"color": "C0"})]) == 1
    _eq(ax.lines[0], t[:1000], right[:1000])


def test_log_floor():
    from ddmr.analysis.figstyle import LOG_FLOOR_MIN, clip_to_floor, log_floor

    assert log_floor([np.array([0.0, 3e-5, 1.0])]) == pytest.approx(1e-6)
    assert log_floor([np.array([3e-5, 1.0]), np.array([-1.0, 0.5])]) == pytest.approx(1e-6)
    assert log_floor([np.array([3e-5, 1.0, np.nan])]) is None  # nothing to clip
    assert log_floor([np.zeros(5)]) == LOG_FLOOR_MIN
    assert log_floor([np.array([0.0, 1e-20, 1.0])]) == LOG_FLOOR_MIN
    y = np.array([0.0, 1e-7, 0.5, np.nan])
    np.testing.assert_array_equal(clip_to_floor(y, 1e-6), [1e-6, 1e-6, 0.5, np.nan])
    assert clip_to_floor(y, None) is y


def test_plot_tracking_errors(closed, open_loop):
    r = closed
    fig = plots.plot_tracking_errors(r)
    ax_p, ax_h = fig.axes
    pos = np.hypot(r.signal("x_d") - r.signal("x"), r.signal("y_d") - r.signal("y"))
    dth = r.signal("theta_d") - r.signal("theta")
    head = np.abs(np.arctan2(np.sin(dth), np.cos(dth)))
    np.testing.assert_allclose(ax_p.lines[0].get_ydata(), pos, rtol=1e-14)
    np.testing.assert_allclose(ax_h.lines[0].get_ydata(), head, rtol=1e-9, atol=1e-14)
    assert ax_p.get_yscale() == "log"
    assert list(ax_p.lines[1].get_ydata()) == [0.01, 0.01]
    assert plots.plot_tracking_errors(r, log=False).axes[0].get_yscale() == "linear"
    with pytest.raises(ValueError):
        plots.plot_tracking_errors(open_loop)


def test_plot_sliding(closed):
    r = closed
    ax_in, ax_tr, ax_rot = plots.plot_sliding(r).axes
    _eq(ax_in.lines[0], r.t, r.signal("s_r"))
    _eq(ax_in.lines[1], r.t, r.signal("s_l"))
    _eq(ax_tr.lines[0], r.t, r.signal("s_outer_trans"))
    _eq(ax_rot.lines[0], r.t, r.signal("s_outer_rot"))
    assert ax_in.get_yscale() == "symlog"
    assert "[m/s]" in ax_tr.get_ylabel()


def test_overlays(closed, closed2, open_loop):
    runs = [closed, closed2]
    (ax,) = overlays.plot_paths_overlay(runs, ["a", "b"]).axes
    _eq(ax.lines[0], closed.signal("x"), closed.signal("y"))
    _eq(ax.lines[1], closed2.signal("x"), closed2.signal("y"))
    _eq(ax.lines[2], closed.signal("x_d"), closed.signal("y_d"))  # two distinct references
    _eq(ax.lines[3], closed2.signal("x_d"), closed2.signal("y_d"))
    (legend,) = ax.figure.legends  # below the axes, not over the paths
    assert [t.get_text() for t in legend.get_texts()][:2] == ["a", "b"]
    (ax,) = overlays.plot_paths_overlay([closed, closed]).axes
    assert len(ax.lines) == 2 + 1 + 2  # one shared reference

    ax_p, ax_h = overlays.plot_errors_overlay(runs, ["a", "b"]).axes
    for i, r in enumerate(runs):
        pos = np.hypot(r.signal("x_d") - r.signal("x"), r.signal("y_d") - r.signal("y"))
        np.testing.assert_allclose(ax_p.lines[i].get_ydata(), pos, rtol=1e-14)
    with pytest.raises(ValueError):
        overlays.plot_errors_overlay([closed, open_loop])

    fig = overlays.plot_torques_overlay(runs + [open_loop], ["a", "b", "c"])
    ax_r, zoom_r, ax_l, zoom_l = fig.axes
    n = int(round(0.1 / closed.scenario.sim.control_period)) + 1
    for i, r in enumerate(runs + [open_loop]):
        _eq(ax_r.lines[i], r.t, r.tau[:, 0])  # short runs: every sample
        _eq(ax_l.lines[i], r.t, r.tau[:, 1])
        _eq(zoom_r.lines[i], r.t[:n], r.tau[:n, 0])
        _eq(zoom_l.lines[i], r.t[:n], r.tau[:n, 1])
    peak = max(np.abs(r.tau[:, 0]).max() for r in runs + [open_loop])
    assert zoom_r.get_title().endswith(f"peak {peak:.4g} N m")
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["a", "b", "c"]
    with pytest.raises(ValueError, match="labels"):
        overlays.plot_torques_overlay(runs, ["only one"])


def test_run_figures_sets(closed, open_loop, tmp_path):
    figs = plots.run_figures(closed)
    assert list(figs) == ["states", "velocities", "path", "wheel_errors", "torques",
                          "tracking_errors", "wheel_rotations", "sliding"]
    assert all(isinstance(f, Figure) for f in figs.values())
    for fig in figs.values():
        _units_on_axes(fig)
    ol = plots.run_figures(open_loop)
    assert list(ol) == ["states", "velocities", "path"]
    for fig in ol.values():
        _units_on_axes(fig)
    assert len(ol["states"].axes) == 4
    paths = plots.save_figures(ol, tmp_path, dpi=150)
    assert [p.name for p in paths] == ["states.png", "velocities.png", "path.png"]
    with Image.open(paths[2]) as im:
        w, h = im.size
    fig_w, fig_h = ol["path"].get_size_inches()
    assert (w, h) == (round(fig_w * 150), round(fig_h * 150))
    assert not list(tmp_path.glob(".*"))  # no temporary files left


def test_long_lines_are_drawn_from_an_envelope_that_keeps_every_extreme():
    """Beyond MAX_LINE_POINTS a time series is drawn from per-bucket minima and maxima: in time
    order, every bucket's extremes kept (so the line's range and every peak are the signal's),
    a NaN-only stretch a gap; shorter lines are drawn as they are."""
    from ddmr.analysis.figstyle import MAX_LINE_POINTS, envelope, thin_path

    rng = np.random.default_rng(3)
    n = 1_000_001
    t = np.linspace(0.0, 1000.0, n)
    y = np.sin(t) + 0.05 * rng.standard_normal(n)
    y[123_456] = 9.0  # one spike
    y[600_000:600_500] = np.nan
    te, ye = envelope(t, y)
    assert MAX_LINE_POINTS // 4 < te.size <= 2 * MAX_LINE_POINTS
    assert np.all(np.diff(te) > 0)
    assert np.nanmax(ye) == 9.0 and np.nanmin(ye) == np.nanmin(y)
    idx = np.searchsorted(t, te)
    np.testing.assert_array_equal(ye, y[idx])  # only samples of the signal itself
    for a in range(0, n - 50_000, 50_000):  # coarse windows: the same range as the signal
        win = (te >= t[a]) & (te < t[a + 50_000])
        if np.isfinite(y[a:a + 50_000]).all():
            assert np.nanmax(ye[win]) >= np.max(y[a + 500:a + 49_500])
            assert np.nanmin(ye[win]) <= np.min(y[a + 500:a + 49_500])
    short_t, short_y = t[:MAX_LINE_POINTS], y[:MAX_LINE_POINTS]
    np.testing.assert_array_equal(envelope(short_t, short_y)[0], short_t)
    np.testing.assert_array_equal(envelope(short_t, short_y)[1], short_y)
    xp, yp = thin_path(np.cos(t), np.sin(t))
    assert xp.size <= MAX_LINE_POINTS + 1 and xp[-1] == np.cos(t[-1]) and yp[0] == 0.0


# --- animation ------------------------------------------------------------------------------
def test_frame_indices_follow_time(closed):
    r = closed  # 1.5 s at T = 1 ms
    idx = frame_indices(r, fps=20, speed=1.0)
    assert idx.size == int(1.5 / 0.05) + 1
    np.testing.assert_allclose(r.t[idx], 0.05 * np.arange(idx.size), atol=1e-12)
    capped = frame_indices(r, fps=1000, speed=1.0, max_frames=11)
    np.testing.assert_allclose(r.t[capped], 0.15 * np.arange(11), atol=1e-12)
    assert frame_indices(r, fps=10, speed=3.0).size == int(1.5 / 0.3) + 1


def test_robot_outline_geometry():
    D, r, a = 0.25, 0.05, 0.1
    body, right, left = robot_outline(1.0, 2.0, math.pi / 2, D, r, a)
    # heading +y: the right wheel sits at +x (y_body = −D maps to x = +D), left at −x
    np.testing.assert_allclose(right.mean(axis=0), [1.0 + D, 2.0], atol=1e-12)
    np.testing.assert_allclose(left.mean(axis=0), [1.0 - D, 2.0], atol=1e-12)
    assert body[:, 1].max() == pytest.approx(2.0 + 0.6 * D + a)
    assert body[:, 1].min() == pytest.approx(2.0 - 0.6 * D)


def test_write_gif(closed, tmp_path):
    path = tmp_path / "run.gif"
    out = write_gif(closed, path, fps=10, speed=1.0)
    assert out == path
    expected = frame_indices(closed, fps=10, speed=1.0).size
    assert expected == 16
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == expected
        im.seek(0)
        first = im.convert("RGB")
        im.seek(expected - 1)
        last = im.convert("RGB")
        assert im.info["duration"] == 100
    assert ImageChops.difference(first, last).getbbox() is not None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]  # temp file renamed


def test_write_gif_open_loop_without_trail(open_loop, tmp_path):
    path = write_gif(open_loop, tmp_path / "ol.gif", fps=5, speed=0.5, trail=False)
    with Image.open(path) as im:
        assert im.n_frames == int(1.0 / 0.1) + 1
