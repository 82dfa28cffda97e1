"""Measurements the claims and the comparison captions share, the choices a verdict rests on,
and the verdict word."""

from __future__ import annotations

import numpy as np

from ddmr.analysis.metrics import tracking_errors
from ddmr.sim import SimResult
from ddmr.analysis.fmt import number
from ddmr.studies.reproduce.experiments import Runs

__all__ = ["distance_travelled", "enter_and_stay", "window", "within_bands",
           "first_period_torque", "peak_after_first", "late_wheel_error", "verdict", "choices",
           "band_text", "GUARD", "POS_BAND", "HEAD_BAND", "S_BAND"]

# the names of the choices a verdict can rest on (keys of ``Claim.assumptions``)
GUARD, POS_BAND, HEAD_BAND, S_BAND = ("guard floor", "position band", "heading band",
                                      "sliding band")


def distance_travelled(result: SimResult) -> np.ndarray:
    """Path length ∫|v| dt [m] up to each sample (left rectangle rule, as the metrics)."""
    T = result.scenario.sim.control_period
    return np.concatenate([[0.0], np.cumsum(np.abs(result.v[:-1]) * T)])


def enter_and_stay(t: np.ndarray, inside: np.ndarray) -> float | None:
    """First time from which ``inside`` holds to the end of the given window; None if never."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.nonzero(~inside)[0]
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def window(result: SimResult, t0: float, t1: float) -> np.ndarray:
    """Mask of the samples with t0 ≤ t ≤ t1 (to rounding)."""
    return (result.t >= t0 - 1e-12) & (result.t <= t1 + 1e-12)


def within_bands(runs: Runs, result: SimResult) -> np.ndarray:
    """Mask of the samples of ``result`` inside both bands of ``runs``."""
    pos, head = tracking_errors(result)
    return (pos <= runs.pos_band) & (head <= runs.head_band)


def band_text(runs: Runs) -> str:
    """The position / heading band of ``runs``, e.g. "1 cm / 0.01 rad"."""
    return f"{runs.pos_band * 100:g} cm / {runs.head_band:g} rad"


def choices(runs: Runs, *names: str, **tolerances: str) -> dict[str, str]:
    """``Claim.assumptions``: each named choice (``GUARD``, ``POS_BAND``, ``HEAD_BAND``,
    ``S_BAND``) with the value ``runs`` used, then the claim's own tolerances (keyword name with
    underscores for spaces -> text)."""
    used = {GUARD: f"{runs.guard_floor:g} rad", POS_BAND: number(runs.pos_band, 3, unit="m"),
            HEAD_BAND: f"{runs.head_band:g} rad", S_BAND: "0.1 (|s| of each surface)"}
    return {**{n: used[n] for n in names},
            **{k.replace("_", " "): v for k, v in tolerances.items()}}


def first_period_torque(result: SimResult) -> float:
    """max |τ| [N m] over the two wheels in the first control period."""
    return float(np.max(np.abs(result.tau[0])))


def peak_after_first(runs: Runs, key: str) -> float:
    """max |τ| [N m] over the two wheels after the first control period."""
    return float(max(runs.m(key, "peak_tau_r_after_first"), runs.m(key, "peak_tau_l_after_first")))


def late_wheel_error(result: SimResult, t0: float = 5.0) -> float:
    """max |e_r|, |e_l| [rad] from ``t0`` on."""
    w = result.t >= t0
    return float(max(np.abs(result.signal("e_r")[w]).max(), np.abs(result.signal("e_l")[w]).max()))


def verdict(ok: bool) -> str:
    return "confirmed" if ok else "refuted"
