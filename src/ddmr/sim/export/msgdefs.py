"""ROS 2 message definitions (the .msg field lists of ros2/common_interfaces and
rcl_interfaces, comments left out) and their concatenated form, the schema text a ROS 2 bag
stores for each message type."""

from __future__ import annotations

import re

__all__ = ["MSG_FIELDS", "schema_text"]

MSG_FIELDS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation",
    "geometry_msgs/PoseWithCovariance": "Pose pose\nfloat64[36] covariance",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\nPose pose",
    "geometry_msgs/Twist": "Vector3 linear\nVector3 angular",
    "geometry_msgs/TwistWithCovariance": "Twist twist\nfloat64[36] covariance",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation",
    "geometry_msgs/TransformStamped": ("std_msgs/Header header\nstring child_frame_id\n"
                                       "Transform transform"),
    "nav_msgs/Odometry": ("std_msgs/Header header\nstring child_frame_id\n"
                          "geometry_msgs/PoseWithCovariance pose\n"
                          "geometry_msgs/TwistWithCovariance twist"),
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
    "sensor_msgs/JointState": ("std_msgs/Header header\nstring[] name\nfloat64[] position\n"
                               "float64[] velocity\nfloat64[] effort"),
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms",
}

_SEPARATOR = "=" * 80
_PRIMITIVE = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}


def _dependencies(name: str) -> list[str]:
    """The message types ``name``'s fields use, as package/Type, in first-use order."""
    package = name.split("/")[0]
    out = []
    for line in MSG_FIELDS[name].splitlines():
        kind = re.sub(r"\[.*\]$", "", line.split()[0])
        if kind in _PRIMITIVE:
            continue
        out.append(kind if "/" in kind else f"{package}/{kind}")
    return out


def schema_text(name: str) -> str:
    """The definition of ``name`` (package/Type) followed by every type it uses, each after a
    separator line and ``MSG: package/Type``, as rosbag2 stores them."""
    seen: list[str] = []
    todo = _dependencies(name)
    while todo:
        dep = todo.pop(0)
        if dep not in seen:
            seen.append(dep)
            todo.extend(_dependencies(dep))
    parts = [MSG_FIELDS[name]] + [f"{_SEPARATOR}\nMSG: {dep}\n{MSG_FIELDS[dep]}" for dep in seen]
    return "\n".join(parts) + "\n"
