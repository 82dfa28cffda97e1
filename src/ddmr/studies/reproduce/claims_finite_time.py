"""Claims about finite-time convergence: of the errors on each GFT sliding surface (against the
eq 2.40 bound, and by the shape of each error's tail) and of the posture error itself (Figs 5.9,
5.11, 5.12, 5.14, 5.16). The shape is decided by ``ddmr.studies.reproduce.convergence``: a
finite-time model and an exponential fitted to the tail, the better by a stated margin wins."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ddmr.analysis.fmt import number
from ddmr.analysis.metrics import finite_time_bound, tracking_errors
from ddmr.analysis.report import Claim
from ddmr.sim import SimResult
from ddmr.studies.reproduce.convergence import MAX_RMS, RATIO, Decay, classify_decay, tail
from ddmr.studies.reproduce.experiments import Runs
from ddmr.studies.reproduce.measures import (GUARD, HEAD_BAND, POS_BAND, S_BAND, choices,
                                             enter_and_stay, verdict, window)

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
_OUTER_SURFACES: tuple[tuple[str, str, str, Callable[[Runs], float],
                             Callable[[SimResult], np.ndarray]], ...] = (
    ("outer_rot", "s_outer_rot", "rotational", lambda R: R.head_band,
     lambda r: r.signal("theta_e")),
    ("outer_trans", "s_outer_trans", "translational", lambda R: R.pos_band,
     lambda r: r.signal("x_e") - r.signal("y_e")),
)
_INNER_ERRORS = {"inner_r": "e_r", "inner_l": "e_l"}
FLOOR_FACTOR = 10.0  # the tail ends where |e| first falls to 10 × its median over the last 1 s


def tail_decay(r: SimResult, e: np.ndarray, t_start: float | None) -> Decay | None:
    """``classify_decay`` of error ``e`` of run ``r`` from ``t_start`` [s] (None: not reached)
    down to ``FLOOR_FACTOR`` times its late level, where the sampled residual takes over."""
    if t_start is None:
        return None
    late = np.abs(e[r.t >= r.t[-1] - 1.0])
    mask = tail(r.t, e, t_start, FLOOR_FACTOR * float(np.median(late)))
    mask &= np.abs(e) > 0.0
    return classify_decay(r.t[mask], e[mask])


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
        entry = enter_and_stay(r.t[k:], np.abs(x[k:]) < tol(runs))
        out[name] = {"t_reach": t_reach, "x0": float(x[k]), "bound": _bound(float(x[k]), surface),
                     "measured": None if entry is None else entry - t_reach,
                     "decay": tail_decay(r, x, t_reach)}
    return out


Row = tuple[str, str, float | None, float | None, Decay | None]


def _surface_rows(runs: Runs) -> list[Row]:
    """(run, surface, measured time [s], bound [s], tail decay) of every surface of the
    undisturbed starts."""
    rows: list[Row] = []
    for key in UNDISTURBED_STARTS:
        r = runs[key]
        inner = r.scenario.controller.inner.surface
        surfaces = _outer_finite_time(runs, key)
        for wheel, channel in _INNER_ERRORS.items():
            ft = dict(runs.m(key, "finite_time")[wheel])
            if ft.get("bound") is None and ft.get("x0") is not None:
                ft["bound"] = _bound(ft["x0"], inner)
            ft["decay"] = tail_decay(r, r.signal(channel), ft.get("t_reach"))
            surfaces[wheel] = ft
        rows += [(key, name, ft["measured"], ft["bound"], ft["decay"])
                 for name, ft in surfaces.items()]
    return rows


def _models(rows: list[Row]) -> dict[str, int]:
    """How many tails each model wins ("not reached" for a surface never reached)."""
    out: dict[str, int] = {}
    for *_, decay in rows:
        name = "not reached" if decay is None else decay.model
        out[name] = out.get(name, 0) + 1
    return out


def _decay_measured(prefix: str, decay: Decay | None) -> dict[str, float | None]:
    keys = ("rms_finite", "rms_exponential", "power", "rate")
    if decay is None:
        return {f"{prefix}:{k}": None for k in keys}
    return {f"{prefix}:{k}": getattr(decay, k) for k in keys} | {
        f"{prefix}:finite_time": float(decay.model == "finite-time")}


def claim_finite_time(runs: Runs) -> Claim:
    rows = _surface_rows(runs)
    in_time = all(m is not None and b is not None and m <= b for _, _, m, b, _ in rows)
    shapes = _models(rows)
    decided = shapes.get("finite-time", 0) + shapes.get("exponential", 0)
    finite = shapes.get("exponential", 0) == 0 and 2 * decided >= len(rows)
    ratios = [m / b for _, _, m, b, _ in rows if m is not None and b]
    worst = max(ratios) if ratios else None
    text = "; ".join(f"{n} {number(m, 3, unit='s', missing='none')} vs bound "
                     f"{number(b, 3, unit='s', missing='none')}"
                     f" ({'—' if d is None else d.model})"
                     for k, n, m, b, d in rows if k == "circle_2_1_30")
    supports = ", ".join(f"{c} {name}" for name, c in sorted(shapes.items()))
    return Claim(
        "finite-time-surfaces", "5.12, 5.14, 5.16",
        "the errors on each GFT sliding surface (θ_e, z, wheel angles) converge in finite time",
        "finite time, t_s < eq 2.40", f"(2,1,π/6): {text}; worst measured/bound over the four "
        f"starts {number(worst, 3, missing='none')}; tails of the {len(rows)} errors: "
        f"{supports}", verdict(in_time and finite),
        "every surface of the four undisturbed runs, from the time |s| enters and keeps the "
        f"0.1 sliding band: (1) the time for the error to enter and keep its band "
        f"({runs.pos_band * 100:g} cm, {runs.head_band:g} rad) ≤ the eq 2.40 bound from the "
        "error at that time (eq 2.39 with ε → |x₀| when |x₀| ≤ ε), and (2) the error's tail, "
        f"down to {FLOOR_FACTOR:g}× its level over the last second, is fitted better by "
        "|e| = c (T − t)^p than by c e^{−λt} (RMS of ln|e| below "
        f"{RATIO:g}× the exponential's; undecided where neither fits to {MAX_RMS:g}), no tail "
        "exponential and at least half decided",
        f"The data support: {supports}. Exact zero is below the resolution of a sampled "
        "controller (errors settle near 1e-5). In the disturbed run sliding is lost and the "
        "heading never re-enters the band.",
        {**{f"{k}:{n}:measured_s": m for k, n, m, _, _ in rows},
         **{f"{k}:{n}:bound_s": b for k, n, _, b, _ in rows}, "worst_ratio": worst,
         **{k2: v for k, n, _, _, d in rows for k2, v in _decay_measured(f"{k}:{n}", d).items()},
         "tails_finite_time": shapes.get("finite-time", 0),
         "tails_exponential": shapes.get("exponential", 0)},
        choices(runs, S_BAND, POS_BAND, HEAD_BAND, GUARD, decay_rule=f"ratio {RATIO:g}",
                tail_end=f"{FLOOR_FACTOR:g}× the late level"))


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
    decays = {key: classify_decay(runs[key].t[w], tracking_errors(runs[key])[0][w])
              for key in rates for w in (window(runs[key], windows[0][0], windows[1][1]),)}
    finite = all(d.model == "finite-time" for d in decays.values())
    o, t, w2 = rates["circle_origin"], rates["circle_2_1_30"], rates["circle_omega2"]
    return Claim(
        "finite-time-posture", "5.9, 5.11, 5.14",
        "the robot reaches the desired trajectory in finite time", "finite time",
        f"position error decays exponentially: rate {o[0]:.3f} then {o[1]:.3f} 1/s from (0,0,0), "
        f"{t[0]:.3f} then {t[1]:.3f} from (2,1,π/6) (ω_d = 1); {w2[0]:.3f} then {w2[1]:.3f} at "
        f"Ω = 2; the tail fits {', '.join(sorted({d.model for d in decays.values()}))} (RMS of "
        f"ln|e|: finite-time model {max(d.rms_finite for d in decays.values()):.3f}, exponential "
        f"{max(d.rms_exponential for d in decays.values()):.3f} at worst)",
        verdict(finite and growth > growth_tol),
        f"over {windows[0][0]:g}-{windows[1][1]:g} s, |p − p_d| fitted better by c (T − t)^p "
        f"than by c e^{{−λt}} (RMS of ln|e| below {RATIO:g}× the exponential's), and the decay "
        f"rate −d ln|p − p_d|/dt over {windows[1][0]:g}-{windows[1][1]:g} s exceeding that over "
        f"{windows[0][0]:g}-{windows[0][1]:g} s by more than {growth_tol:.0%}",
        "The surfaces reach zero in finite time, but z = x_e − y_e = 0 is one equation for two "
        "errors: on it ẏ_e = −ω_d x_e = −ω_d y_e, so the posture error decays as e^{−ω_d t}, "
        "asymptotically, at exactly the reference's turn rate.",
        {f"{k}:rate_{i}_per_s": v for k, rs in rates.items() for i, v in enumerate(rs)}
        | {"max_rate_growth": growth}
        | {k2: v for k, d in decays.items() for k2, v in _decay_measured(k, d).items()},
        choices(runs, GUARD, decay_rule=f"ratio {RATIO:g}", windows="1.5-3 s, 3-6 s",
                growth=f"{growth_tol:.0%}"))
