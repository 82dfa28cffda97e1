"""Per-run figures in the style of the thesis's chapter 5 (comparisons: ``ddmr.analysis.overlays``).

Every function takes a ``SimResult`` and returns a ``matplotlib.figure.Figure`` built
without pyplot on its own Agg canvas (no global backend switch, no figure registry, nothing is
shown; figures are freed when dropped), with constrained layout and the legends outside the
data (right of each panel, or below a path). Lines are drawn in a fixed order,
documented per function, so that callers and tests can find them in ``ax.lines``; a diverged
run adds, last, a dotted vertical line at its divergence time to each time panel (labelled
"diverged at t = … s (signal)"), whose y-range is fitted to the samples before it. Angles that
the reference reports wrapped into (−π, π] (θ_d) are unwrapped before plotting so they can be
compared with the continuous heading θ.

Figures are sized for 150 dpi; ``save_figures`` writes a dict of them as PNG.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ddmr.analysis.figstyle import (STYLE, SYMBOL, bands, clip_to_floor, diverged_text, finish,
                                    floor_line, has, is_closed_loop, log_axis, log_floor,
                                    mark_divergence, mark_path_end, need, new_figure, signal_label,
                                    thin_path, titled, trace, unwrap_reference_heading, zoom_inset,
                                    zoom_ylim)
from ddmr.analysis.metrics import tracking_errors
from ddmr.sim.results import SimResult

__all__ = [
    "STYLE", "plot_states", "plot_velocities", "plot_path", "plot_wheel_errors", "plot_torques",
    "plot_tracking_errors", "plot_wheel_rotations", "plot_sliding", "plot_slip", "run_figures",
    "save_figures", "unwrap_reference_heading",
]

# --- per-run figures ------------------------------------------------------------------------
def plot_states(result: SimResult) -> Figure:
    """Pose against time (thesis Figs 5.3, 5.9).

    Panels x [m], y [m], θ [rad]: lines (actual, reference) when the run has a reference, else
    (actual). Open-loop runs get a fourth panel with (φ_r, φ_l) [rad].
    """
    t = result.t
    closed = is_closed_loop(result)
    n_panels = 3 if closed else 4
    fig, axes = new_figure(n_panels)
    refs = {"x": "x_d", "y": "y_d", "theta": "theta_d"}
    for ax, name in zip(axes, ("x", "y", "theta")):
        trace(ax, t, result.signal(name), label=SYMBOL[name], **STYLE["actual"])
        if closed and result.has(refs[name]):
            ref = (unwrap_reference_heading(result) if name == "theta"
                   else result.signal(refs[name]))
            trace(ax, t, ref, label=SYMBOL[refs[name]], **STYLE["reference"])
        mark_divergence(ax, result)
        finish(ax, signal_label(result, name), xlabel=None)
    if not closed:
        ax = axes[3]
        trace(ax, t, result.signal("phi_r"), label="φ_r", **STYLE["right"])
        trace(ax, t, result.signal("phi_l"), label="φ_l", **STYLE["left"])
        mark_divergence(ax, result)
        finish(ax, "wheel angle [rad]", xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(titled(result, "Pose"), fontsize=STYLE["font_size"] + 1)
    return fig


def plot_velocities(result: SimResult) -> Figure:
    """Body speeds against time (thesis Figs 5.2, 5.10).

    Panel v [m/s]: lines (v, v_c, v_d), the last two when reported; panel ω [rad/s]: (ω, ω_c,
    ω_d) likewise.
    """
    t = result.t
    fig, axes = new_figure(2)
    for ax, name in zip(axes, ("v", "omega")):
        trace(ax, t, result.signal(name), label=SYMBOL[name], **STYLE["actual"])
        for extra, style in ((f"{name}_c", "command"), (f"{name}_d", "reference")):
            if result.has(extra):
                trace(ax, t, result.signal(extra), label=SYMBOL[extra], **STYLE[style])
        mark_divergence(ax, result)
        finish(ax, signal_label(result, name), xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(titled(result, "Linear and angular velocity"),
                      fontsize=STYLE["font_size"] + 1)
    return fig


def plot_path(result: SimResult) -> Figure:
    """XY path of the axle centre (thesis Figs 5.4-5.7, 5.11).

    Lines: (path, start marker) and, with a reference, (reference path, reference start); a
    diverged run then a cross at its last finite position. The legend is below the axes.
    """
    fig, (ax,) = new_figure(1, height=5.4, width=5.6)
    x, y = result.signal("x"), result.signal("y")
    ax.plot(*thin_path(x, y), label="robot", **STYLE["actual"])
    ax.plot(x[:1], y[:1], "o", color="C0", ms=6, label="robot start")
    if is_closed_loop(result):
        xd, yd = result.signal("x_d"), result.signal("y_d")
        ax.plot(*thin_path(xd, yd), label="reference", **STYLE["reference"])
        ax.plot(xd[:1], yd[:1], "s", color="k", ms=5, mfc="none", label="reference start")
    mark_path_end(ax, result, "C0", diverged_text(result))
    ax.set_aspect("equal", adjustable="datalim")
    finish(ax, "y [m]", xlabel="x [m]", title=titled(result, "Path"), legend="below")
    return fig


def plot_wheel_errors(result: SimResult) -> Figure:
    """Inner-loop wheel-angle errors e = φ_d − φ (thesis Fig 5.12). Lines: (e_r, e_l)."""
    need(result, "e_r", "e_l")
    fig, (ax,) = new_figure(1, height=2.8)
    trace(ax, result.t, result.signal("e_r"), label="e_r", **STYLE["right"])
    trace(ax, result.t, result.signal("e_l"), label="e_l", **STYLE["left"])
    mark_divergence(ax, result)
    finish(ax, "wheel angle error [rad]", title=titled(result, "Wheel-angle errors"))
    return fig


def plot_torques(result: SimResult, *, settle: float = 0.5, spike: float = 0.1,
                 last: int = 50) -> Figure:
    """Wheel torques (thesis Figs 5.13, 5.20).

    Four panels of (τ_r, τ_l) [N m]: the whole run, with an inset of every sample of its first
    ``spike`` [s] (the start-up spike); from the second sample on (t ≥ T), since the first
    control period's torque dwarfs the rest; from t ≥ ``settle`` [s]; and every sample of the
    last ``last`` samples (held steps), where a 1 kHz chattering is resolved. In the first
    three, a panel of more than 4 × ``figstyle.BAND_BUCKETS`` samples draws each torque as its
    mean over buckets of k samples (lines (τ_r, τ_l)) over its min–max band (light, below), so
    that one wheel's chattering does not hide the other; shorter panels draw the samples
    (lines (τ_r, τ_l)).
    """
    t = result.t
    taus = (result.signal("tau_r"), result.signal("tau_l"))
    styles = ({"label": "τ_r", **STYLE["right"]}, {"label": "τ_l", **STYLE["left"]})
    t_end = result.divergence.time if result.divergence is not None else np.inf
    k_settle = int(np.searchsorted(t, settle - 1e-12))
    n_last = min(last, t.size)
    windows = [(slice(None), titled(result, "Wheel torques")),
               (slice(1, None), "after the first control period (t ≥ T)"),
               (slice(k_settle, None), f"t ≥ {settle:g} s"),
               (slice(t.size - n_last, None), f"the last {n_last} samples, every one")]
    fig, axes = new_figure(4, sharex=False)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    for i, (ax, (sl, title)) in enumerate(zip(axes, windows)):
        ts = t[sl]
        if i < 3:
            k = bands(ax, [(ts, y[sl], st) for y, st in zip(taus, styles)], label_bands=True)
            title += f"; buckets of {k * dt * 1e3:.3g} ms" if k > 1 else ""
        else:
            for y, st in zip(taus, styles):
                ax.plot(ts, y[sl], drawstyle="steps-post", marker=".", ms=3, **st)
        kept = ts < t_end
        if (i > 0 or t_end < np.inf) and kept.any():
            zoom_ylim(ax, [y[sl][kept] for y in taus])
        if ts.size > 1:
            ax.set_xlim(ts[0], ts[-1])
        mark_divergence(ax, result, fit=False)
        finish(ax, "τ [N m]", xlabel=None, title=title)
    if t.size > 1 and t[-1] > 2.0 * spike:
        _spike_inset(axes[0], t, taus, styles, spike)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    return fig


def _spike_inset(ax, t: np.ndarray, taus, styles, spike: float) -> None:
    """Every sample of the first ``spike`` [s] in an inset, in the half of the panel away from
    the rest of the run (which the start-up spike squeezes towards zero)."""
    lo, hi = ax.get_ylim()
    rest = np.concatenate([y[t > spike] for y in taus])
    rest = rest[np.isfinite(rest)]
    middle = float(np.median(rest)) if rest.size else 0.5 * (lo + hi)
    upper = (middle - lo) < 0.5 * (hi - lo)
    zoom_inset(ax, [(t, y, st) for y, st in zip(taus, styles)], 0.0, spike,
               f"first {spike:g} s, every sample", upper=upper)


def plot_tracking_errors(result: SimResult, *, log: bool = True, pos_tol: float = 0.01,
                         head_tol: float = 0.01) -> Figure:
    """Position error |p − p_d| [m] and heading error |wrap(θ_d − θ)| [rad] (Figs 5.14, 5.17).

    One line per panel (the error), then a dotted tolerance line; log y-axis when ``log``. A
    log axis cannot show 0: values below ``figstyle.log_floor`` (a decade under the smallest
    positive one) are drawn at that floor, and a dash-dotted line labelled with it follows.
    """
    errors = tracking_errors(result)
    if errors is None:
        raise ValueError(f"run '{result.scenario.name}' has no reference to track")
    fig, axes = new_figure(2)
    for ax, err, tol, unit, name in zip(axes, errors, (pos_tol, head_tol), ("m", "rad"),
                                        ("position error", "heading error")):
        floor = log_floor([err]) if log else None
        drawn = clip_to_floor(err, floor)
        trace(ax, result.t, drawn, label=name, **STYLE["actual"])
        ax.axhline(tol, label=f"{tol:g} {unit}", **STYLE["tolerance"])
        floor_line(ax, floor, unit)
        if log:
            log_axis(ax, [drawn, np.array([tol])])
        mark_divergence(ax, result)
        finish(ax, f"{name} [{unit}]", xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(titled(result, "Tracking errors"), fontsize=STYLE["font_size"] + 1)
    return fig


def plot_wheel_rotations(result: SimResult) -> Figure:
    """Wheel angles and their desired values (thesis Fig 5.19).

    Panel right: lines (φ_r, φ_rd); panel left: (φ_l, φ_ld) [rad].
    """
    need(result, "phi_r_d", "phi_l_d")
    fig, axes = new_figure(2)
    for ax, wheel in zip(axes, ("r", "l")):
        side = "right" if wheel == "r" else "left"
        trace(ax, result.t, result.signal(f"phi_{wheel}"), label=f"φ_{wheel}",
              **STYLE[side])
        trace(ax, result.t, result.signal(f"phi_{wheel}_d"), label=f"φ_{wheel}d",
              **STYLE["reference"])
        mark_divergence(ax, result)
        finish(ax, f"{side} wheel angle [rad]", xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(titled(result, "Wheel rotations"), fontsize=STYLE["font_size"] + 1)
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
    need(result, *result.sliding)
    outer = [name for name in ("s_outer_trans", "s_outer_rot") if result.has(name)]
    fig, axes = new_figure(1 + len(outer))
    t = result.t
    right, left = result.sliding
    units = result.signal_units()
    trace(axes[0], t, result.signal(right), label=right, **STYLE["right"])
    trace(axes[0], t, result.signal(left), label=left, **STYLE["left"])
    labels = [f"inner {right}, {left} [{units[right]}]"]
    for ax, name in zip(axes[1:], outer):
        trace(ax, t, result.signal(name), label=SYMBOL.get(name, name), **STYLE["actual"])
        labels.append(f"outer {SYMBOL.get(name, name)} [{units[name]}]")
    for ax, ylabel in zip(axes, labels):
        if symlog:
            ax.set_yscale("symlog", linthresh=0.1)
        mark_divergence(ax, result)
        finish(ax, ylabel, xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    axes[0].set_title(titled(result, "Sliding variables"), fontsize=STYLE["font_size"] + 1)
    return fig


def plot_slip(result: SimResult) -> Figure:
    """Wheel slip (docs/traction.md): the wheels' longitudinal slip speeds r φ̇ − (u ± ω D)
    [m/s] (> 0: spinning), and the body's sideways velocity w [m/s]; the share of time a wheel
    slides in the title."""
    need(result, "slip_r", "slip_l", "w", "slipping")
    fig, axes = new_figure(2)
    t = result.t
    trace(axes[0], t, result.signal("slip_r"), label="right", **STYLE["right"])
    trace(axes[0], t, result.signal("slip_l"), label="left", **STYLE["left"])
    trace(axes[1], t, result.signal("w"), label="w", **STYLE["actual"])
    for ax, ylabel in zip(axes, ("slip speed [m/s]", "sideways velocity w [m/s]")):
        mark_divergence(ax, result)
        finish(ax, ylabel, xlabel=None)
    axes[-1].set_xlabel("t [s]", fontsize=STYLE["font_size"])
    share = float(np.mean(result.signal("slipping")))
    axes[0].set_title(titled(result, f"Wheel slip (a wheel slides {100 * share:.3g} % of the "
                             f"time)"), fontsize=STYLE["font_size"] + 1)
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
    ("slip", plot_slip, ("slip_r", "w")),
)
_OPEN_LOOP_SET = ("states", "velocities", "path", "slip")


def run_figures(result: SimResult) -> dict[str, Figure]:
    """The figures relevant to one run, file stem -> figure.

    Open-loop runs: states, velocities, path. Closed-loop runs: also wheel_errors, torques,
    tracking_errors, wheel_rotations and sliding, each when the run reports its signals; with
    ``[traction]`` also slip.
    """
    closed = is_closed_loop(result)
    figs: dict[str, Figure] = {}
    for stem, func, needs in _CLOSED_LOOP_SET:
        if not closed and stem not in _OPEN_LOOP_SET:
            continue
        if stem == "sliding" and not (result.sliding and has(result, *result.sliding)):
            continue
        if has(result, *needs):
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
