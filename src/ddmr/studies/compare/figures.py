"""The overlay figures of one scenario: which runs they show (at most ``MAX_FIGURE_LINES``)
and ``paths.png``, ``errors.png``, ``torques.png`` (``ddmr.analysis.plots`` overlays), with the
axes fitted to the runs that track when a shown run flies off."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .records import RunRecord

__all__ = ["MAX_FIGURE_LINES", "shown_controllers", "write_figures"]

MAX_FIGURE_LINES = 8  # runs per overlay figure (more are unreadable with 10 colours)


def shown_controllers(records: list[RunRecord], featured: Sequence[str]) -> list[str]:
    """Which runs the overlay figures show: the ``featured`` controllers, then the others in
    order of (finished-and-tracking first, time to stay within tolerance, final error)."""
    names = [r.controller for r in records]
    chosen = [n for n in featured if n in names][:MAX_FIGURE_LINES]

    def key(r: RunRecord) -> tuple:
        t = r.values["time_position_within"]
        e = r.values["final_position_error"]
        return (r.status != "ok", math.inf if t is None else t, math.inf if e is None else e)

    for r in sorted(records, key=key):
        if len(chosen) >= MAX_FIGURE_LINES:
            break
        if r.controller not in chosen:
            chosen.append(r.controller)
    return [n for n in names if n in chosen]


def _fit_paths(ax: Any, runs: list[Any], tracking: list[Any]) -> None:
    """Keep the path plot on the reference when a shown run went far away (> 3x its size)."""
    near = [(r.signal("x_d"), r.signal("y_d")) for r in runs]
    near += [(r.signal("x"), r.signal("y")) for r in tracking]
    lo_x, hi_x = min(x.min() for x, _ in near), max(x.max() for x, _ in near)
    lo_y, hi_y = min(y.min() for _, y in near), max(y.max() for _, y in near)
    size = max(hi_x - lo_x, hi_y - lo_y, 0.5)
    far = max(max(np.nanmax(np.abs(r.signal("x") - 0.5 * (lo_x + hi_x))),
                  np.nanmax(np.abs(r.signal("y") - 0.5 * (lo_y + hi_y)))) for r in runs)
    if far > 3.0 * size:
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(lo_x - 0.1 * size, hi_x + 0.1 * size)
        ax.set_ylim(lo_y - 0.1 * size, hi_y + 0.1 * size)
        ax.set_title("Paths (axes fitted to the reference and the runs that track it)")


def _fit_torques(axes: Sequence[Any], tracking: list[Any]) -> None:
    """Fit the torque axes to the tracking runs (after the t = 0 transient)."""
    for ax, name in zip(axes, ("tau_r", "tau_l")):
        tails = np.concatenate([r.signal(name)[r.t >= 0.5] for r in tracking])
        tails = tails[np.isfinite(tails)]
        if tails.size:
            lo, hi = float(tails.min()), float(tails.max())
            pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
            ax.set_ylim(lo - pad, hi + pad)
            ax.set_title(f"{ax.get_title()}; runs that diverged or lost track may be off "
                         "scale", fontsize=8)


def _fix_legends(figs: Mapping[str, Any]) -> None:
    for fig in figs.values():
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is not None:
                # loc="best" scans every line point: most of a figure's cost with 8 long runs
                legend.set_loc("upper right")


def write_figures(results: Mapping[str, Any], records: list[RunRecord], names: list[str],
                  directory: Path) -> dict[str, str]:
    """Overlay figures of the runs ``names`` (``results``: name -> ``SimResult``) written as
    ``directory/{paths,errors,torques}.png``; return kind -> path."""
    from ddmr.analysis.overlays import plot_errors_overlay, plot_paths_overlay, plot_torques_overlay
    from ddmr.sim.files import atomic_path

    directory.mkdir(parents=True, exist_ok=True)
    runs = [results[n] for n in names]
    status = {r.controller: r.status for r in records}
    figs = {"paths": plot_paths_overlay(runs, names),
            "errors": plot_errors_overlay(runs, names),
            "torques": plot_torques_overlay(runs, names)}
    tracking = [results[n] for n in names if status[n] == "ok"]
    _fit_paths(figs["paths"].axes[0], runs, tracking)
    if tracking and len(tracking) < len(runs):
        _fit_torques(figs["torques"].axes, tracking)
    _fix_legends(figs)
    paths = {}
    for kind, fig in figs.items():
        path = directory / f"{kind}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
        paths[kind] = str(path)
    return paths
