"""Which convergence a decaying error shows: finite-time or exponential, decided by a stated rule.

Two models are fitted to the tail of |e|(t) by least squares on log |e| (so every decade weighs
the same; ``scipy.optimize.curve_fit``):

* finite time: |e| = c (T − t)^p for t < T, zero from T on (p > 0; on a GFT surface in its
  small-error regime ė = −β|e|^δ gives p = 1/(1 − δ) = 2.5); T is fitted beyond the last sample;
* exponential: |e| = c e^{−λ t}.

On a log axis the first bends down ever faster as t → T, the second is a straight line, so the
data tell them apart where the error has fallen over a few decades. The rule: *finite time* if
the finite-time model's RMS log residual is below ``RATIO`` times the exponential's, else
*exponential*; *undecided* if the tail has fewer than ``MIN_SAMPLES`` samples, less than
``MIN_DECADES`` of decay, or if neither model fits (the better one's RMS log residual above
``MAX_RMS``, e.g. an error that crosses zero rather than decays).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

__all__ = ["Decay", "classify_decay", "tail", "RATIO", "MIN_DECADES", "MIN_SAMPLES", "MAX_RMS"]

RATIO = 0.5  # the finite-time fit must halve the exponential fit's RMS log residual
MIN_DECADES = 1.0  # decay over the tail needed to decide [decades of |e|]
MIN_SAMPLES = 8
MAX_RMS = 0.5  # [1] RMS of ln|e| above which neither model describes the tail (a factor 1.65)


@dataclass(frozen=True)
class Decay:
    """The verdict of ``classify_decay`` with both fits: RMS residuals of ln|e| [1], the
    finite-time model's T [s] and p [1], the exponential's λ [1/s]."""

    model: str
    rms_finite: float
    rms_exponential: float
    t_zero: float
    power: float
    rate: float
    decades: float


def _finite(t, log_c, t_zero, power):
    return log_c + power * np.log(np.maximum(t_zero - t, 1e-300))


def _exponential(t, log_c, rate):
    return log_c - rate * t


def _rms(residual: np.ndarray) -> float:
    return float(np.sqrt(np.mean(residual ** 2)))


def classify_decay(t: np.ndarray, e: np.ndarray) -> Decay:
    """Fit both models to |e| over the samples ``t`` [s] (all |e| > 0) and apply the rule."""
    t = np.asarray(t, dtype=float)
    y = np.log(np.abs(np.asarray(e, dtype=float)))
    decades = float((y.max() - y.min()) / np.log(10.0)) if y.size else 0.0
    nan = float("nan")
    if y.size < MIN_SAMPLES or decades < MIN_DECADES:
        return Decay("undecided", nan, nan, nan, nan, nan, decades)
    t0, span = float(t[0]), float(t[-1] - t[0])
    s = t - t0  # fit in time from the tail's start: better conditioned
    rate0 = max((y[0] - y[-1]) / span, 1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        (a, lam), _ = curve_fit(_exponential, s, y, p0=(y[0], rate0))
        best = None
        for power0 in (0.5, 1.0, 2.5, 6.0):  # a few starts: the fit is not convex in (T, p)
            zero0 = span * (1.0 + 1e-3) if power0 < 6.0 else span + power0 / rate0
            p0 = (y[0] - power0 * np.log(zero0), zero0, power0)
            try:
                params, _ = curve_fit(_finite, s, y, p0=p0, bounds=(
                    (-np.inf, span * (1.0 + 1e-9), 0.05), (np.inf, span * 1e3 + 1.0, 20.0)))
            except RuntimeError:  # no convergence from this start
                continue
            rms = _rms(_finite(s, *params) - y)
            if best is None or rms < best[0]:
                best = (rms, params)
    rms_exp = _rms(_exponential(s, a, lam) - y)
    rms_ft, (_, zero, power) = best if best is not None else (nan, (nan, nan, nan))
    model = "finite-time" if rms_ft < RATIO * rms_exp else "exponential"
    if not min(rms_ft, rms_exp) <= MAX_RMS:
        model = "undecided"
    return Decay(model, rms_ft, rms_exp, t0 + float(zero), float(power), float(lam), decades)


def tail(t: np.ndarray, e: np.ndarray, t_start: float, floor: float) -> np.ndarray:
    """Mask of the decay tail of |e|: from ``t_start`` [s] up to (not including) the first
    sample at or below ``floor`` [unit of e] (where a sampled controller's residual begins)."""
    after = t >= t_start - 1e-12
    below = np.nonzero(after & (np.abs(e) <= floor))[0]
    end = below[0] if below.size else t.size
    mask = after.copy()
    mask[end:] = False
    return mask
