"""Claims about the undisturbed circular tracking (Figs 5.9-5.16): errors, the distance to reach
the trajectory, the velocities, and the start-up torque (also of the disturbed run, Fig 5.20)."""

from __future__ import annotations

import numpy as np

from ddmr.analysis.fmt import number
from ddmr.analysis.report import Claim
from ddmr.studies.reproduce.experiments import SATURATION_NM, Runs
from ddmr.studies.reproduce.measures import (GUARD, HEAD_BAND, POS_BAND, choices,
                                             distance_travelled, enter_and_stay,
                                             first_period_torque, peak_after_first, verdict)

__all__ = ["claim_tracking", "claim_two_metres", "claim_torque_5_13", "claim_torque_5_20",
           "claim_saturation", "claim_velocity_2"]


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
        verdict(ok), f"final position error ≤ {tol_p:g} m and heading ≤ {tol_h:g} rad, every "
        f"start entering the {runs.pos_band * 100:g} cm band for good",
        "Errors settle at the 10 µm level; exact zero is not reached by a sampled controller.",
        {"worst_final_position_error_m": pos, "worst_final_heading_error_rad": head,
         **{f"time_within_{k}_s": v for k, v in times.items()}},
        choices(runs, GUARD, POS_BAND, tolerance=f"{tol_p:g} m, {tol_h:g} rad"))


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
    t_c = enter_and_stay(r.t, off_circle <= runs.pos_band)
    path_c = None if t_c is None else float(s[np.searchsorted(r.t, t_c - 1e-12)])
    return t_in, path_in, path_c


def claim_two_metres(runs: Runs) -> Claim:
    tol = 0.5  # [m] "nearly 2 m"
    t0, p0, c0 = _reach_path(runs, "circle_origin")
    t1, p1, c1 = _reach_path(runs, "circle_2_1_30")
    ok = p0 is not None and abs(p0 - 2.0) <= tol
    p0_s, p1_s, c0_s, c1_s = (number(x, 3, unit="m", missing="none") for x in (p0, p1, c0, c1))
    t0_s = number(t0, 3, unit="s", missing="none")
    return Claim(
        "reach-after-2m", "5.11",
        "the robot reaches the desired trajectory after moving nearly 2 m", "≈ 2 m",
        f"from (0,0,0): {p0_s} travelled (band entered at {t0_s}); from (2,1,π/6): {p1_s}",
        verdict(ok),
        f"path length before entering (and keeping) the {runs.pos_band * 100:g} cm position band "
        f"within ±{tol} m of 2 m, for the caption's start (0, 0, 0)",
        f"Being within {runs.pos_band * 100:g} cm of the circle, wherever the reference is, takes {c0_s} from (0,0,0) "
        f"and {c1_s} from (2,1,π/6): also not 2 m. The straight-line distance from (0,0) to the "
        "circle is only 0.41 m.",
        {"path_to_band_origin_m": p0, "time_to_band_origin_s": t0, "path_to_band_2_1_30_m": p1,
         "path_to_circle_origin_m": c0, "path_to_circle_2_1_30_m": c1},
        choices(runs, POS_BAND, GUARD, tolerance=f"±{tol} m of 2 m"))


def _torque_claim(runs: Runs, key: str, cid: str, figure: str, start: str) -> Claim:
    """The "≈ 150 N m initial torque" claim on run ``key``."""
    tol = 0.25  # relative: "approximately 150 N m"
    first = first_period_torque(runs[key])
    after = peak_after_first(runs, key)
    t = runs[key].t
    late = float(np.max(np.abs(runs[key].tau[t >= 0.1])))
    ok_first = abs(first - 150.0) <= tol * 150.0
    ok_after = abs(after - 150.0) <= tol * 150.0
    return Claim(
        cid, figure, "an initial torque of approximately 150 N m on each wheel", "≈ 150 N m",
        f"first control period {first:.0f} N m; peak after it {after:.0f} N m; "
        f"peak from 0.1 s on {late:.1f} N m ({start})",
        verdict(ok_first or ok_after),
        f"first-period |τ| or the peak after the first period within ±{tol:.0%} of 150 N m",
        "At t = 0 the wheel-speed command jumps from rest to hundreds of rad/s and the computed "
        "torque answers in one 1 ms period. A 150 N m actuator limit changes little: see the "
        "saturation claim and comparison.",
        {"first_period_torque_Nm": first, "peak_after_first_Nm": after,
         "peak_from_0.1s_Nm": late},
        choices(runs, GUARD, tolerance=f"±{tol:.0%} of 150 N m"))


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
    ok = (t_sat is not None and t_free is not None and t_sat <= t_free + tol
          and err <= runs.pos_band)
    sat_s, free_s = (number(x, 4, unit="s", missing="none") for x in (t_sat, t_free))
    return Claim(
        "saturation-150", "5.13, 5.20",
        "150 N m of torque suffices to track (what the '≈ 150 N m' would take)",
        "≤ 150 N m", f"with |τ| ≤ 150 N m: band entered at {sat_s} (unlimited {free_s}), "
        f"{at_limit:.3f} s spent at the limit, final error {err:.1e} m", verdict(ok),
        f"a 150 N m limit delays entry into the {runs.pos_band * 100:g} cm band by ≤ {tol} s and "
        "keeps the final error within it (start (0, 0, 0))",
        "The large first-period torque is a transient of the unlimited computed-torque law; a "
        "150 N m actuator still tracks.",
        {"time_within_saturated_s": t_sat, "time_within_unlimited_s": t_free,
         "time_at_limit_s": at_limit, "final_position_error_saturated_m": err},
        choices(runs, GUARD, POS_BAND, HEAD_BAND, tolerance=f"{tol} s of delay"))


def _late_mean_velocity(runs: Runs, key: str) -> tuple[float, float]:
    """Mean (v [m/s], ω [rad/s]) over the last 2 s of run ``key``."""
    r = runs[key]
    sel = r.t >= r.t[-1] - 2.0
    return float(np.mean(r.v[sel])), float(np.mean(r.omega[sel]))


def claim_velocity_2(runs: Runs) -> Claim:
    tol = 0.02  # relative
    v1, w1 = _late_mean_velocity(runs, "circle_2_1_30")
    v2, w2 = _late_mean_velocity(runs, "circle_omega2")
    ok1 = abs(v1 - 2) <= 2 * tol and abs(w1 - 2) <= 2 * tol
    ok2 = abs(v2 - 2) <= 2 * tol and abs(w2 - 2) <= 2 * tol
    return Claim(
        "velocity-2", "5.10", "v and ω approach the desired 2 m/s and 2 rad/s",
        "2 m/s, 2 rad/s", f"Ω = 1 (Table 5.2's cos t): v → {v1:.3f} m/s, ω → {w1:.3f} rad/s; "
        f"Ω = 2: v → {v2:.3f}, ω → {w2:.3f}", verdict(ok1),
        f"mean over the last 2 s within {tol:.0%} of 2, for the trajectory as written (Ω = 1)",
        "Table 5.2 is inconsistent: x_d = 1 + cos t gives v_d = ω_d = 1. Only Ω = 2 gives 2 m/s "
        f"and 2 rad/s, and there the claim {'holds' if ok2 else 'fails too'}.",
        {"v_omega1_mps": v1, "w_omega1_radps": w1, "v_omega2_mps": v2, "w_omega2_radps": w2,
         "omega2_within_tolerance": float(ok2)},
        choices(runs, GUARD, tolerance=f"±{tol:.0%} of 2, last 2 s"))
