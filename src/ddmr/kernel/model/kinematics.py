"""Differential-drive kinematics (thesis eqs 3.10-3.13, with the sign of eq 3.10 corrected) and
the posture error of the tracking problem (eq 4.2).

Axle centre P = (x, y) [m], heading θ [rad], wheel speeds φ̇_r, φ̇_l [rad/s], body speeds v [m/s]
and ω [rad/s]. These functions are the ones the compiled loop calls.
"""

from __future__ import annotations

import math


from ddmr.kernel.jit import kernel_function

_TWO_PI = 2.0 * math.pi

__all__ = ["body_velocity", "wheel_speeds", "pose_rate", "com_velocity", "wrap_angle",
           "posture_error"]


@kernel_function
def body_velocity(r, D, phi_r_dot, phi_l_dot):
    """(v, ω) from wheel speeds: v = r(φ̇_r + φ̇_l)/2 [m/s], ω = r(φ̇_r − φ̇_l)/(2D) [rad/s]."""
    return 0.5 * r * (phi_r_dot + phi_l_dot), 0.5 * r * (phi_r_dot - phi_l_dot) / D


@kernel_function
def wheel_speeds(r, D, v, omega):
    """Inverse of ``body_velocity``: φ̇_r = (v + Dω)/r, φ̇_l = (v − Dω)/r [rad/s]."""
    return (v + D * omega) / r, (v - D * omega) / r


@kernel_function
def pose_rate(theta, v, omega):
    """Unicycle kinematics (eq 4.1): (ẋ, ẏ, θ̇) = (v cos θ, v sin θ, ω)."""
    return v * math.cos(theta), v * math.sin(theta), omega


@kernel_function
def com_velocity(a, theta, v, omega):
    """Velocity of the centre of mass a metres ahead of the axle centre [m/s]."""
    s, c = math.sin(theta), math.cos(theta)
    return v * c - a * omega * s, v * s + a * omega * c


@kernel_function
def wrap_angle(angle):
    """Wrap an angle [rad] into (−π, π]."""
    wrapped = angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)  # ≈ [−π, π)
    # rounding of (angle + π) can put floor() one off, leaving wrapped a few ulp outside
    if wrapped <= -math.pi:
        wrapped += _TWO_PI
    elif wrapped > math.pi:
        wrapped -= _TWO_PI
    return wrapped


@kernel_function
def posture_error(x, y, theta, cos_theta, sin_theta, x_d, y_d, theta_d, cos_d, sin_d):
    """(x_e [m], y_e [m], θ_e [rad], cos θ_e, sin θ_e): the reference seen from the robot (eq 4.2),

        [x_e, y_e] = R(θ)ᵀ [x_d − x, y_d − y],   θ_e = wrap(θ_d − θ),

    given cos θ, sin θ of the robot's heading and cos θ_d, sin θ_d of the reference's; cos θ_e
    and sin θ_e follow by angle subtraction (no library call)."""
    dx = x_d - x
    dy = y_d - y
    return (cos_theta * dx + sin_theta * dy, -sin_theta * dx + cos_theta * dy,
            wrap_angle(theta_d - theta), cos_d * cos_theta + sin_d * sin_theta,
            sin_d * cos_theta - cos_d * sin_theta)
