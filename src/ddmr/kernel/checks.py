"""The divergence check of every control sample: the first signal that is not finite or lies
beyond its bound, in causal order: the inputs (external torques), the sampled state, the applied
torques the controller computed from that state, its report channels. A state is the result of
the torques of the period before (checked at their own sample), so a run is stopped on its
cause: a torque of 1e300 N m is reported at the sample it is applied, not as the NaN state it
would produce one period later."""

from __future__ import annotations

from ddmr.kernel.jit import kernel_function
from ddmr.kernel.model.dynamics import N_STATE
from ddmr.kernel.rows import first_nonfinite, tuple_get, tuple_max_abs, tuple_sum

__all__ = ["STATE_LIMIT", "TORQUE_LIMIT", "first_bad", "signal_value", "suspect"]

STATE_LIMIT = 1e10  # [state units] a state beyond this in magnitude counts as diverged
TORQUE_LIMIT = 1e6  # [N m] an applied or external wheel torque beyond this counts as diverged


@kernel_function
def first_bad(X, tau_r, tau_l, ext_r, ext_l, channels):
    """Index of the first non-finite or out-of-bound signal of a sample in
    (τ_ext_r, τ_ext_l, state…, τ_r, τ_l, channels…), or −1 when all are sound."""
    if not (abs(ext_r) <= TORQUE_LIMIT):
        return 0
    if not (abs(ext_l) <= TORQUE_LIMIT):
        return 1
    for j in range(N_STATE):  # X: a UniTuple, whose run-time index numba supports
        if not (abs(X[j]) <= STATE_LIMIT):
            return 2 + j
    if not (abs(tau_r) <= TORQUE_LIMIT):
        return 2 + N_STATE
    if not (abs(tau_l) <= TORQUE_LIMIT):
        return 3 + N_STATE
    j = first_nonfinite(channels)
    return -1 if j < 0 else 4 + N_STATE + j


@kernel_function
def signal_value(X, tau_r, tau_l, ext_r, ext_l, channels, index):
    """The value of signal ``index`` in the order of ``first_bad``."""
    if index == 0:
        return ext_r
    if index == 1:
        return ext_l
    if index < 2 + N_STATE:
        return X[index - 2]
    if index == 2 + N_STATE:
        return tau_r
    if index == 3 + N_STATE:
        return tau_l
    return tuple_get(channels, index - 4 - N_STATE)


@kernel_function
def suspect(X, tau_r, tau_l, channels):
    """1.0 when a sample may hold a bad signal (cheap, vectorisable), else 0.0: a NaN or an Inf
    among the torques and channels makes their sum non-finite."""
    total = tau_r + tau_l + tuple_sum(channels)
    sound = (total - total == 0.0 and max(abs(tau_r), abs(tau_l)) <= TORQUE_LIMIT
             and tuple_max_abs(X) <= STATE_LIMIT)
    return 0.0 if sound else 1.0
