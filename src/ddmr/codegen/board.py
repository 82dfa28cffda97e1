"""The parts of the loop around ``cascade_step`` that a board runs too, translated from the
kernel like the cascade (``ddmr.codegen.emit`` calls them):

* **The drive's limits** (``[limits]``, anti-windup): the torque slew
  (``ddmr.kernel.saturation.slew``) and the anti-windup (``windup_correction``,
  ``unmet_share``), wired as ``ddmr.kernel.loop``'s controller stage and ``_windup`` wire them
  (``slewed_torques`` and ``windup`` below, translated too); the limits on the wheel-speed
  commands are inside ``cascade_step`` already. Not the governor: it moves the reference's
  time, and the reference is the caller's.
* **The driver** (``[actuators]``): ``ddmr.kernel.actuators.drive_sample``, the voltages that
  deliver the cascade's torques (current and voltage limits, PWM quantisation), and the loop's
  ``_torque_cut`` flag, as the controller stage calls them.
* **Encoders and odometry** (``[sensing]`` with the odometry estimator):
  ``ddmr.kernel.sensing.sense_step``, which turns the wheel angles into the encoder's angles,
  the speeds from their differences (filtered) and the odometry's pose. On the board the
  encoder's count is what it reads, so ``encoder_angle`` is seen as ``counted_angle`` below:
  the count times 2π/counts, the product ``encoder_angle`` itself forms from its floor.
"""

from __future__ import annotations

import math

from ddmr.codegen.values import CodegenError, Const, Scalar, Tup, leaves
from ddmr.kernel.actuators import drive_sample
from ddmr.kernel.saturation import slew, unmet_share, windup_correction

__all__ = ["after_cascade", "counted_angle", "sense", "slewed_torques", "windup"]

_TWO_PI = 2.0 * math.pi


def counted_angle(count, counts):
    """The encoder's angle [rad] from its count (the board's stand-in for
    ``ddmr.kernel.sensing.encoder_angle``, whose floor is that count)."""
    return count * (_TWO_PI / counts)


def slewed_torques(tau_r, tau_l, held, lim, T):
    """The drive's slew of ``_controller_stage`` (``LIMITS``): from the torques it held."""
    tau_r, slew_r = slew(tau_r, held[0], lim, T)
    tau_l, slew_l = slew(tau_l, held[1], lim, T)
    return tau_r, tau_l, max(slew_r, slew_l)


def windup(lim, T, t, channels, X, delivered, cm, flags, ch_cmd, ch_e, ch_rd_dot):
    """``ddmr.kernel.loop._windup`` without a governor (σ is t): the cascade memory cm with the
    anti-windup on its next desired wheel angles, and the limits' channels but the slew flag
    (σ, u_r, u_l; then the speed and acceleration flags)."""
    u_r = unmet_share(channels[ch_cmd], delivered[0])
    u_l = unmet_share(channels[ch_cmd + 1], delivered[1])
    fix_r = windup_correction(lim, T, channels[ch_cmd], delivered[0], channels[ch_e],
                              channels[ch_rd_dot] - X[5])
    fix_l = windup_correction(lim, T, channels[ch_cmd + 1], delivered[1], channels[ch_e + 1],
                              channels[ch_rd_dot + 1] - X[6])
    return (cm[0] + fix_r, cm[1] + fix_l) + cm[2:], (t, u_r, u_l), flags


def after_cascade(tr, loop, c: dict, t, X: Tup, result, held: Tup, currents: Tup):
    """What the loop's controller stage does after ``cascade_step`` (``result``), in its order:
    with ``LIMITS`` the drive's slew from the torques it held (``held``); with ``ACTUATORS``
    the driver (``drive_sample`` at the wheel speeds of X, with the motors' currents); with
    ``LIMITS`` the anti-windup; the ``limit_torque`` flag. ``c``: the constants (lim as
    numbers, the motor's and the torque limit as C values). Returns (τ_r, τ_l, the channels
    after the cascade's, the cascade memory′, the torques held next)."""
    tau_r, tau_l, channels, cm, _, _, flags = result.items
    lim, T = c["lim"], c["T"]
    extra: list = []
    if loop.LIMITS:
        tau_r, tau_l, slewed = tr.call(slewed_torques, [tau_r, tau_l, held, lim, T]).items
    delivered = Tup((tau_r, tau_l))
    drive_channels: list = []
    if loop.ACTUATORS:
        sample, delivered = tr.call(drive_sample, [c["motor"], tau_r, tau_l, X.items[5],
                                                   X.items[6], *currents.items]).items
        drive_channels = leaves(sample)
    if loop.LIMITS:
        cm, first, last = tr.call(windup, [
            lim, T, t, channels, X, delivered, cm, flags, Const(loop.CH_TAU_CMD),
            Const(loop.CH_E), Const(loop.CH_RD_DOT)]).items
        extra += leaves(first) + [slewed] + leaves(last)
    extra += drive_channels
    if loop.DRIVE_METRICS:
        extra.append(tr.call(loop._torque_cut, [channels, c["torque_limit"]]))
    return tau_r, tau_l, extra, cm, Tup((tau_r, tau_l) if loop.LIMITS else ())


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
