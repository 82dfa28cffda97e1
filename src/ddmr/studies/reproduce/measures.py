"""Measurements the claims and the comparison captions share, and the verdict word."""

from __future__ import annotations

import numpy as np

from ddmr.analysis.metrics import tracking_errors
from ddmr.sim import SimResult
from ddmr.studies.reproduce.experiments import HEAD_BAND_RAD, POS_BAND_M, Runs

__all__ = ["distance_travelled", "enter_and_stay", "window", "within_bands",
           "first_period_torque", "peak_after_first", "late_wheel_error", "verdict"]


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


def within_bands(result: SimResult) -> np.ndarray:
    """Mask of the samples inside both the position and the heading band."""
    pos, head = tracking_errors(result)
    return (pos <= POS_BAND_M) & (head <= HEAD_BAND_RAD)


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
