"""Reproduce thesis chapter 5: run every experiment, draw every result figure, check every claim.

``reproduce_thesis(out_dir)`` runs the open-loop torque tests (Figs 5.2-5.7), the circular
tracking runs from the thesis's starting poses (Figs 5.9-5.16), the disturbed run (Figs
5.17-5.22) and the extra runs the claims need (Ω = 2, matched uncertainty only, the printed eq
4.29, actuator saturation), then writes ``fig5_XX.png`` per thesis figure, ``cmp_*.png``
comparisons, ``claims.json`` and a self-contained ``report.html``, each file atomically.

Every verdict is a function of the measured results with a tolerance stated beside it
(``CLAIMS``); nothing is hard-coded.  Figs 5.1 and 5.8 are Simulink block diagrams and are not
reproduced.
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import ddmr  # noqa: E402
from ddmr.analysis import plots  # noqa: E402
from ddmr.sim.files import atomic_path, git_commit, jsonable  # noqa: E402
from ddmr.analysis.metrics import compute_metrics, finite_time_bound, tracking_errors  # noqa: E402
from ddmr.analysis.report import (Claim, FigureEntry, Provenance, claims_to_json,  # noqa: E402
                         render_report)
from ddmr.config import load_scenario  # noqa: E402
from ddmr.sim import SimResult, simulate  # noqa: E402

__all__ = ["RUNS", "FIGURES", "COMPARISONS", "CLAIMS", "NOTES", "Runs", "Reproduction",
           "run_experiments", "evaluate_claims", "render_figures", "reproduce_thesis",
           "THESIS_DISTANCE_M", "POS_BAND_M", "HEAD_BAND_RAD", "BASELINE_INNER",
           "BASELINE_SCENARIOS", "baseline_key", "run_baselines"]

DPI = 110
POS_BAND_M = 0.01  # [m] "on the trajectory" band, the metrics' default
HEAD_BAND_RAD = 0.01  # [rad]
THESIS_DISTANCE_M = 72.0  # [m] Fig 5.4 text
SATURATION_NM = 150.0  # [N m] the thesis's "about 150 N m", used as an actuator limit

# key -> (built-in scenario, --set overrides, what it is for)
RUNS: dict[str, tuple[str, tuple[str, ...], str]] = {
    "forward": ("open-loop-forward", (), "Figs 5.2-5.4: +0.78 N m on both wheels"),
    "backward": ("open-loop-backward", (), "Fig 5.5: −0.78 N m on both wheels"),
    "ccw": ("open-loop-ccw", (), "Fig 5.6: 0.78 N m on the right wheel only"),
    "cw": ("open-loop-cw", (), "Fig 5.7: 0.78 N m on the left wheel only"),
    "circle_2_1_30": ("thesis-circle-from-2-1-30deg", (),
                      "Figs 5.9, 5.10, 5.12, 5.13, 5.11 overlay: start (2, 1, π/6), Ω = 1"),
    "circle_origin": ("thesis-circle", (), "Fig 5.11: start (0, 0, 0) per its caption, Ω = 1"),
    "circle_1_0_60": ("thesis-circle-from-1-0-60deg", (), "Figs 5.14, 5.15: start (1, 0, π/3)"),
    "circle_1_1": ("thesis-circle-from-1-1-0", (), "Fig 5.16: start (1, 1, 0)"),
    "circle_omega2": ("thesis-circle-omega2", (), "Fig 5.10 claim: Ω = 2 from (0, 0, 0)"),
    "disturbed": ("thesis-disturbed", (), "Figs 5.17-5.22: Table 5.4 disturbances, (0, 0, 0)"),
    "matched_only": ("thesis-disturbed", ("name=thesis-disturbed-matched-only",
                                          "disturbance.external.variance=0.0"),
                     "matched sin(20 t) only"),
    "undisturbed": ("thesis-disturbed", ("name=thesis-disturbed-off",
                                         "disturbance.external.variance=0.0",
                                         "disturbance.matched.amplitude=0.0"),
                    "the disturbed run's setting with both disturbances off"),
    "literal_2_1_30": ("thesis-circle-from-2-1-30deg",
                       ("name=thesis-literal-from-2-1-30deg",
                        "controller.inner.variant=thesis-literal"),
                       "eq 4.29 as printed, start (2, 1, π/6)"),
    "literal_origin": ("thesis-circle", ("name=thesis-literal-circle",
                                         "controller.inner.variant=thesis-literal"),
                       "eq 4.29 as printed, start (0, 0, 0)"),
    "saturated_origin": ("thesis-circle", ("name=thesis-circle-sat150",
                                           f"controller.torque_limit={SATURATION_NM}"),
                         "torque limit 150 N m, start (0, 0, 0)"),
    "saturated_disturbed": ("thesis-disturbed", ("name=thesis-disturbed-sat150",
                                                 f"controller.torque_limit={SATURATION_NM}"),
                            "torque limit 150 N m, disturbed"),
}

NOTES = (
    "Starting poses. The thesis text states (2 m, 1 m, π/6) before Fig 5.9, (1, 0, π/3) before "
    "Fig 5.14, and the captions of Figs 5.11 and 5.16 say (0, 0) and (1 m, 1 m). We run Figs "
    "5.9, 5.10, 5.12 and 5.13 from (2, 1, π/6) as the text says; Fig 5.11 from (0, 0, 0) as its "
    "caption says, with the (2, 1, π/6) run overlaid; Figs 5.14-5.15 from (1, 0, π/3); Fig 5.16 "
    "from (1, 1, 0). Section 5.3 gives no start for the disturbed run (Figs 5.17-5.22); we use "
    "(0, 0, 0), the built-in 'thesis-disturbed'. (2, 1) is the reference point at t = 0, so from "
    "(2, 1, π/6) the robot starts on the trajectory with only a heading error of π/3.",
    "Reference. Table 5.2 writes x_d = 1 + cos t, y_d = 1 + sin t (Ω = 1 rad/s, so v_d = 1 m/s, "
    "ω_d = 1 rad/s) but also v_r = ω_r = 2. All figures use Ω = 1 as written; a run at Ω = 2 "
    "checks the Fig 5.10 claim of 2 m/s and 2 rad/s.",
    "Simulation. Sampled-data controller at T = 1 ms with zero-order hold, plant by RK4 with 4 "
    "substeps, thesis gains of Table 5.3, the corrected equations listed under Errata. The "
    "external torque is N(0, 10 (N m)²), held 0.1 s, seed 0, on from 3 s (right) and 5 s (left) "
    "and left on to the end (Table 5.4 gives no end); the two wheels draw independent streams "
    "spawned from seed 0 (ddmr.disturbances), where Simulink's 'seed = 0' on both would make them "
    "identical.",
    "Bands. 'On the trajectory' means position error ≤ 1 cm and heading error ≤ 0.01 rad, "
    "entered and kept to the end of the run (or of the window considered).",
)


# ---------------------------------------------------------------------------------------------
# running

@dataclass
class Runs:
    """The results and metrics of every run in ``RUNS``."""

    results: dict[str, SimResult]
    metrics: dict[str, dict[str, Any]]

    def __getitem__(self, key: str) -> SimResult:
        return self.results[key]

    def m(self, key: str, name: str) -> Any:
        return self.metrics[key][name]


def run_experiments(keys: tuple[str, ...] | None = None) -> Runs:
    """Simulate the runs of ``RUNS`` (all by default, then also the baselines of
    ``BASELINE_INNER`` on ``BASELINE_SCENARIOS``) and measure each."""
    results: dict[str, SimResult] = {}
    metrics: dict[str, dict[str, Any]] = {}
    for key in keys or tuple(RUNS):
        name, overrides, _ = RUNS[key]
        result = simulate(load_scenario(name, overrides))
        results[key] = result
        metrics[key] = compute_metrics(result, pos_tol=POS_BAND_M, head_tol=HEAD_BAND_RAD)
    runs = Runs(results, metrics)
    if keys is None:
        run_baselines(runs)
    return runs


# The thesis claims its inner GFTSMC-QR improves convergence speed, precision and chattering over
# earlier sliding-mode designs but compares against none. These inner laws run under the same
# outer law (eq 4.18), on the same scenarios and seeds, with their documented defaults
# (docs/controllers.md), so the comparison isolates the inner loop the thesis proposes.
BASELINE_INNER: dict[str, str] = {
    "smc-sign": "classical SMC, sign",
    "smc": "classical SMC, boundary layer",
    "tsmc": "terminal SMC",
    "ntsmc": "non-singular terminal SMC",
    "gft-exp": "GFT surface + exponential reaching law",
}
BASELINE_SCENARIOS = ("circle_origin", "circle_2_1_30", "circle_1_0_60", "circle_1_1",
                      "disturbed")


def baseline_key(scenario_key: str, inner: str) -> str:
    """Key in ``Runs`` of baseline ``inner`` on the scenario of run ``scenario_key``."""
    return f"{scenario_key}|{inner}"


def run_baselines(runs: Runs) -> None:
    """Add the ``BASELINE_INNER`` laws on the ``BASELINE_SCENARIOS`` runs' scenarios to ``runs``."""
    from ddmr.studies.compare import with_controller
    from ddmr.config.registry import controller_config

    for key in BASELINE_SCENARIOS:
        base = runs[key].scenario
        for inner in BASELINE_INNER:
            scenario = with_controller(base, controller_config(f"thesis-gftsm+{inner}"))
            result = simulate(scenario)
            runs.results[baseline_key(key, inner)] = result
            runs.metrics[baseline_key(key, inner)] = compute_metrics(
                result, pos_tol=POS_BAND_M, head_tol=HEAD_BAND_RAD)


# ---------------------------------------------------------------------------------------------
# measurements shared by the claims

def distance_travelled(result: SimResult) -> np.ndarray:
    """Path length ∫|v| dt [m] up to each sample (left rectangle rule, as the metrics)."""
    T = result.scenario.sim.control_period
    return np.concatenate([[0.0], np.cumsum(np.abs(result.v[:-1]) * T)])


def _enter_and_stay(t: np.ndarray, inside: np.ndarray) -> float | None:
    """First time from which ``inside`` holds to the end of the given window; None if never."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.nonzero(~inside)[0]
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def _window(result: SimResult, t0: float, t1: float) -> np.ndarray:
    return (result.t >= t0 - 1e-12) & (result.t <= t1 + 1e-12)


def _within_bands(result: SimResult) -> np.ndarray:
    pos, head = tracking_errors(result)
    return (pos <= POS_BAND_M) & (head <= HEAD_BAND_RAD)


def _first_period_torque(result: SimResult) -> float:
    return float(np.max(np.abs(result.tau[0])))


def _peak_after_first(runs: Runs, key: str) -> float:
    return float(max(runs.m(key, "peak_tau_r_after_first"), runs.m(key, "peak_tau_l_after_first")))


def _fmt(x: float | None, unit: str = "", digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "none"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


def _verdict(ok: bool) -> str:
    return "confirmed" if ok else "refuted"


# ---------------------------------------------------------------------------------------------
# claims: each a small function of the runs with its tolerance written beside it

def claim_distance(runs: Runs) -> Claim:
    tol = 0.03  # relative; ≈ 2 m, a fifth of a 10 m grid spacing on an ~80 m plot axis
    r = runs["forward"]
    dist = float(math.hypot(r.signal("x")[-1], r.signal("y")[-1]))
    rel = abs(dist - THESIS_DISTANCE_M) / THESIS_DISTANCE_M
    return Claim(
        "open-loop-distance", "5.4",
        "0.78 N m on both wheels: the robot travels about 72 m in 10 s",
        "≈ 72 m", f"{dist:.3f} m (analytic 70.909 m)", _verdict(rel <= tol),
        f"|measured − 72| / 72 ≤ {tol:.0%} (reading precision of a plot)",
        f"Off by {rel:.1%}; 72 m is a reading of the thesis plot, the exact value is "
        "½·v̇·t² with v̇ = 2τ/(r(m + 2I_w/r²)) = 1.418 m/s².",
        {"distance_m": dist, "relative_error": rel})


def claim_speed(runs: Runs) -> Claim:
    tol = 0.03
    r = runs["forward"]
    v_end = float(r.v[-1])
    v_mean = float(math.hypot(r.signal("x")[-1], r.signal("y")[-1]) / r.t[-1])
    rel_end = abs(v_end - 7.5) / 7.5
    rel_mean = abs(v_mean - 7.5) / 7.5
    return Claim(
        "open-loop-speed", "5.4", "… with a velocity of 7.5 m/s", "7.5 m/s",
        f"{v_end:.3f} m/s at 10 s; mean speed {v_mean:.3f} m/s",
        _verdict(min(rel_end, rel_mean) <= tol),
        f"speed at 10 s or mean speed within {tol:.0%} of 7.5 m/s",
        "Under constant torque the speed grows linearly (1.418 m/s²) to 14.18 m/s at 10 s; even "
        "the mean speed (distance / 10 s) is 7.09 m/s, and the thesis's own 72 m in 10 s is "
        "7.2 m/s, neither 7.5.",
        {"speed_end_mps": v_end, "mean_speed_mps": v_mean})


def claim_straight(runs: Runs) -> Claim:
    tol = 1e-9
    r = runs["forward"]
    dev = float(max(np.max(np.abs(r.omega)), np.max(np.abs(r.signal("y"))),
                    np.max(np.abs(r.signal("theta")))))
    return Claim(
        "open-loop-straight", "5.2, 5.3",
        "equal torques: angular velocity, y and θ stay zero; the robot accelerates along x only",
        "ω = 0, y = 0, θ = 0", f"max(|ω|, |y|, |θ|) = {dev:.2e}", _verdict(dev <= tol),
        f"all ≤ {tol:g}", "The two wheels get equal torques and the robot is symmetric.",
        {"max_deviation": dev})


def claim_backward(runs: Runs) -> Claim:
    tol = 0.03
    f, b = runs["forward"], runs["backward"]
    mirror = float(np.max(np.abs(f.signal("x") + b.signal("x"))))
    dist = float(math.hypot(b.signal("x")[-1], b.signal("y")[-1]))
    rel = abs(dist - THESIS_DISTANCE_M) / THESIS_DISTANCE_M
    ok = mirror <= 1e-9 and rel <= tol and b.signal("x")[-1] < 0
    return Claim(
        "open-loop-backward", "5.5", "−0.78 N m: the robot moves back the same ≈ 72 m",
        "≈ 72 m backwards", f"x(10 s) = {b.signal('x')[-1]:.3f} m; |x_fwd + x_back| ≤ {mirror:.1e}",
        _verdict(ok), f"mirror image of the forward run (≤ 1e-9 m) and within {tol:.0%} of 72 m",
        "The model is odd in the torque from rest.", {"distance_m": dist, "mirror_error_m": mirror})


def claim_turning(runs: Runs) -> Claim:
    ccw, cw = runs["ccw"], runs["cw"]
    th_ccw, th_cw = float(ccw.signal("theta")[-1]), float(cw.signal("theta")[-1])
    mirror = float(np.max(np.abs(ccw.signal("y") + cw.signal("y"))))
    ok = th_ccw > 0 > th_cw and mirror <= 1e-9
    return Claim(
        "open-loop-turning", "5.6, 5.7",
        "one wheel driven: the robot turns counter-clockwise / clockwise (opposite directions)",
        "right only → CCW, left only → CW", f"θ(10 s) = {th_ccw:.2f} rad (right), "
        f"{th_cw:.2f} rad (left); paths mirror to {mirror:.1e} m",
        _verdict(ok), "θ(10 s) > 0 for the right wheel, < 0 for the left, mirrored paths (1e-9 m)",
        "Driving one wheel yaws the robot towards the other wheel.",
        {"theta_end_right_only_rad": th_ccw, "theta_end_left_only_rad": th_cw})


def claim_tracking(runs: Runs) -> Claim:
    tol_p, tol_h = 1e-3, 1e-3  # [m], [rad]: "perfect tracking", ten times tighter than the band
    keys = ("circle_2_1_30", "circle_origin", "circle_1_0_60", "circle_1_1")
    pos = max(runs.m(k, "final_position_error") for k in keys)
    head = max(runs.m(k, "final_heading_error") for k in keys)
    times = {k: runs.m(k, "time_position_within") for k in keys}
    ok = pos <= tol_p and head <= tol_h and all(t is not None for t in times.values())
    return Claim(
        "tracking-zero-error", "5.9, 5.14, 5.16",
        "from each start the tracking errors approach zero ('perfect tracking')", "→ 0",
        f"worst final errors {pos:.2e} m, {head:.2e} rad over the four starts",
        _verdict(ok), f"final position error ≤ {tol_p:g} m and heading ≤ {tol_h:g} rad, every "
        "start entering the 1 cm band for good",
        "Errors settle at the 10 µm level; exact zero is not reached by a sampled controller.",
        {"worst_final_position_error_m": pos, "worst_final_heading_error_rad": head,
         **{f"time_within_{k}_s": v for k, v in times.items()}})


def _reach_path(runs: Runs, key: str) -> tuple[float | None, float | None, float | None]:
    """(time [s], path length [m]) to enter and stay within the position band, and path length
    [m] to enter and stay within 1 cm of the circle itself (ignoring where the reference is)."""
    r = runs[key]
    t_in = runs.m(key, "time_position_within")
    s = distance_travelled(r)
    path_in = None if t_in is None else float(s[np.searchsorted(r.t, t_in - 1e-12)])
    ref = r.scenario.reference
    off_circle = np.abs(np.hypot(r.signal("x") - ref.center_x, r.signal("y") - ref.center_y)
                        - ref.radius)
    t_c = _enter_and_stay(r.t, off_circle <= POS_BAND_M)
    path_c = None if t_c is None else float(s[np.searchsorted(r.t, t_c - 1e-12)])
    return t_in, path_in, path_c


def claim_two_metres(runs: Runs) -> Claim:
    tol = 0.5  # [m] "nearly 2 m"
    t0, p0, c0 = _reach_path(runs, "circle_origin")
    t1, p1, c1 = _reach_path(runs, "circle_2_1_30")
    ok = p0 is not None and abs(p0 - 2.0) <= tol
    return Claim(
        "reach-after-2m", "5.11",
        "the robot reaches the desired trajectory after moving nearly 2 m", "≈ 2 m",
        f"from (0,0,0): {_fmt(p0, 'm', 3)} travelled (band entered at {_fmt(t0, 's', 3)}); "
        f"from (2,1,π/6): {_fmt(p1, 'm', 3)}", _verdict(ok),
        f"path length before entering (and keeping) the 1 cm position band within ±{tol} m of "
        "2 m, for the caption's start (0, 0, 0)",
        f"Being within 1 cm of the circle, wherever the reference is, takes {_fmt(c0, 'm', 3)} "
        f"from (0,0,0) and {_fmt(c1, 'm', 3)} from (2,1,π/6): also not 2 m. The straight-line "
        "distance from (0,0) to the circle is only 0.41 m.",
        {"path_to_band_origin_m": p0, "time_to_band_origin_s": t0, "path_to_band_2_1_30_m": p1,
         "path_to_circle_origin_m": c0, "path_to_circle_2_1_30_m": c1})


def _torque_claim(runs: Runs, key: str, cid: str, figure: str, start: str) -> Claim:
    tol = 0.25  # relative: "approximately 150 N m"
    first = _first_period_torque(runs[key])
    after = _peak_after_first(runs, key)
    t = runs[key].t
    late = float(np.max(np.abs(runs[key].tau[t >= 0.1])))
    ok_first = abs(first - 150.0) <= tol * 150.0
    ok_after = abs(after - 150.0) <= tol * 150.0
    return Claim(
        cid, figure, "an initial torque of approximately 150 N m on each wheel", "≈ 150 N m",
        f"first control period {first:.0f} N m; peak after it {after:.0f} N m; "
        f"peak from 0.1 s on {late:.1f} N m ({start})",
        _verdict(ok_first or ok_after),
        f"first-period |τ| or the peak after the first period within ±{tol:.0%} of 150 N m",
        "At t = 0 the wheel-speed command jumps from rest to hundreds of rad/s and the computed "
        "torque answers in one 1 ms period. A 150 N m actuator limit changes little: see the "
        "saturation claim and comparison.",
        {"first_period_torque_Nm": first, "peak_after_first_Nm": after,
         "peak_from_0.1s_Nm": late})


def claim_torque_5_13(runs: Runs) -> Claim:
    return _torque_claim(runs, "circle_2_1_30", "initial-torque-150-fig5.13", "5.13",
                         "start (2, 1, π/6)")


def claim_torque_5_20(runs: Runs) -> Claim:
    return _torque_claim(runs, "disturbed", "initial-torque-150-fig5.20", "5.20",
                         "disturbed run, start (0, 0, 0)")


def claim_saturation(runs: Runs) -> Claim:
    tol = 0.5  # [s] extra settling time allowed for the saturated run
    free, sat = "circle_origin", "saturated_origin"
    t_free, t_sat = runs.m(free, "time_position_within"), runs.m(sat, "time_position_within")
    err = runs.m(sat, "final_position_error")
    r = runs[sat]
    at_limit = float(np.mean(np.max(np.abs(r.tau), axis=1) >= SATURATION_NM - 1e-9)
                     * r.scenario.sim.t_final)
    ok = t_sat is not None and t_free is not None and t_sat <= t_free + tol and err <= POS_BAND_M
    return Claim(
        "saturation-150", "5.13, 5.20",
        "150 N m of torque suffices to track (what the '≈ 150 N m' would take)",
        "≤ 150 N m", f"with |τ| ≤ 150 N m: band entered at {_fmt(t_sat, 's', 4)} "
        f"(unlimited {_fmt(t_free, 's', 4)}), {at_limit:.3f} s spent at the limit, final error "
        f"{err:.1e} m", _verdict(ok),
        f"a 150 N m limit delays entry into the 1 cm band by ≤ {tol} s and keeps the final error "
        "within it (start (0, 0, 0))",
        "The large first-period torque is a transient of the unlimited computed-torque law; a "
        "150 N m actuator still tracks.",
        {"time_within_saturated_s": t_sat, "time_within_unlimited_s": t_free,
         "time_at_limit_s": at_limit, "final_position_error_saturated_m": err})


def claim_velocity_2(runs: Runs) -> Claim:
    tol = 0.02  # relative
    def late_mean(key: str) -> tuple[float, float]:
        r = runs[key]
        sel = r.t >= r.t[-1] - 2.0
        return float(np.mean(r.v[sel])), float(np.mean(r.omega[sel]))
    v1, w1 = late_mean("circle_2_1_30")
    v2, w2 = late_mean("circle_omega2")
    ok1 = abs(v1 - 2) <= 2 * tol and abs(w1 - 2) <= 2 * tol
    ok2 = abs(v2 - 2) <= 2 * tol and abs(w2 - 2) <= 2 * tol
    return Claim(
        "velocity-2", "5.10", "v and ω approach the desired 2 m/s and 2 rad/s",
        "2 m/s, 2 rad/s", f"Ω = 1 (Table 5.2's cos t): v → {v1:.3f} m/s, ω → {w1:.3f} rad/s; "
        f"Ω = 2: v → {v2:.3f}, ω → {w2:.3f}", _verdict(ok1),
        f"mean over the last 2 s within {tol:.0%} of 2, for the trajectory as written (Ω = 1)",
        "Table 5.2 is inconsistent: x_d = 1 + cos t gives v_d = ω_d = 1. Only Ω = 2 gives 2 m/s "
        f"and 2 rad/s, and there the claim {'holds' if ok2 else 'fails too'}.",
        {"v_omega1_mps": v1, "w_omega1_radps": w1, "v_omega2_mps": v2, "w_omega2_radps": w2,
         "omega2_within_tolerance": float(ok2)})


def claim_disturbance_recovery(runs: Runs) -> Claim:
    r = runs["disturbed"]
    ext = r.scenario.disturbance.external
    inside = _within_bands(r)
    pos, head = tracking_errors(r)
    windows = ((ext.t_on_right, ext.t_on_left), (ext.t_on_left, r.t[-1]))
    entries, peaks = [], []
    for t0, t1 in windows:
        w = _window(r, t0, t1)
        entries.append(_enter_and_stay(r.t[w], inside[w]))
        peaks.append((float(pos[w].max()), float(head[w].max())))
    ok = all(e is not None for e in entries)
    return Claim(
        "disturbance-recovery", "5.17",
        "after the Gaussian torque starts (3 s right, 5 s left) the errors return to zero",
        "→ 0 after each onset", f"peak errors {peaks[0][0] * 100:.2f} cm / {peaks[0][1]:.3f} rad "
        f"in 3-5 s, {peaks[1][0] * 100:.2f} cm / {peaks[1][1]:.3f} rad in 5-10 s; final "
        f"{pos[-1] * 100:.2f} cm / {head[-1]:.3f} rad", _verdict(ok),
        "after each onset the errors re-enter the 1 cm / 0.01 rad band and keep it until the next "
        "onset or the end",
        "The external torque (σ = 3.16 N m ≈ 73 rad/s² at the wheel) exceeds ρ_max + σ = 10.5 "
        "rad/s², so sliding is lost while it acts; the error stays bounded at the centimetre / "
        "few-centiradian level but does not return to zero.",
        {"entry_after_right_onset_s": entries[0], "entry_after_left_onset_s": entries[1],
         "peak_pos_3_5_m": peaks[0][0], "peak_head_3_5_rad": peaks[0][1],
         "peak_pos_5_10_m": peaks[1][0], "peak_head_5_10_rad": peaks[1][1]})


def claim_velocity_recovery(runs: Runs) -> Claim:
    tol = 0.01  # [m/s], [rad/s] RMS of the command-minus-actual velocity
    def rms_err(key: str, t0: float) -> tuple[float, float]:
        r = runs[key]
        w = r.t >= t0
        return (float(np.sqrt(np.mean((r.signal("v_c") - r.v)[w] ** 2))),
                float(np.sqrt(np.mean((r.signal("omega_c") - r.omega)[w] ** 2))))
    t0 = runs["disturbed"].scenario.disturbance.external.t_on_left + 0.5
    dv, dw = rms_err("disturbed", t0)
    uv, uw = rms_err("undisturbed", t0)
    return Claim(
        "velocity-recovery", "5.18",
        "the velocity error caused by the external disturbance abruptly returns to zero",
        "→ 0", f"RMS (v_c − v, ω_c − ω) after {t0:g} s: {dv:.3f} m/s, {dw:.3f} rad/s "
        f"(undisturbed {uv:.1e}, {uw:.1e})", _verdict(dv <= tol and dw <= tol),
        f"RMS velocity error after {t0:g} s ≤ {tol} m/s and ≤ {tol} rad/s",
        "The velocity error follows the held Gaussian torque for as long as it acts.",
        {"rms_v_err_mps": dv, "rms_w_err_radps": dw, "rms_v_err_undisturbed_mps": uv,
         "rms_w_err_undisturbed_radps": uw})


def claim_wheel_rejection(runs: Runs) -> Claim:
    tol = 0.01  # [rad] wheel-angle error band
    r = runs["disturbed"]
    ext = r.scenario.disturbance.external
    e = np.maximum(np.abs(r.signal("e_r")), np.abs(r.signal("e_l")))
    w = r.t >= ext.t_on_left + 0.5
    peak = float(e[w].max())
    und = runs["undisturbed"]
    peak_u = float(np.maximum(np.abs(und.signal("e_r")), np.abs(und.signal("e_l")))[w].max())
    return Claim(
        "wheel-rejection", "5.19", "the inner controller rejects both disturbances (wheel angles)",
        "wheel-angle error → 0", f"max |e| after {ext.t_on_left + 0.5:g} s: {peak:.3f} rad "
        f"(undisturbed {peak_u:.1e} rad)", _verdict(peak <= tol),
        f"max wheel-angle error after the left onset + 0.5 s ≤ {tol} rad",
        "Rejected only in part: the error stays bounded but well outside the undisturbed level.",
        {"peak_wheel_error_rad": peak, "peak_wheel_error_undisturbed_rad": peak_u})


def claim_matched(runs: Runs) -> Claim:
    tol = 1e-3  # [m] a tenth of the 1 cm band
    a, b = runs["matched_only"], runs["undisturbed"]
    dev = np.hypot(a.signal("x") - b.signal("x"), a.signal("y") - b.signal("y"))
    dth = float(np.max(np.abs(a.signal("theta") - b.signal("theta"))))
    peak = float(dev.max())
    return Claim(
        "matched-insensitive", "5.17-5.19",
        "the controller is completely unaffected by the matched uncertainty sin(20 t)",
        "no effect", f"max path difference matched-only vs undisturbed {peak * 1e3:.3f} mm, "
        f"heading {dth:.1e} rad", _verdict(peak <= tol),
        f"max |p_matched − p_undisturbed| ≤ {tol * 1e3:g} mm over the whole run",
        "|ρ| = 1 rad/s² < ρ_max + σ: the reaching law dominates it, as designed.",
        {"max_path_difference_m": peak, "max_heading_difference_rad": dth})


def claim_chattering(runs: Runs) -> Claim:
    rate_tol, share_tol = 10.0, 0.5  # [1/s], [1]
    rows = {}
    for key in ("disturbed", "circle_2_1_30"):
        rows[key] = (max(runs.m(key, "switching_rate_r"), runs.m(key, "switching_rate_l")),
                     max(runs.m(key, "spectral_share_r"), runs.m(key, "spectral_share_l")),
                     max(runs.m(key, "chattering_r_after_first"),
                         runs.m(key, "chattering_l_after_first")),
                     max(runs.m(key, "rms_tau_r"), runs.m(key, "rms_tau_l")))
    chatters = any(rate > rate_tol for rate, *_ in rows.values()) and \
        rows["circle_2_1_30"][1] > share_tol
    d, u = rows["disturbed"], rows["circle_2_1_30"]
    return Claim(
        "no-chattering", "5.22",
        "the sliding surface is free from oscillation due to switching (no chattering)",
        "no chattering", f"inner s changes sign {d[0]:.0f}/s (disturbed) and {u[0]:.0f}/s "
        f"(undisturbed, (2,1,π/6)); torque power above 50 Hz {u[1]:.1%} undisturbed; torque "
        f"variation {u[2]:.0f} N m/s against an RMS torque of {u[3]:.1f} N m",
        "refuted" if chatters else "confirmed",
        f"chattering if s switches more than {rate_tol:g} times/s and more than "
        f"{share_tol:.0%} of the (detrended) torque power lies above 50 Hz in the undisturbed run",
        "sign(s) switches at a large fraction of the 1 kHz sample rate once on the surface; the "
        "surface stays near zero (small amplitude) but the torque chatters. Wheel damage is not "
        "measurable in simulation.",
        {"switching_rate_disturbed_per_s": d[0], "switching_rate_undisturbed_per_s": u[0],
         "spectral_share_undisturbed": u[1], "spectral_share_disturbed": d[1],
         "chattering_index_undisturbed_Nm_per_s": u[2]})


def _bound(x0: float, surface: Any) -> float:
    """Eq 2.40 from x0 when |x0| > ε (``ddmr.metrics.finite_time_bound``); when |x0| ≤ ε, eq 2.39
    with ε replaced by |x0| (there the β term is ≥ β|x|^δ): t < |x0|^{1−δ} / (β(1−δ))."""
    bound = finite_time_bound(x0, surface.alpha, surface.beta, surface.epsilon, surface.delta)
    if bound is None:
        bound = abs(x0) ** (1.0 - surface.delta) / (surface.beta * (1.0 - surface.delta))
    return bound


def _outer_finite_time(runs: Runs, key: str) -> dict[str, dict[str, float | None]]:
    """For the outer surfaces, what ``compute_metrics`` does for the inner ones: from the time
    t_reach at which |s| enters (and keeps) the sliding band, the bound from x(t_reach) beside
    the measured time to enter (and keep) the error band."""
    r = runs[key]
    band = runs.m(key, "thresholds")["s_band"]
    outer = r.scenario.controller.outer
    out = {}
    for name, x, s, tol, surface in (
            ("outer_rot", r.signal("theta_e"), r.signal("s_outer_rot"), HEAD_BAND_RAD,
             outer.rotational),
            ("outer_trans", r.signal("x_e") - r.signal("y_e"), r.signal("s_outer_trans"),
             POS_BAND_M, outer.translational)):
        t_reach = _enter_and_stay(r.t, np.abs(s) < band)
        if t_reach is None:
            out[name] = {"t_reach": None, "x0": None, "bound": None, "measured": None}
            continue
        k = int(np.searchsorted(r.t, t_reach - 1e-12))
        entry = _enter_and_stay(r.t[k:], np.abs(x[k:]) < tol)
        out[name] = {"t_reach": t_reach, "x0": float(x[k]), "bound": _bound(float(x[k]), surface),
                     "measured": None if entry is None else entry - t_reach}
    return out


def claim_finite_time(runs: Runs) -> Claim:
    rows: list[tuple[str, str, float | None, float | None]] = []
    for key in ("circle_2_1_30", "circle_origin", "circle_1_0_60", "circle_1_1"):
        inner = runs[key].scenario.controller.inner.surface
        surfaces = _outer_finite_time(runs, key)
        for wheel in ("inner_r", "inner_l"):
            ft = dict(runs.m(key, "finite_time")[wheel])
            if ft.get("bound") is None and ft.get("x0") is not None:
                ft["bound"] = _bound(ft["x0"], inner)
            surfaces[wheel] = ft
        rows += [(key, name, ft["measured"], ft["bound"]) for name, ft in surfaces.items()]
    ok = all(m is not None and b is not None and m <= b for _, _, m, b in rows)
    ratios = [m / b for _, _, m, b in rows if m is not None and b]
    worst = max(ratios) if ratios else None
    text = "; ".join(f"{n} {_fmt(m, 's', 3)} vs bound {_fmt(b, 's', 3)}"
                     for k, n, m, b in rows if k == "circle_2_1_30")
    return Claim(
        "finite-time-surfaces", "5.12, 5.14, 5.16",
        "the errors on each GFT sliding surface (θ_e, z, wheel angles) converge in finite time",
        "finite time, t_s < eq 2.40", f"(2,1,π/6): {text}; worst measured/bound over the four "
        f"starts {_fmt(worst, '', 3)}", _verdict(ok),
        "every surface of the four undisturbed runs: from the time |s| enters and keeps the "
        "0.1 sliding band, the time for the error to enter and keep its band (1 cm, 0.01 rad) ≤ "
        "the eq 2.40 bound from the error at that time (eq 2.39 with ε → |x₀| when |x₀| ≤ ε)",
        "Convergence to the band is measured; exact zero is below the resolution of a sampled "
        "controller (errors settle near 1e-5). In the disturbed run sliding is lost and the "
        "heading never re-enters the band.",
        {**{f"{k}:{n}:measured_s": m for k, n, m, _ in rows},
         **{f"{k}:{n}:bound_s": b for k, n, _, b in rows}, "worst_ratio": worst})


def claim_posture_finite_time(runs: Runs) -> Claim:
    growth_tol = 0.2  # a finite-time law's decay rate grows as the error shrinks; > 20 % = yes
    windows = ((1.5, 3.0), (3.0, 6.0))  # [s] after the surfaces have converged, above the floor
    rates = {}
    for key in ("circle_origin", "circle_2_1_30", "circle_omega2"):
        r = runs[key]
        pos, _ = tracking_errors(r)
        rates[key] = [float(-np.polyfit(r.t[w], np.log(pos[w]), 1)[0])
                      for w in (_window(r, a, b) for a, b in windows)]
    growth = max(b / a - 1.0 for a, b in rates.values())
    o, t, w2 = rates["circle_origin"], rates["circle_2_1_30"], rates["circle_omega2"]
    return Claim(
        "finite-time-posture", "5.9, 5.11, 5.14",
        "the robot reaches the desired trajectory in finite time", "finite time",
        f"position error decays exponentially: rate {o[0]:.3f} then {o[1]:.3f} 1/s from (0,0,0), "
        f"{t[0]:.3f} then {t[1]:.3f} from (2,1,π/6) (ω_d = 1); {w2[0]:.3f} then {w2[1]:.3f} at "
        "Ω = 2", "confirmed" if growth > growth_tol else "refuted",
        f"decay rate −d ln|p − p_d|/dt fitted over {windows[0][0]:g}-{windows[0][1]:g} s and "
        f"{windows[1][0]:g}-{windows[1][1]:g} s; finite time if the later rate exceeds the earlier "
        f"by more than {growth_tol:.0%}",
        "The surfaces reach zero in finite time, but z = x_e − y_e = 0 is one equation for two "
        "errors: on it ẏ_e = −ω_d x_e = −ω_d y_e, so the posture error decays as e^{−ω_d t}, "
        "asymptotically, at exactly the reference's turn rate.",
        {f"{k}:rate_{i}_per_s": v for k, rs in rates.items() for i, v in enumerate(rs)}
        | {"max_rate_growth": growth})


def _baseline_table(runs: Runs, metric: Callable[[dict[str, Any]], float | None]
                    ) -> dict[str, dict[str, float | None]]:
    """scenario key -> {"thesis": value, inner: value, ...} of ``metric`` (None: undefined or
    diverged)."""
    table: dict[str, dict[str, float | None]] = {}
    for key in BASELINE_SCENARIOS:
        row = {"thesis": metric(runs.metrics[key])}
        for inner in BASELINE_INNER:
            m = runs.metrics.get(baseline_key(key, inner))
            row[inner] = None if m is None or m.get("diverged") else metric(m)
        table[key] = row
    return table


def _superiority_claim(runs: Runs, cid: str, claim: str, thesis_value: str, label: str,
                       unit: str, metric: Callable[[dict[str, Any]], float | None],
                       resolution: float, why_word: str) -> Claim:
    """The thesis is "better" on ``metric`` (lower is better) if it is no worse than every
    baseline inner law on every scenario, within ``resolution``."""
    if baseline_key(BASELINE_SCENARIOS[0], next(iter(BASELINE_INNER))) not in runs.metrics:
        return Claim(cid, "—", claim, thesis_value, "baselines not run", "not measurable",
                     "needs the baseline runs", "run the full reproduction")
    table = _baseline_table(runs, metric)
    wins = losses = 0
    beaten_by: dict[str, int] = {}
    for row in table.values():
        ours = row["thesis"]
        for inner in BASELINE_INNER:
            other = row[inner]
            if other is None:
                wins += 1
            elif ours is None or ours > other + resolution:
                losses += 1
                beaten_by[inner] = beaten_by.get(inner, 0) + 1
            else:
                wins += 1
    total = wins + losses

    def cell(v: float | None) -> str:
        return "—" if v is None else _fmt(v, unit, 3)

    def best_baseline(row: dict[str, float | None]) -> float | None:
        return min((v for n, v in row.items() if n != "thesis" and v is not None), default=None)

    summary = "; ".join(f"{RUNS[k][0]}: thesis {cell(row['thesis'])}, best baseline "
                        f"{cell(best_baseline(row))}" for k, row in table.items())
    worst = ", ".join(f"{BASELINE_INNER[n]} ({c}/{len(table)})" for n, c in
                      sorted(beaten_by.items(), key=lambda kv: -kv[1])) or "none"
    measured = {f"{k}|{n}": (math.nan if v is None else float(v))
                for k, row in table.items() for n, v in row.items()}
    return Claim(
        cid, "ch. 1, 6", claim, thesis_value,
        f"{label}: thesis no worse in {wins} of {total} scenario × baseline pairs; {summary}",
        _verdict(losses == 0),
        f"lower {label} is better; confirmed only if the thesis inner law is within "
        f"{_fmt(resolution, unit, 2)} of or better than every baseline ({', '.join(BASELINE_INNER)}) "
        f"on every scenario ({', '.join(RUNS[k][0] for k in BASELINE_SCENARIOS)}), all under the "
        "thesis outer law",
        f"beaten by: {worst}. {why_word}", measured)


def _worse_wheel(m: dict[str, Any], name: str, suffix: str = "") -> float | None:
    """The larger of metric ``name`` over the two wheels (None if either is undefined)."""
    right, left = m.get(f"{name}_r{suffix}"), m.get(f"{name}_l{suffix}")
    return None if right is None or left is None else max(right, left)


def claim_superior_convergence(runs: Runs) -> Claim:
    return _superiority_claim(
        runs, "superior-convergence", "faster convergence than earlier sliding-mode designs",
        "faster", "time to enter and stay within 1 cm", "s",
        lambda m: m.get("time_position_within"), 1e-3,
        "Same outer law, plant, scenarios and seeds: the differences come from the inner loop "
        "alone.")


def claim_superior_precision(runs: Runs) -> Claim:
    return _superiority_claim(
        runs, "superior-precision", "higher precision than earlier sliding-mode designs",
        "more precise", "final position error", "m",
        lambda m: m.get("final_position_error"), 1e-6,
        "Same outer law, plant, scenarios and seeds: the differences come from the inner loop "
        "alone; undisturbed, every law ends within micrometres, so the disturbed run decides.")


def claim_less_chattering(runs: Runs) -> Claim:
    return _superiority_claim(
        runs, "less-chattering", "less chattering than earlier sliding-mode designs",
        "less chattering", "torque total variation per second after the first period (worse wheel)",
        "N m/s", lambda m: _worse_wheel(m, "chattering", "_after_first"), 1e-3,
        "The quick reaching law keeps a switching term (ρ_max + σ) sign s, which at a 1 kHz "
        "sample rate makes the torque switch every few samples; boundary-layer laws do not.")


CLAIMS: tuple[Callable[[Runs], Claim], ...] = (
    claim_straight, claim_distance, claim_speed, claim_backward, claim_turning,
    claim_tracking, claim_velocity_2, claim_two_metres, claim_finite_time,
    claim_posture_finite_time,
    claim_torque_5_13, claim_torque_5_20, claim_saturation,
    claim_disturbance_recovery, claim_velocity_recovery, claim_wheel_rejection, claim_matched,
    claim_chattering, claim_superior_convergence, claim_superior_precision,
    claim_less_chattering,
)


def evaluate_claims(runs: Runs) -> list[Claim]:
    """Every claim of ``CLAIMS`` evaluated on ``runs``."""
    return [fn(runs) for fn in CLAIMS]


# ---------------------------------------------------------------------------------------------
# figures

@dataclass(frozen=True)
class FigureSpec:
    file: str
    number: str
    caption: str
    thesis_says: str
    ours: str
    render: Callable[[Runs], Figure]


def _titled(fig: Figure, title: str) -> Figure:
    fig.suptitle(title, fontsize=10)
    return fig


def _velocity_pair(a: SimResult, b: SimResult, labels: tuple[str, str]) -> Figure:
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
               lambda R: _velocity_pair(R["circle_2_1_30"], R["circle_omega2"],
                                        ("Ω = 1 (Table 5.2 as written)", "Ω = 2"))),
    FigureSpec("fig5_11.png", "Fig 5.11", "Circular trajectory starting from point (0, 0)",
               "The robot achieves the desired trajectory just after moving nearly 2 m.",
               "Runs thesis-circle (start (0, 0, 0), the caption) and "
               "thesis-circle-from-2-1-30deg (the text's start), with the reference circle.",
               lambda R: plots.plot_paths_overlay(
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
               "Run thesis-disturbed: v, ω against the commanded v_c, ω_c.",
               lambda R: plots.plot_velocities(R["disturbed"])),
    FigureSpec("fig5_19.png", "Fig 5.19", "Rotational position of each wheels under disturbances",
               "The inner controller rejects both disturbances after 3 s and 5 s.",
               "Run thesis-disturbed: wheel angles φ against φ_d.",
               lambda R: plots.plot_wheel_rotations(R["disturbed"])),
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


def _late_wheel_error(result: SimResult, t0: float = 5.0) -> float:
    w = result.t >= t0
    return float(max(np.abs(result.signal("e_r")[w]).max(), np.abs(result.signal("e_l")[w]).max()))


def _comparison_text(runs: Runs, keys: tuple[str, ...], labels: tuple[str, ...]) -> str:
    parts = []
    for key, label in zip(keys, labels):
        parts.append(
            f"{label}: band entered at {_fmt(runs.m(key, 'time_position_within'), 's', 4)}, "
            f"final error {_fmt(runs.m(key, 'final_position_error'), 'm', 2)}, first-period "
            f"torque {_first_period_torque(runs[key]):.0f} N m, peak after it "
            f"{_peak_after_first(runs, key):.0f} N m, energy {runs.m(key, 'energy'):.0f} J, "
            f"max |e| after 5 s {_late_wheel_error(runs[key]):.1e} rad, s switching "
            f"{max(runs.m(key, 'switching_rate_r'), runs.m(key, 'switching_rate_l')):.0f}/s")
    return ". ".join(parts) + "."


def _start_overlay(results: list[SimResult], labels: list[str], *, t_max: float = 0.3,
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


# file, title, thesis context, runs, labels, figure function (results, labels) -> Figure
COMPARISONS: tuple[tuple[str, str, str, tuple[str, ...], tuple[str, ...], Callable], ...] = (
    ("cmp_literal.png", "Eq 4.29 as printed ('thesis-literal') vs corrected",
     "The thesis prints G(e) where G′(e)ė belongs. The outer loop dominates the posture error, "
     "so the two track alike; they differ in the wheel-angle error and the start-up torque.",
     ("circle_origin", "literal_origin", "circle_2_1_30", "literal_2_1_30"),
     ("corrected, (0,0,0)", "thesis-literal, (0,0,0)", "corrected, (2,1,π/6)",
      "thesis-literal, (2,1,π/6)"), _start_overlay),
    ("cmp_saturation.png", "Actuator limit 150 N m vs none",
     "What the thesis's '≈ 150 N m' would take: the same runs with |τ| ≤ 150 N m (dotted).",
     ("circle_origin", "saturated_origin", "disturbed", "saturated_disturbed"),
     ("unlimited, (0,0,0)", "|τ| ≤ 150 N m, (0,0,0)", "unlimited, disturbed",
      "|τ| ≤ 150 N m, disturbed"),
     lambda results, labels: _start_overlay(results, labels, limit=SATURATION_NM)),
    ("cmp_disturbances.png", "Undisturbed vs matched only vs both disturbances: tracking errors",
     "Isolates the matched uncertainty sin(20 t) from the external Gaussian torque.",
     ("undisturbed", "matched_only", "disturbed"),
     ("no disturbance", "matched sin(20 t) only", "matched + Gaussian torque"),
     plots.plot_errors_overlay),
)


def _png(fig: Figure, dpi: int) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    fig.clf()
    return buf.getvalue()


def render_figures(runs: Runs, *, dpi: int = DPI) -> tuple[list[FigureEntry], list[FigureEntry]]:
    """(thesis figures, comparison figures) as PNG bytes with their captions."""
    figures = []
    for spec in FIGURES:
        fig = _titled(spec.render(runs), f"{spec.number} (reproduced): {spec.caption}")
        figures.append(FigureEntry(spec.file, spec.number, spec.caption, spec.thesis_says,
                                   spec.ours, _png(fig, dpi)))
    comparisons = []
    for file, title, says, keys, labels, plot in COMPARISONS:
        fig = _titled(plot([runs[k] for k in keys], list(labels)), title)
        comparisons.append(FigureEntry(file, "Comparison", title, says,
                                       _comparison_text(runs, keys, labels), _png(fig, dpi)))
    return figures, comparisons


# ---------------------------------------------------------------------------------------------
# the whole reproduction

@dataclass
class Reproduction:
    """What ``reproduce_thesis`` produced."""

    out_dir: Path
    runs: Runs
    claims: list[Claim]
    figures: list[FigureEntry]
    comparisons: list[FigureEntry]
    provenance: Provenance
    files: list[Path] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        return {v: sum(c.verdict == v for c in self.claims)
                for v in ("confirmed", "refuted", "not measurable")}


def _write_bytes(path: Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def reproduce_thesis(out_dir: str | Path, *, dpi: int = DPI,
                     command: str = "ddmr.reproduce.reproduce_thesis") -> Reproduction:
    """Run chapter 5, write its figures, ``claims.json`` and ``report.html`` into ``out_dir``
    (created if missing; each file replaced atomically)."""
    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = run_experiments()
    claims = evaluate_claims(runs)
    figures, comparisons = render_figures(runs, dpi=dpi)
    prov = Provenance(
        version=ddmr.__version__, commit=git_commit() or "unknown",
        date=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S"), command=command,
        runtime_s=time.perf_counter() - start, python=sys.version.split()[0],
        platform=platform.platform())
    files = []
    for entry in figures + comparisons:
        _write_bytes(out / entry.file, entry.png)
        files.append(out / entry.file)
    claims_json = json.dumps(jsonable(claims_to_json(claims, prov)), indent=2, allow_nan=False,
                             ensure_ascii=False)
    _write_bytes(out / "claims.json", claims_json.encode("utf-8"))
    html = render_report(figures, claims, comparisons=comparisons, notes=list(NOTES),
                         provenance=prov)
    _write_bytes(out / "report.html", html.encode("utf-8"))
    files += [out / "claims.json", out / "report.html"]
    return Reproduction(out, runs, claims, figures, comparisons, prov, files)
