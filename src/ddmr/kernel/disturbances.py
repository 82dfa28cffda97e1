"""The disturbances of thesis Table 5.4 as the compiled loop evaluates them.

* Matched uncertainty ρ(t) = A sin(f t) [rad/s²] on each wheel's acceleration, evaluated at
  every RK4 stage time (``matched_term``); ``matched`` = (A_r, f_r, A_l, f_l).
* External torque [N m]: held samples, one per ``hold`` seconds, switched on per wheel
  (``external_torque``); ``ext_cfg`` = (hold [s], t_on_r [s], t_on_l [s]), ``samples`` (2, n).

Drawing the samples (seeded) is the simulation layer's job (``ddmr.sim.inputs``).
"""

from __future__ import annotations

import math


from ddmr.kernel.jit import kernel_function

__all__ = ["external_torque", "matched_term"]


@kernel_function
def external_torque(samples, ext_cfg, wheel, t):
    """Piecewise-constant external torque [N m] on ``wheel`` (0 right, 1 left) at time t [s]:
    sample floor(t / hold) of that wheel's stream once t ≥ its switch-on time, else 0."""
    if samples.shape[1] == 0 or t < ext_cfg[1 + wheel]:
        return 0.0
    idx = int(math.floor(t / ext_cfg[0] + 1e-9))
    if idx >= samples.shape[1]:
        idx = samples.shape[1] - 1
    return samples[wheel, idx]


@kernel_function
def matched_term(matched, wheel, t):
    """ρ(t) = amp sin(freq t) [rad/s²] on ``wheel`` (skipped when its amplitude is zero)."""
    amp = matched[2 * wheel]
    return 0.0 if amp == 0.0 else amp * math.sin(matched[2 * wheel + 1] * t)
