"""Claims about finite-time convergence: of the errors on each GFT sliding surface (against the
eq 2.40 bound) and of the posture error itself (Figs 5.9, 5.11, 5.12, 5.14, 5.16)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ddmr.analysis.fmt import number
from ddmr.analysis.metrics import finite_time_bound, tracking_errors
from ddmr.analysis.report import Claim
from ddmr.sim import SimResult
from ddmr.studies.reproduce.experiments import HEAD_BAND_RAD, POS_BAND_M, Runs
from ddmr.studies.reproduce.measures import enter_and_stay, verdict, window

__all__ = ["claim_finite_time", "claim_posture_finite_time"]

UNDISTURBED_STARTS = ("circle_2_1_30", "circle_origin", "circle_1_0_60", "circle_1_1")


def _bound(x0: float, surface: Any) -> float:
    """Eq 2.40 from x0 when |x0| > ε (``ddmr.analysis.metrics.finite_time_bound``); when
    |x0| ≤ ε, eq 2.39 with ε replaced by |x0| (there the β term is ≥ β|x|^δ):
    t < |x0|^{1−δ} / (β(1−δ))."""
    bound = finite_time_bound(x0, surface.alpha, surface.beta, surface.epsilon, surface.delta)
    if bound is None:
        bound = abs(x0) ** (1.0 - surface.delta) / (surface.beta * (1.0 - surface.delta))
    return bound


# name, sliding variable, the outer law's surface gains, error band, the error on the surface
_OUTER_SURFACES: tuple[tuple[str, str, str, float, Callable[[SimResult], np.ndarray]], ...] = (
    ("outer_rot", "s_outer_rot", "rotational", HEAD_BAND_RAD, lambda r: r.signal("theta_e")),
    ("outer_trans", "s_outer_trans", "translational", POS_BAND_M,
     lambda r: r.signal("x_e") - r.signal("y_e")),
)


def _outer_finite_time(runs: Runs, key: str) -> dict[str, dict[str, float | None]]:
    """For the outer surfaces, what ``compute_metrics`` does for the inner ones: from the time
    t_reach at which |s| enters (and keeps) the sliding band, the bound from x(t_reach) beside
    the measured time to enter (and keep) the error band. Surfaces whose sliding variable the
    run's outer law does not report are left out."""
    r = runs[key]
    band = runs.m(key, "thresholds")["s_band"]
    outer = r.scenario.controller.outer
    out = {}
    for name, channel, attr, tol, error in _OUTER_SURFACES:
        if not r.has(channel):
            continue
        x, surface = error(r), getattr(outer, attr)
        t_reach = enter_and_stay(r.t, np.abs(r.signal(channel)) < band)
        if t_reach is None:
            out[name] = {"t_reach": None, "x0": None, "bound": None, "measured": None}
            continue
        k = int(np.searchsorted(r.t, t_reach - 1e-12))
        entry = enter_and_stay(r.t[k:], np.abs(x[k:]) < tol)
        out[name] = {"t_reach": t_reach, "x0": float(x[k]), "bound": _bound(float(x[k]), surface),
                     "measured": None if entry is None else entry - t_reach}
    return out


def _surface_rows(runs: Runs) -> list[tuple[str, str, float | None, float | None]]:
    """(run, surface, measured time [s], bound [s]) of every surface of the undisturbed starts."""
    rows: list[tuple[str, str, float | None, float | None]] = []
    for key in UNDISTURBED_STARTS:
        inner = runs[key].scenario.controller.inner.surface
        surfaces = _outer_finite_time(runs, key)
        for wheel in ("inner_r", "inner_l"):
            ft = dict(runs.m(key, "finite_time")[wheel])
            if ft.get("bound") is None and ft.get("x0") is not None:
                ft["bound"] = _bound(ft["x0"], inner)
            surfaces[wheel] = ft
        rows += [(key, name, ft["measured"], ft["bound"]) for name, ft in surfaces.items()]
    return rows


def claim_finite_time(runs: Runs) -> Claim:
    rows = _surface_rows(runs)
    ok = all(m is not None and b is not None and m <= b for _, _, m, b in rows)
    ratios = [m / b for _, _, m, b in rows if m is not None and b]
    worst = max(ratios) if ratios else None
    text = "; ".join(f"{n} {number(m, 3, unit='s', missing='none')} vs bound "
                     f"{number(b, 3, unit='s', missing='none')}"
                     for k, n, m, b in rows if k == "circle_2_1_30")
    return Claim(
        "finite-time-surfaces", "5.12, 5.14, 5.16",
        "the errors on each GFT sliding surface (θ_e, z, wheel angles) converge in finite time",
        "finite time, t_s < eq 2.40", f"(2,1,π/6): {text}; worst measured/bound over the four "
        f"starts {number(worst, 3, missing='none')}", verdict(ok),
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
                      for w in (window(r, a, b) for a, b in windows)]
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
