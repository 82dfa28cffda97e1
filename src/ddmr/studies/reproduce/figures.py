"""The figures of thesis chapter 5 and the extra comparisons: what each shows, how it is drawn
from the runs, and their rendering to PNG bytes with captions for the report.

``FIGURES`` holds one ``FigureSpec`` per reproduced thesis figure (Figs 5.1 and 5.8 are Simulink
block diagrams and are left out); ``COMPARISONS`` the ``cmp_*.png`` overlays. Figures are
``matplotlib.figure.Figure`` objects saved without pyplot, so rendering needs no backend; each
gets a constrained layout and a title wrapped to the figure's width, and a run that diverged is
named under the axes. ``build_figures`` gives the figures, ``render_figures`` their PNGs.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ddmr.analysis import overlays, plots
from ddmr.analysis.fmt import number
from ddmr.analysis.report import FigureEntry
from ddmr.studies.reproduce.experiments import RUNS, SATURATION_NM, Runs
from ddmr.studies.reproduce.figure_plots import (mark_diverged, start_overlay, velocity_errors,
                                                 velocity_pair, wheel_errors)
from ddmr.studies.reproduce.measures import first_period_torque, late_wheel_error, peak_after_first

__all__ = ["DPI", "FigureSpec", "FIGURES", "COMPARISONS", "FIGURE_RUNS", "render_figures",
           "build_figures"]

DPI = 110
RUNS_LABEL = {key: name for key, (name, _, _) in RUNS.items()}  # run key -> built-in scenario


@dataclass(frozen=True)
class FigureSpec:
    file: str
    number: str
    caption: str
    thesis_says: str
    ours: str
    render: Callable[[Runs], Figure]


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig5_02.png", "Fig 5.2", "Linear and angular velocity",
               "Both wheels at 0.78 N m: the angular velocity is zero and the robot accelerates "
               "along x only.", "Run open-loop-forward: v(t) grows linearly to 14.18 m/s, ω = 0.",
               lambda R: plots.plot_velocities(R["forward"])),
    FigureSpec("fig5_03.png", "Fig 5.3", "X axis, Y axis, rotational position, rotational "
               "position (left wheel theta) and rotational position (right wheel theta) under "
               "0.78Nm torque input",
               "The robot moves along x only; y and θ stay zero.",
               "Run open-loop-forward: x, y, θ and the wheel angles φ_r, φ_l.",
               lambda R: plots.plot_states(R["forward"])),
    FigureSpec("fig5_04.png", "Fig 5.4", "Forward motion by applying positive torques of 0.78Nm "
               "to each wheel",
               "The robot travels around 72 m in 10 s, with a velocity of 7.5 m/s.",
               "Run open-loop-forward: 70.909 m in 10 s, 14.18 m/s at 10 s.",
               lambda R: plots.plot_path(R["forward"])),
    FigureSpec("fig5_05.png", "Fig 5.5", "backward motion by applying negative torques of "
               "-0.78Nm to each wheel", "The robot moves the same amount, 72 m, backwards.",
               "Run open-loop-backward: the mirror image of Fig 5.4.",
               lambda R: plots.plot_path(R["backward"])),
    FigureSpec("fig5_06.png", "Fig 5.6", "Counter Clockwise Motion",
               "Only one wheel driven: the robot turns (counter-clockwise here).",
               "Run open-loop-ccw: 0.78 N m on the right wheel only.",
               lambda R: plots.plot_path(R["ccw"])),
    FigureSpec("fig5_07.png", "Fig 5.7", "Clockwise Motion of DDMR",
               "Driving the other wheel turns the robot the opposite way.",
               "Run open-loop-cw: 0.78 N m on the left wheel only.",
               lambda R: plots.plot_path(R["cw"])),
    FigureSpec("fig5_09.png", "Fig 5.9", "Tracking Along X, Y and Theta",
               "Tracking errors approach zero along x, y and θ: perfect tracking.",
               "Run thesis-circle-from-2-1-30deg (Ω = 1): x, y, θ against x_d, y_d, θ_d.",
               lambda R: plots.plot_states(R["circle_2_1_30"])),
    FigureSpec("fig5_10.png", "Fig 5.10", "Angular and Linear Velocity",
               "v and ω approach the desired 2 m/s and 2 rad/s.",
               "Left: thesis-circle-from-2-1-30deg at Ω = 1 (v, ω → 1). Right: Ω = 2 from "
               "(0, 0, 0) (→ 2). Commanded = outer-loop output v_c, ω_c. Axes clipped to the "
               "1-99 % range: the first samples reach far beyond.",
               lambda R: velocity_pair(R["circle_2_1_30"], R["circle_omega2"],
                                       ("Ω = 1 (Table 5.2 as written)", "Ω = 2"))),
    FigureSpec("fig5_11.png", "Fig 5.11", "Circular trajectory starting from point (0, 0)",
               "The robot achieves the desired trajectory just after moving nearly 2 m.",
               "Runs thesis-circle (start (0, 0, 0), the caption) and "
               "thesis-circle-from-2-1-30deg (the text's start), with the reference circle.",
               lambda R: overlays.plot_paths_overlay(
                   [R["circle_origin"], R["circle_2_1_30"]],
                   ["start (0, 0, 0)", "start (2, 1, π/6)"])),
    FigureSpec("fig5_12.png", "Fig 5.12", "Inner controller tracking error of right and left wheel",
               "The inner controller reduces the wheel-angle errors in finite time.",
               "Run thesis-circle-from-2-1-30deg: e_r = φ_rd − φ_r, e_l = φ_ld − φ_l.",
               lambda R: plots.plot_wheel_errors(R["circle_2_1_30"])),
    FigureSpec("fig5_13.png", "Fig 5.13", "Torque control input for right and Left motor.",
               "Initially about 150 N m on the right and the left motor.",
               "Run thesis-circle-from-2-1-30deg: applied torques.",
               lambda R: plots.plot_torques(R["circle_2_1_30"])),
    FigureSpec("fig5_14.png", "Fig 5.14", "Tracking error along XY plane",
               "From (1, 0, π/3) the robot approaches the desired trajectory in finite time "
               "with high precision.",
               "Run thesis-circle-from-1-0-60deg: position error |p − p_d| and heading error "
               "|θ_d − θ| (log axis), with the 1 cm / 0.01 rad band.",
               lambda R: plots.plot_tracking_errors(R["circle_1_0_60"])),
    FigureSpec("fig5_15.png", "Fig 5.15", "linear and angular velocity",
               "From another start the robot approaches in finite time.",
               "Run thesis-circle-from-1-0-60deg: v, ω against commanded and reference.",
               lambda R: plots.plot_velocities(R["circle_1_0_60"])),
    FigureSpec("fig5_16.png", "Fig 5.16", "Circular tracking starting from point (1m, 1m)",
               "From (1 m, 1 m) the robot approaches in finite time with high precision.",
               "Run thesis-circle-from-1-1-0: path in the plane with the reference circle.",
               lambda R: plots.plot_path(R["circle_1_1"])),
    FigureSpec("fig5_17.png", "Fig 5.17", "Tracking error under both model uncertainty and "
               "external disturbances",
               "Completely unaffected by the matched uncertainty; after the Gaussian torque at 3 s "
               "(right) and 5 s (left) the errors rise and return to zero in finite time.",
               "Run thesis-disturbed: position and heading errors (log axis) with the band.",
               lambda R: plots.plot_tracking_errors(R["disturbed"])),
    FigureSpec("fig5_18.png", "Fig 5.18", "linear and angular velocity dynamic controller under "
               "external disturbance.",
               "The velocity error is disturbed by the random torque but abruptly returns to zero; "
               "robust to the matched uncertainty.",
               "Run thesis-disturbed: v, ω against the commanded v_c, ω_c; below, the velocity "
               "errors |v_c − v|, |ω_c − ω| the verdict measures (log axis, beside the "
               "undisturbed run), with its 0.01 tolerance and its window from 5.5 s.",
               lambda R: velocity_errors(R["disturbed"], R["undisturbed"])),
    FigureSpec("fig5_19.png", "Fig 5.19", "Rotational position of each wheels under disturbances",
               "The inner controller rejects both disturbances after 3 s and 5 s.",
               "Run thesis-disturbed: wheel angles φ against φ_d; below, the wheel-angle errors "
               "|e_r|, |e_l| the verdict measures (log axis, beside the undisturbed run), with "
               "its 0.01 rad tolerance and its window from 5.5 s.",
               lambda R: wheel_errors(R["disturbed"], R["undisturbed"])),
    FigureSpec("fig5_20.png", "Fig 5.20", "Torque both wheels under uncertainty and external "
               "disturbances",
               "A starting magnitude of 150 N m on both wheels; high-frequency torque while the "
               "Gaussian disturbance acts.",
               "Run thesis-disturbed: applied torques (the disturbance torque is not included).",
               lambda R: plots.plot_torques(R["disturbed"])),
    FigureSpec("fig5_21.png", "Fig 5.21", "Circular trajectory tracking under disturbances",
               "The robot achieves the desired trajectory despite both disturbances.",
               "Run thesis-disturbed: path with the reference circle.",
               lambda R: plots.plot_path(R["disturbed"])),
    FigureSpec("fig5_22.png", "Fig 5.22", "Sliding surface inner and outer controller",
               "The sliding surface is free from oscillation due to switching: no chattering.",
               "Run thesis-disturbed: inner s_r, s_l and outer s_trans, s_rot (symmetric-log "
               "axis, linear within ±0.1).",
               lambda R: plots.plot_sliding(R["disturbed"])),
)


# the runs each thesis figure draws (to name those that diverged)
FIGURE_RUNS: dict[str, tuple[str, ...]] = {
    "fig5_02.png": ("forward",), "fig5_03.png": ("forward",), "fig5_04.png": ("forward",),
    "fig5_05.png": ("backward",), "fig5_06.png": ("ccw",), "fig5_07.png": ("cw",),
    "fig5_09.png": ("circle_2_1_30",), "fig5_10.png": ("circle_2_1_30", "circle_omega2"),
    "fig5_11.png": ("circle_origin", "circle_2_1_30"), "fig5_12.png": ("circle_2_1_30",),
    "fig5_13.png": ("circle_2_1_30",), "fig5_14.png": ("circle_1_0_60",),
    "fig5_15.png": ("circle_1_0_60",), "fig5_16.png": ("circle_1_1",),
    "fig5_17.png": ("disturbed",), "fig5_18.png": ("disturbed", "undisturbed"),
    "fig5_19.png": ("disturbed", "undisturbed"), "fig5_20.png": ("disturbed",),
    "fig5_21.png": ("disturbed",), "fig5_22.png": ("disturbed",),
}


def _comparison_text(runs: Runs, keys: tuple[str, ...], labels: tuple[str, ...]) -> str:
    """One sentence per run of a comparison: band entry, final error, torques, energy, late
    wheel-angle error and switching rate."""
    parts = []
    for key, label in zip(keys, labels):
        entered = number(runs.m(key, "time_position_within"), 4, unit="s", missing="none")
        final = number(runs.m(key, "final_position_error"), 2, unit="m", missing="none")
        parts.append(
            f"{label}: band entered at {entered}, final error {final}, first-period "
            f"torque {first_period_torque(runs[key]):.0f} N m, peak after it "
            f"{peak_after_first(runs, key):.0f} N m, energy {runs.m(key, 'energy'):.0f} J, "
            f"max |e| after 5 s {late_wheel_error(runs[key]):.1e} rad, s switching "
            f"{max(runs.m(key, 'switching_rate_r'), runs.m(key, 'switching_rate_l')):.0f}/s")
    return ". ".join(parts) + "."


# file, title, thesis context, runs, labels, figure function (results, labels) -> Figure
COMPARISONS: tuple[tuple[str, str, str, tuple[str, ...], tuple[str, ...], Callable], ...] = (
    ("cmp_literal.png", "Eq 4.29 as printed ('thesis-literal') vs corrected",
     "The thesis prints G(e) where G′(e)ė belongs. The outer loop dominates the posture error, "
     "so the two track alike; they differ in the wheel-angle error and the start-up torque.",
     ("circle_origin", "literal_origin", "circle_2_1_30", "literal_2_1_30"),
     ("corrected, (0,0,0)", "thesis-literal, (0,0,0)", "corrected, (2,1,π/6)",
      "thesis-literal, (2,1,π/6)"), start_overlay),
    ("cmp_saturation.png", "Actuator limit 150 N m vs none",
     "What the thesis's '≈ 150 N m' would take: the same runs with |τ| ≤ 150 N m (dotted).",
     ("circle_origin", "saturated_origin", "disturbed", "saturated_disturbed"),
     ("unlimited, (0,0,0)", "|τ| ≤ 150 N m, (0,0,0)", "unlimited, disturbed",
      "|τ| ≤ 150 N m, disturbed"),
     lambda results, labels: start_overlay(results, labels, limit=SATURATION_NM)),
    ("cmp_disturbances.png", "Undisturbed vs matched only vs both disturbances: tracking errors",
     "Isolates the matched uncertainty sin(20 t) from the external Gaussian torque.",
     ("undisturbed", "matched_only", "disturbed"),
     ("no disturbance", "matched sin(20 t) only", "matched + Gaussian torque"),
     overlays.plot_errors_overlay),
)


def _titled(fig: Figure, title: str) -> Figure:
    """``fig`` with a constrained layout and ``title`` wrapped until it fits the width."""
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.set_layout_engine("constrained")
    width = len(title)
    text = fig.suptitle(title, fontsize=10)
    renderer = fig.canvas.get_renderer()
    while width > 20 and text.get_window_extent(renderer).width > 0.96 * fig.bbox.width:
        width = int(width * 0.85)
        text.set_text(textwrap.fill(title, width))
    return fig


def build_figures(runs: Runs) -> Iterator[tuple[FigureEntry, Figure]]:
    """Every thesis figure, then every comparison, as (entry without PNG, titled figure)."""
    for spec in FIGURES:
        fig = _titled(spec.render(runs), f"{spec.number} (reproduced): {spec.caption}")
        keys = FIGURE_RUNS[spec.file]
        mark_diverged(fig, [runs[k] for k in keys], [RUNS_LABEL.get(k, k) for k in keys])
        yield FigureEntry(spec.file, spec.number, spec.caption, spec.thesis_says, spec.ours,
                          b""), fig
    for file, title, says, keys, labels, plot in COMPARISONS:
        fig = _titled(plot([runs[k] for k in keys], list(labels)), title)
        mark_diverged(fig, [runs[k] for k in keys], list(labels))
        yield FigureEntry(file, "Comparison", title, says, _comparison_text(runs, keys, labels),
                          b""), fig


def _png(fig: Figure, dpi: int) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    fig.clf()
    return buf.getvalue()


def render_figures(runs: Runs, *, dpi: int = DPI) -> tuple[list[FigureEntry], list[FigureEntry]]:
    """(thesis figures, comparison figures) as PNG bytes with their captions."""
    entries = [replace(entry, png=_png(fig, dpi)) for entry, fig in build_figures(runs)]
    return entries[:len(FIGURES)], entries[len(FIGURES):]
