"""Comparison figures: several runs on one set of axes, one colour each, in the given order."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ddmr.analysis.figstyle import (STYLE, SYMBOL, finish, is_closed_loop, new_figure,
                                    plain_text, thin_path, trace, zoom_ylim)
from ddmr.analysis.metrics import tracking_errors
from ddmr.sim.results import SimResult

__all__ = ["plot_paths_overlay", "plot_errors_overlay", "plot_torques_overlay"]


def _labels(results: Sequence[SimResult], labels: Sequence[str] | None) -> list[str]:
    if labels is None:
        labels = [r.scenario.name for r in results]
    if len(labels) != len(results):
        raise ValueError(f"{len(labels)} labels for {len(results)} results")
    return [plain_text(lab) for lab in labels]  # names, drawn as they are


def plot_paths_overlay(results: Sequence[SimResult],
                       labels: Sequence[str] | None = None) -> Figure:
    """XY paths of several runs. Lines: one path per result (in order), then each distinct
    reference path (dashed black), then one start marker per result."""
    labels = _labels(results, labels)
    fig, (ax,) = new_figure(1, height=5.0, width=5.8)
    for i, (res, lab) in enumerate(zip(results, labels)):
        ax.plot(*thin_path(res.signal("x"), res.signal("y")), color=f"C{i % 10}", lw=1.3,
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
        ax.plot(res.signal("x")[:1], res.signal("y")[:1], "o", color=f"C{i % 10}", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    finish(ax, "y [m]", xlabel="x [m]", title="Paths")
    return fig


def plot_errors_overlay(results: Sequence[SimResult], labels: Sequence[str] | None = None, *,
                        log: bool = True) -> Figure:
    """Position error [m] (top) and heading error [rad] (bottom) of several runs; one line per
    result in each panel, in order."""
    labels = _labels(results, labels)
    fig, axes = new_figure(2)
    for i, (res, lab) in enumerate(zip(results, labels)):
        errors = tracking_errors(res)
        if errors is None:
            raise ValueError(f"run '{lab}' has no reference to track")
        for ax, err in zip(axes, errors):
            trace(ax, res.t, err, color=f"C{i % 10}", lw=1.2, label=lab)
    for ax, ylabel in zip(axes, ("position error [m]", "heading error [rad]")):
        if log:
            ax.set_yscale("log")
        finish(ax, ylabel, xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title("Tracking errors", fontsize=STYLE["font_size"] + 1)
    return fig


def plot_torques_overlay(results: Sequence[SimResult], labels: Sequence[str] | None = None,
                         *, settle: float = 0.5) -> Figure:
    """τ_r (top) and τ_l (bottom) [N m] of several runs, one line per result in order (whole
    runs). The y-range is fitted to t ≥ ``settle`` [s]; the start is off scale and its peak is
    in the title."""
    labels = _labels(results, labels)
    fig, axes = new_figure(2)
    for i, (res, lab) in enumerate(zip(results, labels)):
        for ax, name in zip(axes, ("tau_r", "tau_l")):
            trace(ax, res.t, res.signal(name), color=f"C{i % 10}", lw=1.0, alpha=0.85,
                  label=lab)
    for ax, name in zip(axes, ("tau_r", "tau_l")):
        tails = [r.signal(name)[r.t >= settle - 1e-12] for r in results]
        tails = [a for a in tails if a.size]
        if tails:
            zoom_ylim(ax, tails)
        peak = max((float(np.nanmax(np.abs(r.signal(name)))) for r in results), default=0.0)
        finish(ax, f"{SYMBOL[name]} [N m]", xlabel=None,
                title=f"{SYMBOL[name]}: y-range fitted to t ≥ {settle:g} s "
                      f"(peak |{SYMBOL[name]}| = {peak:.4g} N m)")
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    return fig
