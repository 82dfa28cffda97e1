"""The parts of the loop around ``cascade_step`` that a board runs too, translated from the
kernel like the cascade (``ddmr.codegen.emit`` calls them):

* **The driver** (``[actuators]``): ``ddmr.kernel.actuators.drive_sample``, the voltages that
  deliver the cascade's torques (current and voltage limits, PWM quantisation), and the loop's
  ``_torque_cut`` flag, as ``ddmr.kernel.loop``'s controller stage calls them.
* **Encoders and odometry** (``[sensing]`` with the odometry estimator):
  ``ddmr.kernel.sensing.sense_step``, which turns the wheel angles into the encoder's angles,
  the speeds from their differences (filtered) and the odometry's pose. On the board the
  encoder's count is what it reads, so ``encoder_angle`` is seen as ``counted_angle`` below:
  the count times 2π/counts, the product ``encoder_angle`` itself forms from its floor.
"""

from __future__ import annotations

import math

from ddmr.codegen.values import CodegenError, Const, Scalar, Tup, leaves

__all__ = ["counted_angle", "drive", "sense"]

_TWO_PI = 2.0 * math.pi


def counted_angle(count, counts):
    """The encoder's angle [rad] from its count (the board's stand-in for
    ``ddmr.kernel.sensing.encoder_angle``, whose floor is that count)."""
    return count * (_TWO_PI / counts)


def drive(tr, loop, motor: Tup, tau_r, tau_l, w_r, w_l, channels) -> list:
    """The drive channels (V_r, V_l, i_r, i_l, current limited, voltage limited) and the
    ``limit_torque`` flag, as C values: the driver at the wheel speeds w_r, w_l for the
    cascade's torques, with the measured currents ``in->i_r``, ``in->i_l`` (read with an
    inductance only)."""
    from ddmr.kernel.actuators import drive_sample

    c = "DDMR_CONSTANTS"
    sample, _aimed = tr.call(drive_sample, [motor, tau_r, tau_l, w_r, w_l, Scalar("in->i_r"),
                                            Scalar("in->i_l")]).items
    cut = tr.call(loop._torque_cut, [channels, Scalar(f"{c}.cascade[1]")])
    return list(leaves(sample)) + [cut]


def sense(tr, loop, scfg, memory: Tup, X: Tup, T):
    """What the controller sees from the encoders' counts: (X̂, channels, memory′), with
    ``memory`` the sensing memory then a started flag (0 at the first step: the simulator's
    ``k == 0``). X: the inputs, the counts in place of the wheel angles; the pose and the wheel
    speeds are read at the first step (the start is known), the pose again for the
    estimation-error channels."""
    from ddmr.kernel import sensing
    from ddmr.kernel.model.parameters import D, R

    if loop.SENSING != 1:
        raise CodegenError("codegen translates [sensing] with the odometry estimator only: the "
                           "EKF's gyro and pose fixes are not board inputs (docs/codegen.md)")
    *mem, started = memory.items
    noise = Tup(tuple(Const(0.0) for _ in range(sensing.N_SENSE_NOISE)))  # in the counts
    model = "DDMR_CONSTANTS.model"
    saved = tr.overrides
    tr.overrides = {**saved, "ddmr.kernel.sensing": {"encoder_angle": counted_angle}}
    try:
        result = tr.call(sensing.sense_step, [
            Tup(tuple(mem)), X, started, T, noise, Tup(tuple(Const(float(v)) for v in scfg)),
            Scalar(f"{model}[{R}]"), Scalar(f"{model}[{D}]"), Tup(X.items[:3])])
    finally:
        tr.overrides = saved
    Xc, mem_next, channels = result.items
    return Xc, list(leaves(channels))[:loop.N_SCH], Tup(tuple(leaves(mem_next)) + (Const(1.0),))
