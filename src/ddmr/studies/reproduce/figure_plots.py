"""The figures the library's plots do not draw: two runs' velocities side by side (Fig 5.10 with
the Ω = 2 run), the start-up of several runs (the comparisons), the velocity and wheel-angle
errors the Fig 5.18 and 5.19 verdicts rest on, and the mark of a diverged run. Each builds a
``matplotlib.figure.Figure`` directly, so no pyplot backend is involved."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ddmr.analysis.metrics import tracking_errors
from ddmr.sim import SimResult

__all__ = ["velocity_pair", "start_overlay", "velocity_errors", "wheel_errors", "mark_diverged"]


def velocity_pair(a: SimResult, b: SimResult, labels: tuple[str, str]) -> Figure:
    """v and ω of two runs against their desired values (Fig 5.10 with the Ω = 2 run)."""
    fig = Figure(figsize=(7.5, 5.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    for col, (r, label) in enumerate(zip((a, b), labels)):
        pairs = (("v", "v_c", "m/s"), ("omega", "omega_c", "rad/s"))
        for row, (act, des, unit) in enumerate(pairs):
            ax = axes[row, col]
            ax.plot(r.t, r.signal(act), label=f"{act} actual")
            ax.plot(r.t, r.signal(des), "--", label=f"{des} commanded (outer)")
            ax.plot(r.t, r.signal(act + "_d"), ":", label=f"{act}_d reference")
            ax.set_ylabel(f"{'v' if act == 'v' else 'ω'} [{unit}]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
            lo, hi = np.percentile(np.concatenate([r.signal(act), r.signal(des)]), [1, 99])
            pad = 0.2 * (hi - lo) + 0.1
            ax.set_ylim(lo - pad, hi + pad)
        axes[0, col].set_title(label, fontsize=9)
        axes[1, col].set_xlabel("t [s]")
    return fig


def start_overlay(results: list[SimResult], labels: list[str], *, t_max: float = 0.3,
                  limit: float | None = None) -> Figure:
    """The start of several runs, which the library overlays (fitted to t ≥ 0.5 s) leave off
    scale: τ_r and τ_l [N m] over [0, t_max] s (with ±``limit``), then |e_r| [rad] and the
    position error [m] over the whole run (log axes)."""
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    for i, (r, label) in enumerate(zip(results, labels)):
        w = r.t <= t_max + 1e-12
        style = {"color": f"C{i}", "lw": 1.1, "label": label}
        axes[0].plot(r.t[w], r.signal("tau_r")[w], **style)
        axes[1].plot(r.t[w], r.signal("tau_l")[w], **style)
        axes[2].semilogy(r.t, np.abs(r.signal("e_r")) + 1e-12, **style)
        axes[3].semilogy(r.t, tracking_errors(r)[0], **style)
    for ax, ylabel in zip(axes, (f"τ_r [N m], t ≤ {t_max:g} s", f"τ_l [N m], t ≤ {t_max:g} s",
                                 "|e_r| [rad]", "position error [m]")):
        ax.set_ylabel(ylabel)
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
    if limit is not None:
        for ax in axes[:2]:
            for sign in (1, -1):
                ax.axhline(sign * limit, color="0.4", ls=":", lw=1.0)
    axes[0].legend(fontsize=7)
    return fig


def _error_panel(ax, results: list[SimResult], labels: list[str], error, ylabel: str,
                 tol: float, t0: float) -> None:
    """|error(r)| of each run on a log axis with the verdict's tolerance and window start."""
    for i, (r, label) in enumerate(zip(results, labels)):
        ax.semilogy(r.t, np.abs(error(r)) + 1e-12, color=f"C{i}", lw=0.8, label=label)
    ax.axhline(tol, color="0.3", ls="--", lw=1.0, label=f"tolerance {tol:g}")
    ax.axvline(t0, color="0.5", ls=":", lw=1.0, label=f"verdict window from {t0:g} s")
    ax.set_ylabel(ylabel)
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)


def velocity_errors(disturbed: SimResult, undisturbed: SimResult, *, tol: float = 0.01,
                    t0: float = 5.5) -> Figure:
    """Fig 5.18 with what its verdict measures: v against v_c and ω against ω_c (top), then
    |v_c − v| [m/s] and |ω_c − ω| [rad/s] of the disturbed and the undisturbed run on log axes
    with the tolerance ``tol`` and the start ``t0`` [s] of the window the verdict reads."""
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    runs, labels = [disturbed, undisturbed], ["disturbed", "undisturbed"]
    for col, (act, cmd, unit) in enumerate((("v", "v_c", "m/s"), ("omega", "omega_c", "rad/s"))):
        sym, csym = ("v", "v_c") if act == "v" else ("ω", "ω_c")
        ax = axes[0, col]
        ax.plot(disturbed.t, disturbed.signal(act), lw=0.8, label=f"{sym} (disturbed)")
        ax.plot(disturbed.t, disturbed.signal(cmd), "--", lw=0.8, label=f"{csym} commanded")
        lo, hi = np.percentile(np.concatenate([disturbed.signal(act), disturbed.signal(cmd)]),
                               [1, 99])
        ax.set_ylim(lo - 0.2 * (hi - lo) - 0.1, hi + 0.2 * (hi - lo) + 0.1)
        ax.set_ylabel(f"{sym} [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
        _error_panel(axes[1, col], runs, labels, lambda r, a=act, c=cmd: r.signal(c) - r.signal(a),
                     f"|{csym} − {sym}| [{unit}]", tol, t0)
    axes[1, 0].legend(fontsize=7, loc="lower left")
    return fig


def wheel_errors(disturbed: SimResult, undisturbed: SimResult, *, tol: float = 0.01,
                 t0: float = 5.5) -> Figure:
    """Fig 5.19 with what its verdict measures: φ against φ_d per wheel (top), then |e_r| and
    |e_l| [rad] of the disturbed and the undisturbed run on log axes with the tolerance ``tol``
    [rad] and the start ``t0`` [s] of the verdict's window."""
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    for col, wheel in enumerate(("r", "l")):
        ax = axes[0, col]
        ax.plot(disturbed.t, disturbed.signal(f"phi_{wheel}"), lw=0.8, label=f"φ_{wheel}")
        ax.plot(disturbed.t, disturbed.signal(f"phi_{wheel}_d"), "--", lw=0.8,
                label=f"φ_{wheel}d")
        ax.set_ylabel(f"φ_{wheel} [rad]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
        _error_panel(axes[1, col], [disturbed, undisturbed], ["disturbed", "undisturbed"],
                     lambda r, w=wheel: r.signal(f"e_{w}"), f"|e_{wheel}| [rad]", tol, t0)
    axes[1, 0].legend(fontsize=7, loc="lower left")
    return fig


def mark_diverged(fig: Figure, results: list[SimResult], labels: list[str]) -> bool:
    """Write, under the axes of ``fig``, which of ``results`` diverged (signal, time); True if
    any did."""
    lines = [f"DIVERGED ({label}): {r.divergence.message()}" for r, label in zip(results, labels)
             if r.divergence is not None]
    if lines:
        fig.supxlabel("\n".join(lines), color="#b00020", fontsize=8, fontweight="bold")
    return bool(lines)
