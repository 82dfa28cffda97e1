"""Claims about the open-loop torque tests (Figs 5.2-5.7), each with its tolerance beside it."""

from __future__ import annotations

import math

import numpy as np

from ddmr.analysis.report import Claim
from ddmr.studies.reproduce.experiments import THESIS_DISTANCE_M, Runs
from ddmr.studies.reproduce.measures import choices, verdict

__all__ = ["claim_distance", "claim_speed", "claim_straight", "claim_backward", "claim_turning"]


def claim_distance(runs: Runs) -> Claim:
    tol = 0.03  # relative; ≈ 2 m, a fifth of a 10 m grid spacing on an ~80 m plot axis
    r = runs["forward"]
    dist = float(math.hypot(r.signal("x")[-1], r.signal("y")[-1]))
    rel = abs(dist - THESIS_DISTANCE_M) / THESIS_DISTANCE_M
    return Claim(
        "open-loop-distance", "5.4",
        "0.78 N m on both wheels: the robot travels about 72 m in 10 s",
        "≈ 72 m", f"{dist:.3f} m (analytic 70.909 m)", verdict(rel <= tol),
        f"|measured − 72| / 72 ≤ {tol:.0%} (reading precision of a plot)",
        f"Off by {rel:.1%}; 72 m is a reading of the thesis plot, the exact value is "
        "½·v̇·t² with v̇ = 2τ/(r(m + 2I_w/r²)) = 1.418 m/s².",
        {"distance_m": dist, "relative_error": rel},
        choices(runs, tolerance=f"±{tol:.0%} of 72 m"))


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
        verdict(min(rel_end, rel_mean) <= tol),
        f"speed at 10 s or mean speed within {tol:.0%} of 7.5 m/s",
        "Under constant torque the speed grows linearly (1.418 m/s²) to 14.18 m/s at 10 s; even "
        "the mean speed (distance / 10 s) is 7.09 m/s, and the thesis's own 72 m in 10 s is "
        "7.2 m/s, neither 7.5.",
        {"speed_end_mps": v_end, "mean_speed_mps": v_mean},
        choices(runs, tolerance=f"±{tol:.0%} of 7.5 m/s"))


def claim_straight(runs: Runs) -> Claim:
    tol = 1e-9
    r = runs["forward"]
    dev = float(max(np.max(np.abs(r.omega)), np.max(np.abs(r.signal("y"))),
                    np.max(np.abs(r.signal("theta")))))
    return Claim(
        "open-loop-straight", "5.2, 5.3",
        "equal torques: angular velocity, y and θ stay zero; the robot accelerates along x only",
        "ω = 0, y = 0, θ = 0", f"max(|ω|, |y|, |θ|) = {dev:.2e}", verdict(dev <= tol),
        f"all ≤ {tol:g}", "The two wheels get equal torques and the robot is symmetric.",
        {"max_deviation": dev}, choices(runs, tolerance=f"{tol:g}"))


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
        verdict(ok), f"mirror image of the forward run (≤ 1e-9 m) and within {tol:.0%} of 72 m",
        "The model is odd in the torque from rest.", {"distance_m": dist, "mirror_error_m": mirror},
        choices(runs, tolerance=f"±{tol:.0%} of 72 m, mirror 1e-9 m"))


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
        verdict(ok), "θ(10 s) > 0 for the right wheel, < 0 for the left, mirrored paths (1e-9 m)",
        "Driving one wheel yaws the robot towards the other wheel.",
        {"theta_end_right_only_rad": th_ccw, "theta_end_left_only_rad": th_cw},
        choices(runs, tolerance="mirror 1e-9 m"))
