"""A ROS 2 bag (MCAP, CDR-encoded) for RViz, Foxglove or PlotJuggler, by mcap-ros2-support.

Topics (frames ``odom`` → ``base_link``; stamps are the simulation time t [s] in ns since 0):

* ``/odom`` (nav_msgs/Odometry): the true pose (x, y, θ as a yaw quaternion) and the body twist
  (v, ω) at every recorded sample; ``/odom/estimate`` the same from ``x_hat``, ``y_hat``,
  ``theta_hat`` where a controller reports an estimate (no built-in law does);
* ``/tf`` (tf2_msgs/TFMessage): the same pose as a transform, so 3-D panels follow the robot;
* ``/joint_states`` (sensor_msgs/JointState): ``wheel_right_joint``, ``wheel_left_joint`` with
  angle φ [rad], speed φ̇ [rad/s] and applied torque τ [N m];
* ``/cmd_vel`` (geometry_msgs/Twist): the outer law's command (v_c, ω_c), where reported;
* ``/reference_path`` (nav_msgs/Path): one message at the first stamp holding the whole
  reference (x_d, y_d, θ_d), where reported; every k-th sample when there are more than
  ``PATH_POSES``.

The provenance goes into the file's ``ddmr`` metadata record.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ddmr.sim.results import SimResult

from .msgdefs import schema_text

__all__ = ["write_mcap", "TOPICS", "WHEEL_JOINTS", "PATH_POSES"]

WHEEL_JOINTS = ("wheel_right_joint", "wheel_left_joint")
TOPICS = {"/odom": "nav_msgs/Odometry", "/odom/estimate": "nav_msgs/Odometry",
          "/tf": "tf2_msgs/TFMessage", "/joint_states": "sensor_msgs/JointState",
          "/cmd_vel": "geometry_msgs/Twist", "/reference_path": "nav_msgs/Path"}
_ZERO36 = [0.0] * 36
PATH_POSES = 10_000  # at most this many poses in /reference_path (every k-th sample beyond)


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _pose(x: float, y: float, theta: float) -> dict[str, Any]:
    """A planar pose: heading θ [rad] as the quaternion of a rotation about z."""
    return {"position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * theta),
                            "w": math.cos(0.5 * theta)}}


def _twist(v: float, omega: float) -> dict[str, Any]:
    return {"linear": {"x": v, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": omega}}


def _odometry(ns: int, x: float, y: float, theta: float, v: float,
              omega: float) -> dict[str, Any]:
    return {"header": {"stamp": _stamp(ns), "frame_id": "odom"}, "child_frame_id": "base_link",
            "pose": {"pose": _pose(x, y, theta), "covariance": _ZERO36},
            "twist": {"twist": _twist(v, omega), "covariance": _ZERO36}}


def _transform(ns: int, x: float, y: float, theta: float) -> dict[str, Any]:
    pose = _pose(x, y, theta)
    return {"transforms": [{"header": {"stamp": _stamp(ns), "frame_id": "odom"},
                            "child_frame_id": "base_link",
                            "transform": {"translation": pose["position"],
                                          "rotation": pose["orientation"]}}]}


def _columns(result: SimResult, names: tuple[str, ...]) -> list[list[float]] | None:
    """The traces ``names`` as Python floats, or None when the run lacks one of them."""
    if not all(result.has(n) for n in names):
        return None
    return [np.asarray(result.signal(n), dtype=np.float64).tolist() for n in names]


def _messages(result: SimResult, stamps: list[int]):
    """(topic, stamp, message) for every recorded sample, topic by topic."""
    x, y, th, v, om = _columns(result, ("x", "y", "theta", "v", "omega"))
    pr, pl, wr, wl, tr, tl = _columns(result, ("phi_r", "phi_l", "phi_r_dot", "phi_l_dot",
                                               "tau_r", "tau_l"))
    est = _columns(result, ("x_hat", "y_hat", "theta_hat"))
    cmd = _columns(result, ("v_c", "omega_c"))
    for k, ns in enumerate(stamps):
        yield "/odom", ns, _odometry(ns, x[k], y[k], th[k], v[k], om[k])
        yield "/tf", ns, _transform(ns, x[k], y[k], th[k])
        yield "/joint_states", ns, {
            "header": {"stamp": _stamp(ns), "frame_id": "base_link"},
            "name": list(WHEEL_JOINTS), "position": [pr[k], pl[k]],
            "velocity": [wr[k], wl[k]], "effort": [tr[k], tl[k]]}
        if est is not None:
            yield "/odom/estimate", ns, _odometry(ns, est[0][k], est[1][k], est[2][k], v[k],
                                                  om[k])
        if cmd is not None:
            yield "/cmd_vel", ns, _twist(cmd[0][k], cmd[1][k])


def _reference_path(result: SimResult, stamps: list[int]) -> dict[str, Any] | None:
    ref = _columns(result, ("x_d", "y_d", "theta_d"))
    if ref is None:
        return None
    stride = -(-len(stamps) // PATH_POSES)  # ceil: viewers draw a path of 10,000 poses well
    poses = [{"header": {"stamp": _stamp(stamps[k]), "frame_id": "odom"},
              "pose": _pose(ref[0][k], ref[1][k], ref[2][k])}
             for k in range(0, len(stamps), stride)]
    return {"header": {"stamp": _stamp(stamps[0]), "frame_id": "odom"}, "poses": poses}


def write_mcap(result: SimResult, path: Path, meta: dict[str, Any]) -> None:
    """Write the topics above, in time order, to the MCAP file ``path``."""
    from mcap_ros2.writer import Writer

    stamps = [int(round(t * 1e9)) for t in np.asarray(result.t, dtype=np.float64).tolist()]
    with open(path, "wb") as stream:
        writer = Writer(stream)
        # in a fixed order, so that the same run gives the same file
        schemas = {kind: writer.register_msgdef(kind.replace("/", "/msg/", 1),
                                                schema_text(kind))
                   for kind in dict.fromkeys(TOPICS.values())}
        path_msg = _reference_path(result, stamps)
        if path_msg is not None:
            writer.write_message("/reference_path", schemas["nav_msgs/Path"], path_msg,
                                 log_time=stamps[0])
        for seq, (topic, ns, message) in enumerate(_messages(result, stamps)):
            writer.write_message(topic, schemas[TOPICS[topic]], message, log_time=ns,
                                 sequence=seq)
        writer.add_metadata("ddmr", {k: str(v) for k, v in meta.items()})
        writer.finish()
