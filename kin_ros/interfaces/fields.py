"""Read message fields into the core's types, duck-typed (no message classes, no rclpy).

Any object with the fields of the ROS message works: a generated message, a message decoded
from a recording's schema (``mcap_ros2``), a test double. Quaternions are ``x y z w`` in
messages and ``Quaternion(w, x, y, z)`` in the core; times are ``builtin_interfaces/Time``
(``sec``, ``nanosec``) in messages and integer nanoseconds (``stamp_ns``) in the core.
A ``TransformStamped`` carries ``T_parent_child``: ``header.frame_id`` is the parent.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kin_ros.geometry import Quaternion, Transform

__all__ = ['time_msg_to_ns', 'quaternion_from_msg', 'vector3_from_msg', 'point_from_msg',
           'transform_from_msg', 'from_transform_stamped']

_NS_PER_S = 1_000_000_000


def time_msg_to_ns(msg: Any) -> int:
    """Convert ``builtin_interfaces/Time`` (``sec``, ``nanosec``) to integer nanoseconds."""
    return int(msg.sec) * _NS_PER_S + int(msg.nanosec)


def quaternion_from_msg(msg: Any) -> Quaternion:
    """Convert a message quaternion (x, y, z, w) to the core ``Quaternion(w, x, y, z)``."""
    return Quaternion(w=float(msg.w), x=float(msg.x), y=float(msg.y), z=float(msg.z))


def vector3_from_msg(msg: Any) -> np.ndarray:
    """Convert ``geometry_msgs/Vector3`` (or ``Point``) to a numpy array of shape (3,)."""
    return np.array([msg.x, msg.y, msg.z], dtype=float)


point_from_msg = vector3_from_msg


def transform_from_msg(msg: Any) -> Transform:
    """Convert ``geometry_msgs/Transform`` to a core ``Transform``."""
    return Transform(quaternion_from_msg(msg.rotation), vector3_from_msg(msg.translation))


def from_transform_stamped(msg: Any) -> tuple[Transform, str, str, int]:
    """Split a ``TransformStamped`` into ``(T_parent_child, parent, child, stamp_ns)``."""
    return (transform_from_msg(msg.transform), msg.header.frame_id, msg.child_frame_id,
            time_msg_to_ns(msg.header.stamp))
