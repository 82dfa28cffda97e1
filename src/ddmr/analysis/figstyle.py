"""What every figure shares: the style, the symbols, the figure factory and small helpers.

Figures are built without pyplot on their own Agg canvas (``new_figure``): no global backend
switch, no figure registry, nothing is shown, and a figure is freed when dropped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ddmr.sim.results import SimResult

__all__ = ["STYLE", "SYMBOL", "MAX_LINE_POINTS", "envelope", "trace", "thin_path", "new_figure",
           "finish", "signal_label", "has", "is_closed_loop",
           "titled", "plain_text", "unwrap_reference_heading", "need", "zoom_ylim"]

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

SYMBOL = {
    "x": "x", "y": "y", "theta": "θ", "phi_r": "φ_r", "phi_l": "φ_l", "v": "v", "omega": "ω",
    "x_d": "x_d", "y_d": "y_d", "theta_d": "θ_d", "v_d": "v_d", "omega_d": "ω_d",
    "v_c": "v_c", "omega_c": "ω_c", "tau_r": "τ_r", "tau_l": "τ_l", "e_r": "e_r", "e_l": "e_l",
    "s_r": "s_r", "s_l": "s_l", "phi_r_d": "φ_rd", "phi_l_d": "φ_ld",
    "s_outer_trans": "s_trans", "s_outer_rot": "s_rot",
}


def new_figure(n_rows: int, n_cols: int = 1, *, height: float | None = None,
            width: float | None = None, sharex: bool = True) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(width or STYLE["column_width"],
                          height or STYLE["panel_height"] * n_rows + 0.5),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, sharex=sharex, squeeze=False).ravel().tolist()
    return fig, axes


def finish(ax: Axes, ylabel: str, *, xlabel: str | None = "t [s]",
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


def signal_label(result: SimResult, name: str) -> str:
    return f"{SYMBOL.get(name, name)} [{result.signal_units()[name]}]"


def has(result: SimResult, *names: str) -> bool:
    return all(result.has(n) for n in names)


def is_closed_loop(result: SimResult) -> bool:
    return has(result, "x_d", "y_d")


def plain_text(text: str) -> str:
    """``text`` as matplotlib draws it literally: every ``$`` escaped, so that a name never
    starts mathtext (``price $\\frac{1$`` would not parse)."""
    return text.replace("$", r"\$")


def titled(result: SimResult, what: str) -> str:
    """``what — <scenario name>``, the name drawn as it is."""
    name = result.scenario.name
    return f"{what} — {plain_text(name)}" if name else what


def unwrap_reference_heading(result: SimResult) -> np.ndarray:
    """θ_d [rad] unwrapped and shifted by a multiple of 2π to lie within π of θ(0)."""
    th_d = np.unwrap(result.signal("theta_d"))
    th0 = result.signal("theta")[0]
    return th_d - 2.0 * np.pi * np.round((th_d[0] - th0) / (2.0 * np.pi))


def need(result: SimResult, *names: str) -> None:
    missing = [n for n in names if not result.has(n)]
    if missing:
        raise ValueError(f"run '{result.scenario.name}' has no signal(s) {', '.join(missing)}")


def zoom_ylim(ax: Axes, arrays: Sequence[np.ndarray]) -> None:
    data = np.concatenate([np.asarray(a)[np.isfinite(a)] for a in arrays])
    if data.size:
        lo, hi = float(data.min()), float(data.max())
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
        ax.set_ylim(lo - pad, hi + pad)


# A figure is at most about a thousand pixels wide: a line of more points than this is drawn
# from an envelope that looks the same at that width, so that a long run draws quickly and in
# little memory. 10 s at 1 kHz (10,001 samples) stays below it and is drawn as it is.
MAX_LINE_POINTS = 20_000
_BUCKETS = 4_000  # envelope buckets: (min, max) of each, 8,000 points


def envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) unchanged up to ``MAX_LINE_POINTS`` points; beyond, the minimum and the maximum of
    y in each of ``_BUCKETS`` consecutive buckets, in time order (a min/max envelope: every peak
    of a chattering signal stays visible)."""
    t, y = np.asarray(t), np.asarray(y, dtype=float)
    n = y.shape[0]
    if n <= MAX_LINE_POINTS:
        return t, y
    starts = np.linspace(0, n, _BUCKETS + 1).astype(np.int64)[:-1]
    counts = np.diff(np.r_[starts, n])
    picks = [starts]  # all-NaN buckets keep their first sample (a gap in the line)
    for reduce, fill in ((np.minimum, np.inf), (np.maximum, -np.inf)):
        extreme = reduce.reduceat(np.where(np.isnan(y), fill, y), starts)
        hits = np.flatnonzero(y == np.repeat(extreme, counts))
        first = hits[np.minimum(np.searchsorted(hits, starts), hits.size - 1)] if hits.size \
            else starts
        picks.append(np.where(np.isfinite(extreme), first, starts))
    idx = np.unique(np.concatenate(picks))
    return t[idx], y[idx]


def trace(ax: Axes, t: np.ndarray, y: np.ndarray, *args, **kwargs):
    """``ax.plot(t, y, …)`` of a time series, through its ``envelope``."""
    return ax.plot(*envelope(t, y), *args, **kwargs)


def thin_path(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An XY path of at most about ``MAX_LINE_POINTS`` points: every k-th point and the last
    (a path is smooth at the scale of a figure)."""
    n = len(x)
    if n <= MAX_LINE_POINTS:
        return x, y
    idx = np.unique(np.r_[np.arange(0, n, -(-n // MAX_LINE_POINTS)), n - 1])
    return np.asarray(x)[idx], np.asarray(y)[idx]
