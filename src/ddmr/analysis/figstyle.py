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
           "finish", "signal_label", "has", "is_closed_loop", "titled", "plain_text",
           "unwrap_reference_heading", "need", "zoom_ylim", "legend_right", "legend_below",
           "diverged_text", "mark_divergence", "mark_path_end", "fit_before", "BAND_BUCKETS",
           "band_size", "bucket_stats", "bands", "zoom_inset", "log_floor", "clip_to_floor",
           "log_axis", "floor_line"]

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
               width: float | None = None, sharex: bool | str = True,
               width_ratios: Sequence[float] | None = None) -> tuple[Figure, list[Axes]]:
    """A figure [in] with constrained layout (labels, titles and outside legends get room) on
    its own Agg canvas, and its axes row by row."""
    fig = Figure(figsize=(width or STYLE["column_width"],
                          height or STYLE["panel_height"] * n_rows + 0.5),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, sharex=sharex, squeeze=False,
                        width_ratios=width_ratios).ravel().tolist()
    return fig, axes


def finish(ax: Axes, ylabel: str, *, xlabel: str | None = "t [s]",
            title: str | None = None, legend: str | None = "right") -> None:
    """Labels, ticks, grid and the legend: ``"right"`` of the axes, ``"below"`` the figure, or
    None (the caller draws one); never over the data."""
    size = STYLE["font_size"]
    ax.set_ylabel(ylabel, fontsize=size)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=size)
    if title:
        ax.set_title(title, fontsize=size + 1)
    ax.tick_params(labelsize=size - 1)
    ax.grid(True, alpha=0.35)
    if legend == "right":
        legend_right(ax)
    elif legend == "below":
        legend_below(ax.figure, [ax])


def legend_right(ax: Axes) -> None:
    """The axes' legend outside it, on its right (constrained layout makes room)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=STYLE["font_size"] - 1, loc="upper left",
                  bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, framealpha=0.8)


def legend_below(fig: Figure, axes: Sequence[Axes] | None = None, *, ncols: int = 2) -> None:
    """One legend for the figure, below its axes, of the labelled artists of ``axes`` (default:
    all), each label once."""
    entries: dict[str, object] = {}
    for ax in axes or fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    if entries:
        fig.legend(list(entries.values()), list(entries), loc="outside lower center",
                   ncols=min(ncols, len(entries)), fontsize=STYLE["font_size"] - 1,
                   frameon=False)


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


def diverged_text(result: SimResult) -> str:
    """``"diverged at t = … s"`` for a run the kernel stopped, else ``""``."""
    div = result.divergence
    return "" if div is None else f"diverged at t = {div.time:.4g} s"


def mark_divergence(ax: Axes, result: SimResult, *, color: str = "k", label: bool = True,
                    fit: bool = True) -> None:
    """A dotted vertical line at a diverged run's divergence time [s] (labelled with it and the
    signal when ``label``), with ``fit`` the y-range fitted to the samples before it; nothing
    for a run that finished."""
    div = result.divergence
    if div is None:
        return
    ax.axvline(div.time, color=color, ls=":", lw=1.2, zorder=4,
               label=f"{diverged_text(result)} ({div.signal})" if label else None)
    if fit:
        fit_before(ax, div.time)


def mark_path_end(ax: Axes, result: SimResult, color: str, label: str | None) -> None:
    """A cross at the last finite (x, y) [m] of a diverged run; nothing for one that finished."""
    if result.divergence is None:
        return
    x, y = result.signal("x"), result.signal("y")
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    if ok.size:
        ax.plot(x[ok[-1]], y[ok[-1]], "X", color=color, ms=9, mec="k", mew=0.6, zorder=5,
                label=label)


def fit_before(ax: Axes, t_end: float) -> None:
    """Fit a linear y-axis to the data lines' samples at t < ``t_end`` [s] (the samples where a
    run blew up stay off scale); a log axis is left as it is."""
    if ax.get_yscale() != "linear":
        return
    kept = [np.asarray(line.get_ydata(), dtype=float)[np.asarray(line.get_xdata()) < t_end]
            for line in ax.lines if line.get_transform() == ax.transData]
    kept = [k for k in kept if np.isfinite(k).any()]
    if kept:
        zoom_ylim(ax, kept)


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


# --- chattering: bucket means over min-max bands ---------------------------------------------
# A 1 kHz switching signal drawn sample by sample is a solid band that hides every other line.
# Over a panel of more than 4 x BAND_BUCKETS samples, each series is drawn instead as its mean
# over consecutive buckets (a moving average: the line, on top) over the buckets' min-max range
# (a light band of the same colour, underneath); the raw samples go into a zoomed window.
BAND_BUCKETS = 400


def band_size(n: int) -> int:
    """Samples per bucket for a series of ``n`` samples (1: drawn as it is)."""
    k = n // BAND_BUCKETS
    return k if k >= 4 else 1


def bucket_stats(t: np.ndarray, y: np.ndarray, k: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(bucket middle time, mean, min, max) of ``y`` over consecutive buckets of ``k`` or
    ``k + 1`` samples (the last one no shorter), ignoring non-finite samples (a bucket with
    none is NaN: a gap)."""
    y = np.asarray(y, dtype=float)
    n_buckets = max(1, y.size // k)
    starts = np.arange(n_buckets) * y.size // n_buckets
    counts = np.diff(np.r_[starts, y.size])
    finite = np.isfinite(y)
    clean = np.where(finite, y, np.nan)
    n_ok = np.add.reduceat(finite.astype(np.int64), starts)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.add.reduceat(np.where(finite, y, 0.0), starts) / n_ok
    mean[n_ok == 0] = np.nan
    lo, hi = np.fmin.reduceat(clean, starts), np.fmax.reduceat(clean, starts)
    return np.asarray(t)[starts + (counts - 1) // 2], mean, lo, hi


def bands(ax: Axes, series: Sequence[tuple[np.ndarray, np.ndarray, dict]], *,
          k: int | None = None, alpha: float = 0.22, label_bands: bool = False) -> int:
    """Draw each (t, y, line style) of ``series``: with ``k`` (default ``band_size`` of the
    longest) above 1, all min-max bands first, then all bucket-mean lines on top (with
    ``label_bands``, labelled "<label>, mean" and "<label>, min–max"); else plain lines.
    Returns k."""
    k = band_size(max(len(y) for _, y, _ in series)) if k is None else k
    if k <= 1:
        for t, y, style in series:
            trace(ax, t, y, **style)
        return 1
    stats = [bucket_stats(t, y, k) for t, y, _ in series]
    for (tm, _, lo, hi), (_, _, style) in zip(stats, series):
        name = style.get("label") if label_bands else None
        ax.fill_between(tm, lo, hi, color=style.get("color"), alpha=alpha, lw=0, zorder=1,
                        label=f"{name}, min–max" if name else None)
    for (tm, mean, _, _), (_, _, style) in zip(stats, series):
        if label_bands and style.get("label"):
            style = {**style, "label": f"{style['label']}, mean"}
        ax.plot(tm, mean, zorder=3, **style)
    return k


def zoom_inset(ax: Axes, series: Sequence[tuple[np.ndarray, np.ndarray, dict]],
               t0: float, t1: float, title: str, *, upper: bool = True) -> Axes:
    """An inset in the right half of ``ax`` (upper or lower part) with every sample of each
    (t, y, style) in [t0, t1] [s], drawn as held steps (torques are held over a period)."""
    inset = ax.inset_axes([0.56, 0.52 if upper else 0.08, 0.42, 0.4])
    for t, y, style in series:
        w = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
        inset.plot(t[w], y[w], drawstyle="steps-post",
                   **{k: v for k, v in style.items() if k != "label"})
    size = STYLE["font_size"]
    inset.set_title(title, fontsize=size - 2, pad=2)
    inset.tick_params(labelsize=size - 3, pad=1)
    inset.grid(True, alpha=0.3)
    return inset


# --- log axes --------------------------------------------------------------------------------
LOG_FLOOR_MIN = 1e-12  # the lowest floor a log panel draws (the signal's unit)


def log_floor(arrays: Sequence[np.ndarray]) -> float | None:
    """The floor at which a log panel draws values ≤ 0 (a log axis cannot show them): a decade
    below the smallest positive finite value, at least ``LOG_FLOOR_MIN``; None when every
    finite value is above it (nothing to clip)."""
    data = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    data = data[np.isfinite(data)]
    positive = data[data > 0.0]
    floor = LOG_FLOOR_MIN if not positive.size else max(
        LOG_FLOOR_MIN, 10.0 ** (np.floor(np.log10(positive.min())) - 1.0))
    return float(floor) if (data < floor).any() else None


def clip_to_floor(y: np.ndarray, floor: float | None) -> np.ndarray:
    """``y`` with values below ``floor`` raised to it (unchanged for None)."""
    return y if floor is None else np.where(y < floor, floor, y)


def log_axis(ax: Axes, arrays: Sequence[np.ndarray]) -> None:
    """A log y-axis; when every positive value drawn is the same (a run whose error is 0,
    drawn at its floor), a decade either side of it, set first (autoscaling a single power
    of ten is singular and warns)."""
    data = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    data = data[np.isfinite(data) & (data > 0.0)]
    if data.size and data.min() == data.max():
        ax.set_ylim(data[0] / 10.0, data[0] * 10.0)
    ax.set_yscale("log")


def floor_line(ax: Axes, floor: float | None, unit: str) -> None:
    """The floor of a clipped log panel, as a labelled line (says what the panel did)."""
    if floor is not None:
        ax.axhline(floor, color="0.55", ls="-.", lw=0.8,
                   label=f"< {floor:.0e} {unit} and 0, drawn here")
