"""Disturbances of thesis Table 5.4: what the kernel needs to evaluate them, drawn here.

* Matched uncertainty ρ(t) = A sin(f t) [rad/s²] on each wheel's acceleration; evaluated at
  every RK4 stage by the kernel (``ddmr.kernel.disturbances``).
* External Gaussian torque [N m]: mean μ, variance σ², one sample per ``hold_time`` (Simulink's
  Random Number block with sample time 0.1 s), switched on at ``t_on_right`` / ``t_on_left``.

Randomness: the scenario seed (or a ``numpy.random.SeedSequence`` handed in by a sweep) is split
with ``SeedSequence.spawn(2)`` into one independent stream per wheel (right first). The thesis
gives "seed = 0" for both wheels, which in Simulink would make the two wheels' disturbances
identical; we keep the streams independent and record the seed's spawn key with the results.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["as_seed_sequence", "external_torque_samples", "matched_vector"]


def as_seed_sequence(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """A fresh SeedSequence for a scenario's integer seed, or a fresh copy of the one given.

    A copy, because ``spawn`` advances a SeedSequence's child counter: reusing the caller's
    object would give a second simulation with the same seed different streams.
    """
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key,
                                      pool_size=seed.pool_size)
    return np.random.SeedSequence(int(seed))


def external_torque_samples(variance: float, mean: float, hold_time: float, t_final: float,
                            seed: int | np.random.SeedSequence) -> np.ndarray:
    """(2, n) array of held torque samples [N m] covering [0, t_final]; (2, 0) when switched off."""
    if variance == 0.0 and mean == 0.0:
        return np.zeros((2, 0))
    n = int(math.floor(t_final / hold_time + 1e-9)) + 2
    streams = as_seed_sequence(seed).spawn(2)
    std = math.sqrt(variance)
    out = np.empty((2, n))
    for wheel, stream in enumerate(streams):
        out[wheel] = mean + std * np.random.default_rng(stream).standard_normal(n)
    return out


def matched_vector(amplitude: float, frequency: float) -> np.ndarray:
    """(amp_r, freq_r, amp_l, freq_l) for the kernel: the same ρ(t) on both wheels."""
    return np.array([amplitude, frequency, amplitude, frequency], dtype=np.float64)
