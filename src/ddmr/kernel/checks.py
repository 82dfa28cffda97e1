"""The divergence check of every control sample: the first signal that is not finite, or a
state beyond ``STATE_LIMIT``, in the order states, applied torques, external torques, report
channels."""

from __future__ import annotations

import math

from ddmr.kernel.jit import kernel_function
from ddmr.kernel.model.dynamics import N_STATE
from ddmr.kernel.rows import first_nonfinite, tuple_get, tuple_max_abs, tuple_sum

__all__ = ["STATE_LIMIT", "first_bad", "signal_value", "suspect"]

STATE_LIMIT = 1e10  # [state units] a state beyond this in magnitude counts as diverged


@kernel_function
def first_bad(X, tau_r, tau_l, ext_r, ext_l, channels):
    """Index of the first non-finite or out-of-range signal of a sample in
    (state…, τ_r, τ_l, τ_ext_r, τ_ext_l, channels…), or −1 when all are sound."""
    for j in range(N_STATE):  # X: a UniTuple, whose run-time index numba supports
        if not (abs(X[j]) <= STATE_LIMIT):
            return j
    if not math.isfinite(tau_r):
        return N_STATE
    if not math.isfinite(tau_l):
        return N_STATE + 1
    if not math.isfinite(ext_r):
        return N_STATE + 2
    if not math.isfinite(ext_l):
        return N_STATE + 3
    j = first_nonfinite(channels)
    return -1 if j < 0 else N_STATE + 4 + j


@kernel_function
def signal_value(X, tau_r, tau_l, ext_r, ext_l, channels, index):
    """The value of signal ``index`` in the order of ``first_bad``."""
    if index < N_STATE:
        return X[index]
    if index == N_STATE:
        return tau_r
    if index == N_STATE + 1:
        return tau_l
    if index == N_STATE + 2:
        return ext_r
    if index == N_STATE + 3:
        return ext_l
    return tuple_get(channels, index - N_STATE - 4)


@kernel_function
def suspect(X, tau_r, tau_l, channels):
    """1.0 when a sample may hold a bad signal (cheap, vectorisable), else 0.0: a NaN or an Inf
    among the torques and channels makes their sum non-finite."""
    total = tau_r + tau_l + tuple_sum(channels)
    return 0.0 if (total - total == 0.0 and tuple_max_abs(X) <= STATE_LIMIT) else 1.0
