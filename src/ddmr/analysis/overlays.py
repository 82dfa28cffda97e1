"""Comparison figures: several runs on one set of axes, one colour each, in the given order.

Every figure has constrained layout and one legend below its axes (never over the data). A run
that diverged gets " (diverged at t = … s)" after its label and a dotted vertical line of its
colour at that time in each time panel (a cross at its last position in the path figure).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ddmr.analysis.figstyle import (STYLE, SYMBOL, band_size, bands, clip_to_floor, diverged_text,
                                    finish, floor_line, is_closed_loop, legend_below, log_axis,
                                    log_floor, mark_divergence, mark_path_end, new_figure,
                                    plain_text, thin_path, trace, zoom_ylim)
from ddmr.analysis.fmt import number
from ddmr.analysis.metrics import tracking_errors
from ddmr.sim.results import SimResult

__all__ = ["plot_paths_overlay", "plot_errors_overlay", "plot_torques_overlay"]

_BLOW_UP = 0.5  # [s] before a divergence: samples left out of a fitted y-range


def _labels(results: Sequence[SimResult], labels: Sequence[str] | None) -> list[str]:
    if labels is None:
        labels = [r.scenario.name for r in results]
    elif len(labels) != len(results):
        raise ValueError(f"{len(labels)} labels for {len(results)} results")
    labels = [plain_text(lab) for lab in labels]  # names, drawn as they are
    return [f"{lab} ({diverged_text(r)})" if r.divergence is not None else lab
            for r, lab in zip(results, labels)]


def _colour(i: int) -> str:
    return f"C{i % 10}"


def plot_paths_overlay(results: Sequence[SimResult],
                       labels: Sequence[str] | None = None) -> Figure:
    """XY paths of several runs. Lines: one path per result (in order), then each distinct
    reference path (dashed black), then one start marker per result, then a cross at the last
    finite position of each diverged run."""
    labels = _labels(results, labels)
    fig, (ax,) = new_figure(1, height=6.0, width=5.8)
    for i, (res, lab) in enumerate(zip(results, labels)):
        ax.plot(*thin_path(res.signal("x"), res.signal("y")), color=_colour(i), lw=1.3,
                label=lab)
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    for res in results:
        if not is_closed_loop(res):
            continue
        xd, yd = res.signal("x_d"), res.signal("y_d")
        if any(a.shape == xd.shape and np.array_equal(a, xd) and np.array_equal(b, yd)
               for a, b in seen):
            continue
        seen.append((xd, yd))
        ax.plot(*thin_path(xd, yd), label="reference" if len(seen) == 1 else None,
                **STYLE["reference"])
    for i, res in enumerate(results):
        ax.plot(res.signal("x")[:1], res.signal("y")[:1], "o", color=_colour(i), ms=5)
    for i, res in enumerate(results):
        mark_path_end(ax, res, _colour(i), None)
    ax.set_aspect("equal", adjustable="datalim")
    finish(ax, "y [m]", xlabel="x [m]", title="Paths", legend="below")
    return fig


def plot_errors_overlay(results: Sequence[SimResult], labels: Sequence[str] | None = None, *,
                        log: bool = True) -> Figure:
    """Position error [m] (top) and heading error [rad] (bottom) of several runs; one line per
    result in each panel, in order. On a log axis, values below ``figstyle.log_floor`` of the
    panel (0 among them: a run whose heading never leaves the reference) are drawn at that
    floor, and a dash-dotted line labelled with it follows the runs' lines."""
    labels = _labels(results, labels)
    errors = []
    for res, lab in zip(results, labels):
        err = tracking_errors(res)
        if err is None:
            raise ValueError(f"run '{lab}' has no reference to track")
        errors.append(err)
    fig, axes = new_figure(2)
    for j, (ax, ylabel, unit) in enumerate(zip(axes, ("position error [m]",
                                                      "heading error [rad]"), ("m", "rad"))):
        floor = log_floor([e[j] for e in errors]) if log else None
        drawn = [clip_to_floor(e[j], floor) for e in errors]
        for i, (res, y, lab) in enumerate(zip(results, drawn, labels)):
            trace(ax, res.t, y, color=_colour(i), lw=1.2, label=lab)
        floor_line(ax, floor, unit)
        if log:
            log_axis(ax, drawn)
        for i, res in enumerate(results):
            mark_divergence(ax, res, color=_colour(i), label=False)
        finish(ax, ylabel, xlabel=None, legend=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title("Tracking errors", fontsize=STYLE["font_size"] + 1)
    legend_below(fig, axes)
    return fig


def plot_torques_overlay(results: Sequence[SimResult], labels: Sequence[str] | None = None,
                         *, settle: float = 0.5, spike: float = 0.1,
                         fit_to: Sequence[SimResult] | None = None) -> Figure:
    """τ_r (top row) and τ_l (bottom row) [N m] of several runs.

    Left, the whole runs: one line per result in order, each the mean over buckets of k
    samples over its min–max band when the runs are longer than 4 × ``BAND_BUCKETS`` samples
    (lines on top of every band, so that no run's chattering hides another's), else the
    samples; the y-range is fitted to t ≥ ``settle`` [s] of the runs ``fit_to`` (default: all;
    a diverged run's last 0.5 s before it blew up left out). Right, every sample of the first
    ``spike`` [s] (the start-up spike): one line per result, the y-range and the peak |τ| in
    the title those of the runs that did not diverge.
    """
    labels = _labels(results, labels)
    fit_to = list(results if fit_to is None else fit_to)
    finished = [r for r in results if r.divergence is None] or list(results)
    fig, axes = new_figure(2, 2, height=5.8, width=7.2, sharex="col", width_ratios=(2.6, 1))
    k = band_size(max(r.t.size for r in results))
    dt = min((float(r.t[1] - r.t[0]) for r in results if r.t.size > 1), default=0.0)
    for row, name in enumerate(("tau_r", "tau_l")):
        main, zoom = axes[2 * row], axes[2 * row + 1]
        series = [(r.t, r.signal(name), {"color": _colour(i), "lw": 1.1, "label": lab})
                  for i, (r, lab) in enumerate(zip(results, labels))]
        bands(main, series, k=k, alpha=0.18)
        for i, r in enumerate(results):
            w = r.t <= spike + 1e-12
            zoom.plot(r.t[w], r.signal(name)[w], drawstyle="steps-post", color=_colour(i),
                      lw=1.0)
            mark_divergence(main, r, color=_colour(i), label=False, fit=False)
            mark_divergence(zoom, r, color=_colour(i), label=False, fit=False)
        _fit_window(main, fit_to, name, settle, np.inf)
        _fit_window(zoom, finished, name, 0.0, spike)
        peak = max(float(np.nanmax(np.abs(r.signal(name)))) for r in finished)
        how = f"{k * dt * 1e3:.3g} ms means over min–max bands" if k > 1 else "every sample"
        finish(main, f"{SYMBOL[name]} [N m]", xlabel=None, legend=None,
               title=f"{SYMBOL[name]}: {how}\ny-range fitted to t ≥ {settle:g} s"
                     + ("" if len(fit_to) == len(results) else " of the runs that track"))
        finish(zoom, "", xlabel=None, legend=None,
               title=f"first {spike:g} s\npeak {number(peak)} N m")
    for ax in axes[2:]:
        ax.set_xlabel("t [s]", fontsize=STYLE["font_size"])
    legend_below(fig, axes[:1])
    return fig


def _fit_window(ax, runs: Sequence[SimResult], name: str, t0: float, t1: float) -> None:
    """Fit the y-range to the samples at ``t0`` ≤ t ≤ ``t1`` [s] of ``runs`` (a diverged run's
    last ``_BLOW_UP`` seconds before its divergence left out)."""
    parts = []
    for r in runs:
        end = min(t1, r.divergence.time - _BLOW_UP) if r.divergence is not None else t1
        parts.append(r.signal(name)[(r.t >= t0 - 1e-12) & (r.t <= end + 1e-12)])
    parts = [a for a in parts if np.isfinite(a).any()]
    if parts:
        zoom_ylim(ax, parts)
