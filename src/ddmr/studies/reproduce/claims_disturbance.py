"""Claims about the disturbed run (Figs 5.17-5.22): recovery of the posture, the velocities and
the wheel angles, insensitivity to the matched uncertainty, and chattering."""

from __future__ import annotations

import numpy as np

from ddmr.analysis.metrics import tracking_errors
from ddmr.analysis.report import Claim
from ddmr.studies.reproduce.experiments import Runs
from ddmr.studies.reproduce.measures import (GUARD, HEAD_BAND, POS_BAND, band_text, choices,
                                             enter_and_stay, verdict, window, within_bands)

__all__ = ["claim_disturbance_recovery", "claim_velocity_recovery", "claim_wheel_rejection",
           "claim_matched", "claim_chattering"]


def claim_disturbance_recovery(runs: Runs) -> Claim:
    r = runs["disturbed"]
    ext = r.scenario.disturbance.external
    inside = within_bands(runs, r)
    pos, head = tracking_errors(r)
    windows = ((ext.t_on_right, ext.t_on_left), (ext.t_on_left, r.t[-1]))
    entries, peaks = [], []
    for t0, t1 in windows:
        w = window(r, t0, t1)
        entries.append(enter_and_stay(r.t[w], inside[w]))
        peaks.append((float(pos[w].max()), float(head[w].max())))
    ok = all(e is not None for e in entries)
    return Claim(
        "disturbance-recovery", "5.17",
        "after the Gaussian torque starts (3 s right, 5 s left) the errors return to zero",
        "→ 0 after each onset", f"peak errors {peaks[0][0] * 100:.2f} cm / {peaks[0][1]:.3f} rad "
        f"in 3-5 s, {peaks[1][0] * 100:.2f} cm / {peaks[1][1]:.3f} rad in 5-10 s; final "
        f"{pos[-1] * 100:.2f} cm / {head[-1]:.3f} rad", verdict(ok),
        f"after each onset the errors re-enter the {band_text(runs)} band and keep it until the "
        "next onset or the end",
        "The external torque (σ = 3.16 N m ≈ 73 rad/s² at the wheel) exceeds ρ_max + σ = 10.5 "
        "rad/s², so sliding is lost while it acts; the error stays bounded at the centimetre / "
        "few-centiradian level but does not return to zero.",
        {"entry_after_right_onset_s": entries[0], "entry_after_left_onset_s": entries[1],
         "peak_pos_3_5_m": peaks[0][0], "peak_head_3_5_rad": peaks[0][1],
         "peak_pos_5_10_m": peaks[1][0], "peak_head_5_10_rad": peaks[1][1]},
        choices(runs, POS_BAND, HEAD_BAND, GUARD, disturbance_seed="0"))


def _rms_velocity_error(runs: Runs, key: str, t0: float) -> tuple[float, float]:
    """RMS of (v_c − v [m/s], ω_c − ω [rad/s]) from ``t0`` on in run ``key``."""
    r = runs[key]
    w = r.t >= t0
    return (float(np.sqrt(np.mean((r.signal("v_c") - r.v)[w] ** 2))),
            float(np.sqrt(np.mean((r.signal("omega_c") - r.omega)[w] ** 2))))


def claim_velocity_recovery(runs: Runs) -> Claim:
    tol = 0.01  # [m/s], [rad/s] RMS of the command-minus-actual velocity
    t0 = runs["disturbed"].scenario.disturbance.external.t_on_left + 0.5
    dv, dw = _rms_velocity_error(runs, "disturbed", t0)
    uv, uw = _rms_velocity_error(runs, "undisturbed", t0)
    return Claim(
        "velocity-recovery", "5.18",
        "the velocity error caused by the external disturbance abruptly returns to zero",
        "→ 0", f"RMS (v_c − v, ω_c − ω) after {t0:g} s: {dv:.3f} m/s, {dw:.3f} rad/s "
        f"(undisturbed {uv:.1e}, {uw:.1e})", verdict(dv <= tol and dw <= tol),
        f"RMS velocity error after {t0:g} s ≤ {tol} m/s and ≤ {tol} rad/s",
        "The velocity error follows the held Gaussian torque for as long as it acts.",
        {"rms_v_err_mps": dv, "rms_w_err_radps": dw, "rms_v_err_undisturbed_mps": uv,
         "rms_w_err_undisturbed_radps": uw},
        choices(runs, GUARD, tolerance=f"{tol} m/s, {tol} rad/s RMS", window=f"from {t0:g} s"))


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
        f"(undisturbed {peak_u:.1e} rad)", verdict(peak <= tol),
        f"max wheel-angle error after the left onset + 0.5 s ≤ {tol} rad",
        "Rejected only in part: the error stays bounded but well outside the undisturbed level.",
        {"peak_wheel_error_rad": peak, "peak_wheel_error_undisturbed_rad": peak_u},
        choices(runs, GUARD, tolerance=f"{tol} rad", window="from the left onset + 0.5 s"))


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
        f"heading {dth:.1e} rad", verdict(peak <= tol),
        f"max |p_matched − p_undisturbed| ≤ {tol * 1e3:g} mm over the whole run",
        "|ρ| = 1 rad/s² < ρ_max + σ: the reaching law dominates it, as designed.",
        {"max_path_difference_m": peak, "max_heading_difference_rad": dth},
        choices(runs, GUARD, tolerance=f"{tol * 1e3:g} mm"))


def _chattering_row(runs: Runs, key: str) -> tuple[float, float, float, float]:
    """Worse wheel's (switching rate [1/s], spectral share, chattering index [N m/s], RMS torque
    [N m]) of run ``key``."""
    m = runs.metrics[key]
    return (max(m["switching_rate_r"], m["switching_rate_l"]),
            max(m["spectral_share_r"], m["spectral_share_l"]),
            max(m["chattering_r_after_first"], m["chattering_l_after_first"]),
            max(m["rms_tau_r"], m["rms_tau_l"]))


def claim_chattering(runs: Runs) -> Claim:
    rate_tol, share_tol = 10.0, 0.5  # [1/s], [1]
    rows = {key: _chattering_row(runs, key) for key in ("disturbed", "circle_2_1_30")}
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
         "chattering_index_undisturbed_Nm_per_s": u[2]},
        choices(runs, GUARD, tolerance=f"{rate_tol:g} switches/s and {share_tol:.0%} of the "
                "power above 50 Hz"))
