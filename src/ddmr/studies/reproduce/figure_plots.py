"""The figures the library's plots do not draw: two runs' velocities side by side (Fig 5.10 with
the Ω = 2 run) and the start-up of several runs (the comparisons). Both build a
``matplotlib.figure.Figure`` directly, so no pyplot backend is involved."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ddmr.analysis.metrics import tracking_errors
from ddmr.sim import SimResult

__all__ = ["velocity_pair", "start_overlay"]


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
