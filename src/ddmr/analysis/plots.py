"""Per-run and comparison figures in the style of the thesis's chapter 5.

Every function takes ``SimResult`` objects and returns a ``matplotlib.figure.Figure`` built
without pyplot on its own Agg canvas (no global backend switch, no figure registry, nothing is
shown; figures are freed when dropped). Lines are drawn in a fixed order,
documented per function, so that callers and tests can find them in ``ax.lines``. Angles that
the reference reports wrapped into (−π, π] (θ_d) are unwrapped before plotting so they can be
compared with the continuous heading θ.

Figures are sized for 150 dpi; ``save_figures`` writes a dict of them as PNG.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ddmr.analysis.metrics import tracking_errors
from ddmr.sim.results import SimResult

__all__ = [
    "STYLE", "plot_states", "plot_velocities", "plot_path", "plot_wheel_errors", "plot_torques",
    "plot_tracking_errors", "plot_wheel_rotations", "plot_sliding", "plot_paths_overlay",
    "plot_errors_overlay", "plot_torques_overlay", "run_figures", "save_figures",
    "unwrap_reference_heading",
]

# One look for every figure: actual signals solid, desired/reference dashed black, commanded
# dash-dotted; right wheel blue, left wheel red.
STYLE = {
    "actual": {"color": "C0", "lw": 1.4},
    "reference": {"color": "k", "ls": "--", "lw": 1.1},
    "command": {"color": "C1", "ls": "-.", "lw": 1.1},
    "right": {"color": "C0", "lw": 1.2},
    "left": {"color": "C3", "lw": 1.2},
    "right_ref": {"color": "C0", "ls": "--", "lw": 1.0, "alpha": 0.8},
    "left_ref": {"color": "C3", "ls": "--", "lw": 1.0, "alpha": 0.8},
    "tolerance": {"color": "0.4", "ls": ":", "lw": 1.0},
    "font_size": 9,
    "column_width": 6.4,  # [in]
    "panel_height": 2.1,  # [in]
}

_SYMBOL = {
    "x": "x", "y": "y", "theta": "θ", "phi_r": "φ_r", "phi_l": "φ_l", "v": "v", "omega": "ω",
    "x_d": "x_d", "y_d": "y_d", "theta_d": "θ_d", "v_d": "v_d", "omega_d": "ω_d",
    "v_c": "v_c", "omega_c": "ω_c", "tau_r": "τ_r", "tau_l": "τ_l", "e_r": "e_r", "e_l": "e_l",
    "s_r": "s_r", "s_l": "s_l", "phi_r_d": "φ_rd", "phi_l_d": "φ_ld",
    "s_outer_trans": "s_trans", "s_outer_rot": "s_rot",
}


# --- helpers --------------------------------------------------------------------------------
def _figure(n_rows: int, n_cols: int = 1, *, height: float | None = None,
            width: float | None = None, sharex: bool = True) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(width or STYLE["column_width"],
                          height or STYLE["panel_height"] * n_rows + 0.5),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, sharex=sharex, squeeze=False).ravel().tolist()
    return fig, axes


def _finish(ax: Axes, ylabel: str, *, xlabel: str | None = "t [s]",
            title: str | None = None) -> None:
    size = STYLE["font_size"]
    ax.set_ylabel(ylabel, fontsize=size)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=size)
    if title:
        ax.set_title(title, fontsize=size + 1)
    ax.tick_params(labelsize=size - 1)
    ax.grid(True, alpha=0.35)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=size - 1, loc="best", framealpha=0.8)


def _label(result: SimResult, name: str) -> str:
    return f"{_SYMBOL.get(name, name)} [{result.signal_units()[name]}]"


def _has(result: SimResult, *names: str) -> bool:
    return all(result.has(n) for n in names)


def _is_closed_loop(result: SimResult) -> bool:
    return _has(result, "x_d", "y_d")


def _title(result: SimResult, what: str) -> str:
    name = result.scenario.name
    return f"{what} — {name}" if name else what


def unwrap_reference_heading(result: SimResult) -> np.ndarray:
    """θ_d [rad] unwrapped and shifted by a multiple of 2π to lie within π of θ(0)."""
    th_d = np.unwrap(result.signal("theta_d"))
    th0 = result.signal("theta")[0]
    return th_d - 2.0 * np.pi * np.round((th_d[0] - th0) / (2.0 * np.pi))


def _need(result: SimResult, *names: str) -> None:
    missing = [n for n in names if not result.has(n)]
    if missing:
        raise ValueError(f"run '{result.scenario.name}' has no signal(s) {', '.join(missing)}")


# --- per-run figures ------------------------------------------------------------------------
def plot_states(result: SimResult) -> Figure:
    """Pose against time (thesis Figs 5.3, 5.9).

    Panels x [m], y [m], θ [rad]: lines (actual, reference) when the run has a reference, else
    (actual). Open-loop runs get a fourth panel with (φ_r, φ_l) [rad].
    """
    t = result.t
    closed = _is_closed_loop(result)
    n_panels = 3 if closed else 4
    fig, axes = _figure(n_panels)
    refs = {"x": "x_d", "y": "y_d", "theta": "theta_d"}
    for ax, name in zip(axes, ("x", "y", "theta")):
        ax.plot(t, result.signal(name), label=_SYMBOL[name], **STYLE["actual"])
        if closed and result.has(refs[name]):
            ref = (unwrap_reference_heading(result) if name == "theta"
                   else result.signal(refs[name]))
            ax.plot(t, ref, label=_SYMBOL[refs[name]], **STYLE["reference"])
        _finish(ax, _label(result, name), xlabel=None)
    if not closed:
        ax = axes[3]
        ax.plot(t, result.signal("phi_r"), label="φ_r", **STYLE["right"])
        ax.plot(t, result.signal("phi_l"), label="φ_l", **STYLE["left"])
        _finish(ax, "wheel angle [rad]", xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(_title(result, "Pose"), fontsize=STYLE["font_size"] + 1)
    return fig


def plot_velocities(result: SimResult) -> Figure:
    """Body speeds against time (thesis Figs 5.2, 5.10).

    Panel v [m/s]: lines (v, v_c, v_d), the last two when reported; panel ω [rad/s]: (ω, ω_c,
    ω_d) likewise.
    """
    t = result.t
    fig, axes = _figure(2)
    for ax, name in zip(axes, ("v", "omega")):
        ax.plot(t, result.signal(name), label=_SYMBOL[name], **STYLE["actual"])
        for extra, style in ((f"{name}_c", "command"), (f"{name}_d", "reference")):
            if result.has(extra):
                ax.plot(t, result.signal(extra), label=_SYMBOL[extra], **STYLE[style])
        _finish(ax, _label(result, name), xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(_title(result, "Linear and angular velocity"),
                      fontsize=STYLE["font_size"] + 1)
    return fig


def plot_path(result: SimResult) -> Figure:
    """XY path of the axle centre (thesis Figs 5.4-5.7, 5.11).

    Lines: (path, start marker) and, with a reference, (reference path, reference start).
    """
    fig, (ax,) = _figure(1, height=5.0, width=5.6)
    x, y = result.signal("x"), result.signal("y")
    ax.plot(x, y, label="robot", **STYLE["actual"])
    ax.plot(x[:1], y[:1], "o", color="C0", ms=6, label="robot start")
    if _is_closed_loop(result):
        xd, yd = result.signal("x_d"), result.signal("y_d")
        ax.plot(xd, yd, label="reference", **STYLE["reference"])
        ax.plot(xd[:1], yd[:1], "s", color="k", ms=5, mfc="none", label="reference start")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "y [m]", xlabel="x [m]", title=_title(result, "Path"))
    return fig


def plot_wheel_errors(result: SimResult) -> Figure:
    """Inner-loop wheel-angle errors e = φ_d − φ (thesis Fig 5.12). Lines: (e_r, e_l)."""
    _need(result, "e_r", "e_l")
    fig, (ax,) = _figure(1, height=2.8)
    ax.plot(result.t, result.signal("e_r"), label="e_r", **STYLE["right"])
    ax.plot(result.t, result.signal("e_l"), label="e_l", **STYLE["left"])
    _finish(ax, "wheel angle error [rad]", title=_title(result, "Wheel-angle errors"))
    return fig


def _zoom_ylim(ax: Axes, arrays: Sequence[np.ndarray]) -> None:
    data = np.concatenate([np.asarray(a)[np.isfinite(a)] for a in arrays])
    if data.size:
        lo, hi = float(data.min()), float(data.max())
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
        ax.set_ylim(lo - pad, hi + pad)


def plot_torques(result: SimResult, *, settle: float = 0.5) -> Figure:
    """Wheel torques (thesis Figs 5.13, 5.20).

    Three panels, each with lines (τ_r, τ_l) [N m]: the whole run; from the second sample on
    (t ≥ T), since the first control period's torque dwarfs the rest; and from t ≥ ``settle``
    [s], where the steady-state chattering is visible.
    """
    t = result.t
    tau_r, tau_l = result.signal("tau_r"), result.signal("tau_l")
    k_settle = int(np.searchsorted(t, settle - 1e-12))
    windows = [(slice(None), None), (slice(1, None), "after the first control period (t ≥ T)"),
               (slice(k_settle, None), f"t ≥ {settle:g} s")]
    fig, axes = _figure(3, sharex=False)
    for ax, (sl, title) in zip(axes, windows):
        ax.plot(t[sl], tau_r[sl], label="τ_r", **STYLE["right"])
        ax.plot(t[sl], tau_l[sl], label="τ_l", **STYLE["left"])
        if title is not None and t[sl].size > 1:
            _zoom_ylim(ax, (tau_r[sl], tau_l[sl]))
            ax.set_xlim(t[sl][0], t[-1])
        _finish(ax, "τ [N m]", xlabel=None,
                title=title or _title(result, "Wheel torques"))
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    return fig


def plot_tracking_errors(result: SimResult, *, log: bool = True, pos_tol: float = 0.01,
                         head_tol: float = 0.01) -> Figure:
    """Position error |p − p_d| [m] and heading error |wrap(θ_d − θ)| [rad] (Figs 5.14, 5.17).

    One line per panel (the error), then a dotted tolerance line; log y-axis when ``log``.
    """
    errors = tracking_errors(result)
    if errors is None:
        raise ValueError(f"run '{result.scenario.name}' has no reference to track")
    fig, axes = _figure(2)
    for ax, err, tol, unit, name in zip(axes, errors, (pos_tol, head_tol), ("m", "rad"),
                                        ("position error", "heading error")):
        ax.plot(result.t, err, label=name, **STYLE["actual"])
        ax.axhline(tol, label=f"{tol:g} {unit}", **STYLE["tolerance"])
        if log:
            ax.set_yscale("log")
        _finish(ax, f"{name} [{unit}]", xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(_title(result, "Tracking errors"), fontsize=STYLE["font_size"] + 1)
    return fig


def plot_wheel_rotations(result: SimResult) -> Figure:
    """Wheel angles and their desired values (thesis Fig 5.19).

    Panel right: lines (φ_r, φ_rd); panel left: (φ_l, φ_ld) [rad].
    """
    _need(result, "phi_r_d", "phi_l_d")
    fig, axes = _figure(2)
    for ax, wheel in zip(axes, ("r", "l")):
        side = "right" if wheel == "r" else "left"
        ax.plot(result.t, result.signal(f"phi_{wheel}"), label=f"φ_{wheel}", **STYLE[side])
        ax.plot(result.t, result.signal(f"phi_{wheel}_d"), label=f"φ_{wheel}d",
                **STYLE["reference"])
        _finish(ax, f"{side} wheel angle [rad]", xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(_title(result, "Wheel rotations"), fontsize=STYLE["font_size"] + 1)
    return fig


def plot_sliding(result: SimResult, *, symlog: bool = True) -> Figure:
    """Sliding variables (thesis Fig 5.22).

    Panel 1: the inner law's sliding pair (``result.sliding``, e.g. s_r, s_l [rad/s]); then one
    panel for each outer sliding variable the outer law reports (s_trans, s_rot for the thesis
    law). ``symlog`` uses a symmetric-log y-axis (linear within ±0.1), since the first samples
    are orders of magnitude above the sliding band.
    """
    if len(result.sliding) != 2:
        raise ValueError("plot_sliding needs a run whose inner law reports a sliding pair")
    _need(result, *result.sliding)
    outer = [name for name in ("s_outer_trans", "s_outer_rot") if result.has(name)]
    fig, axes = _figure(1 + len(outer))
    t = result.t
    right, left = result.sliding
    units = result.signal_units()
    axes[0].plot(t, result.signal(right), label=right, **STYLE["right"])
    axes[0].plot(t, result.signal(left), label=left, **STYLE["left"])
    labels = [f"inner {right}, {left} [{units[right]}]"]
    for ax, name in zip(axes[1:], outer):
        ax.plot(t, result.signal(name), label=_SYMBOL.get(name, name), **STYLE["actual"])
        labels.append(f"outer {_SYMBOL.get(name, name)} [{units[name]}]")
    for ax, ylabel in zip(axes, labels):
        if symlog:
            ax.set_yscale("symlog", linthresh=0.1)
        _finish(ax, ylabel, xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(_title(result, "Sliding variables"), fontsize=STYLE["font_size"] + 1)
    return fig


# --- comparison figures ---------------------------------------------------------------------
def _labels(results: Sequence[SimResult], labels: Sequence[str] | None) -> list[str]:
    if labels is None:
        return [r.scenario.name for r in results]
    if len(labels) != len(results):
        raise ValueError(f"{len(labels)} labels for {len(results)} results")
    return list(labels)


def plot_paths_overlay(results: Sequence[SimResult],
                       labels: Sequence[str] | None = None) -> Figure:
    """XY paths of several runs. Lines: one path per result (in order), then each distinct
    reference path (dashed black), then one start marker per result."""
    labels = _labels(results, labels)
    fig, (ax,) = _figure(1, height=5.0, width=5.8)
    for i, (res, lab) in enumerate(zip(results, labels)):
        ax.plot(res.signal("x"), res.signal("y"), color=f"C{i % 10}", lw=1.3, label=lab)
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    for res in results:
        if not _is_closed_loop(res):
            continue
        xd, yd = res.signal("x_d"), res.signal("y_d")
        if any(a.shape == xd.shape and np.array_equal(a, xd) and np.array_equal(b, yd)
               for a, b in seen):
            continue
        seen.append((xd, yd))
        ax.plot(xd, yd, label="reference" if len(seen) == 1 else None, **STYLE["reference"])
    for i, res in enumerate(results):
        ax.plot(res.signal("x")[:1], res.signal("y")[:1], "o", color=f"C{i % 10}", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "y [m]", xlabel="x [m]", title="Paths")
    return fig


def plot_errors_overlay(results: Sequence[SimResult], labels: Sequence[str] | None = None, *,
                        log: bool = True) -> Figure:
    """Position error [m] (top) and heading error [rad] (bottom) of several runs; one line per
    result in each panel, in order."""
    labels = _labels(results, labels)
    fig, axes = _figure(2)
    for i, (res, lab) in enumerate(zip(results, labels)):
        errors = tracking_errors(res)
        if errors is None:
            raise ValueError(f"run '{lab}' has no reference to track")
        for ax, err in zip(axes, errors):
            ax.plot(res.t, err, color=f"C{i % 10}", lw=1.2, label=lab)
    for ax, ylabel in zip(axes, ("position error [m]", "heading error [rad]")):
        if log:
            ax.set_yscale("log")
        _finish(ax, ylabel, xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title("Tracking errors", fontsize=STYLE["font_size"] + 1)
    return fig


def plot_torques_overlay(results: Sequence[SimResult], labels: Sequence[str] | None = None,
                         *, settle: float = 0.5) -> Figure:
    """τ_r (top) and τ_l (bottom) [N m] of several runs, one line per result in order (whole
    runs). The y-range is fitted to t ≥ ``settle`` [s]; the start is off scale and its peak is
    in the title."""
    labels = _labels(results, labels)
    fig, axes = _figure(2)
    for i, (res, lab) in enumerate(zip(results, labels)):
        for ax, name in zip(axes, ("tau_r", "tau_l")):
            ax.plot(res.t, res.signal(name), color=f"C{i % 10}", lw=1.0, alpha=0.85,
                    label=lab)
    for ax, name in zip(axes, ("tau_r", "tau_l")):
        tails = [r.signal(name)[r.t >= settle - 1e-12] for r in results]
        tails = [a for a in tails if a.size]
        if tails:
            _zoom_ylim(ax, tails)
        peak = max((float(np.nanmax(np.abs(r.signal(name)))) for r in results), default=0.0)
        _finish(ax, f"{_SYMBOL[name]} [N m]", xlabel=None,
                title=f"{_SYMBOL[name]}: y-range fitted to t ≥ {settle:g} s "
                      f"(peak |{_SYMBOL[name]}| = {peak:.4g} N m)")
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    return fig


# --- sets -----------------------------------------------------------------------------------
_CLOSED_LOOP_SET = (
    ("states", plot_states, ()),
    ("velocities", plot_velocities, ()),
    ("path", plot_path, ()),
    ("wheel_errors", plot_wheel_errors, ("e_r", "e_l")),
    ("torques", plot_torques, ()),
    ("tracking_errors", plot_tracking_errors, ()),
    ("wheel_rotations", plot_wheel_rotations, ("phi_r_d", "phi_l_d")),
    ("sliding", plot_sliding, ()),
)
_OPEN_LOOP_SET = ("states", "velocities", "path")


def run_figures(result: SimResult) -> dict[str, Figure]:
    """The figures relevant to one run, file stem -> figure.

    Open-loop runs: states, velocities, path. Closed-loop runs: also wheel_errors, torques,
    tracking_errors, wheel_rotations and sliding, each when the run reports its signals.
    """
    closed = _is_closed_loop(result)
    figs: dict[str, Figure] = {}
    for stem, func, needs in _CLOSED_LOOP_SET:
        if not closed and stem not in _OPEN_LOOP_SET:
            continue
        if stem == "sliding" and not (result.sliding and _has(result, *result.sliding)):
            continue
        if _has(result, *needs):
            figs[stem] = func(result)
    return figs


def save_figures(figures: dict[str, Figure], directory: str | os.PathLike, *,
                 dpi: int = 150, fmt: str = "png") -> list[Path]:
    """Write each figure as ``directory/<stem>.<fmt>`` (temp file then rename); returns the
    paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, fig in figures.items():
        path = out / f"{stem}.{fmt}"
        tmp = out / f".{stem}.tmp.{fmt}"
        fig.savefig(tmp, dpi=dpi, format=fmt)
        os.replace(tmp, path)
        paths.append(path)
    return paths
