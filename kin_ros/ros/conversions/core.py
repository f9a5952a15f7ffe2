"""Core conversions: time, quaternions, points, vectors, transforms, poses, TransformStamped.

The core keeps quaternions scalar-first, ``Quaternion(w, x, y, z)``; ``geometry_msgs`` stores
them scalar-last (``x, y, z, w``). Every function here names which side it is on. Time in the
core is integer nanoseconds (``stamp_ns``); in messages it is ``builtin_interfaces/Time``.

A ``TransformStamped`` carries ``T_parent_child``: ``header.frame_id`` is the parent (tf2's
target frame) and ``child_frame_id`` the child (tf2's source frame).

Reading messages into core types needs no message class: those functions (``*_from_msg``,
``time_msg_to_ns``, ``from_transform_stamped``) are ``kin_ros.interfaces.fields``, duck-typed
so that ``kin_ros.bag`` uses them without rclpy, and re-exported here.
"""

from __future__ import annotations

from typing import Sequence

from builtin_interfaces.msg import Duration as DurationMsg
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Point, Pose, TransformStamped, Vector3
from geometry_msgs.msg import Quaternion as QuaternionMsg
from geometry_msgs.msg import Transform as TransformMsg
import numpy as np
from rclpy.duration import Duration
from rclpy.time import Time

from kin_ros.geometry import Quaternion, Transform
from kin_ros.interfaces.fields import (
    from_transform_stamped,
    point_from_msg,
    quaternion_from_msg,
    time_msg_to_ns,
    transform_from_msg,
    vector3_from_msg,
)
from kin_ros.ros.rclpy_internals import FIELD_CHECKS, transform_stamped, transform_stamped_values

__all__ = [
    'ns_to_time_msg', 'time_msg_to_ns', 'time_to_ns', 'duration_to_ns',
    'quaternion_to_msg', 'quaternion_from_msg',
    'transform_to_msg', 'transform_from_msg',
    'pose_to_msg', 'pose_from_msg',
    'to_transform_stamped', 'from_transform_stamped',
    'point_to_msg', 'point_from_msg',
    'vector3_to_msg', 'vector3_from_msg',
    'pose_tuple_to_transform_stamped', 'pose_tuple_from_transform_stamped',
]

_NS_PER_S = 1_000_000_000


def ns_to_time_msg(stamp_ns: int) -> TimeMsg:
    """Convert integer nanoseconds to ``builtin_interfaces/Time`` (sec, nanosec >= 0)."""
    stamp_ns = int(stamp_ns)
    sec, nanosec = divmod(stamp_ns, _NS_PER_S)
    return TimeMsg(sec=sec, nanosec=nanosec)


def time_to_ns(time: Time | TimeMsg | int | float | None) -> int:
    """Convert an rclpy ``Time``, a ``Time`` message or integer ns to ns (None, 0: latest)."""
    if time is None:
        return 0
    if isinstance(time, Time):
        return int(time.nanoseconds)
    if isinstance(time, TimeMsg):
        return time_msg_to_ns(time)
    if isinstance(time, int):
        return time
    raise TypeError(f'expected rclpy.time.Time, builtin_interfaces.msg.Time or int ns, '
                    f'got {type(time).__name__}')


def duration_to_ns(duration: Duration | DurationMsg | float | None) -> int:
    """Convert an rclpy ``Duration``, a ``Duration`` message or float seconds to ns."""
    if duration is None:
        return 0
    if isinstance(duration, Duration):
        return int(duration.nanoseconds)
    if isinstance(duration, DurationMsg):
        return int(duration.sec) * _NS_PER_S + int(duration.nanosec)
    if isinstance(duration, (int, float)):
        return int(round(float(duration) * _NS_PER_S))
    raise TypeError(f'expected rclpy.duration.Duration or seconds, got {type(duration).__name__}')


def quaternion_to_msg(q: Quaternion) -> QuaternionMsg:
    """Convert a core ``Quaternion(w, x, y, z)`` to a message (fields x, y, z, w)."""
    return QuaternionMsg(x=float(q.x), y=float(q.y), z=float(q.z), w=float(q.w))


def vector3_to_msg(v: Sequence[float] | np.ndarray) -> Vector3:
    """Convert a 3-vector (x, y, z) to ``geometry_msgs/Vector3``."""
    x, y, z = (float(c) for c in np.asarray(v, dtype=float).reshape(3))
    return Vector3(x=x, y=y, z=z)


def point_to_msg(p: Sequence[float] | np.ndarray) -> Point:
    """Convert a point (x, y, z) in metres to ``geometry_msgs/Point``."""
    x, y, z = (float(c) for c in np.asarray(p, dtype=float).reshape(3))
    return Point(x=x, y=y, z=z)


def transform_to_msg(T: Transform) -> TransformMsg:
    """Convert a core ``Transform`` to ``geometry_msgs/Transform``."""
    return TransformMsg(translation=vector3_to_msg(T.translation),
                        rotation=quaternion_to_msg(T.rotation))


def pose_to_msg(T: Transform) -> Pose:
    """Convert ``T_frame_body`` to a ``geometry_msgs/Pose`` of the body in the frame."""
    return Pose(position=point_to_msg(T.translation), orientation=quaternion_to_msg(T.rotation))


def pose_from_msg(msg: Pose) -> Transform:
    """Convert a ``geometry_msgs/Pose`` of a body in a frame to ``T_frame_body``."""
    return Transform(quaternion_from_msg(msg.orientation), point_from_msg(msg.position))


def to_transform_stamped(T_parent_child: Transform, parent: str, child: str,
                         stamp_ns: int) -> TransformStamped:
    """Build a ``TransformStamped``: ``header.frame_id`` = parent, ``child_frame_id`` = child."""
    msg = TransformStamped()
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform = transform_to_msg(T_parent_child)
    return msg


def pose_tuple_to_transform_stamped(pose: tuple[float, ...], parent: str, child: str,
                                    stamp_ns: int) -> TransformStamped:
    """Build a ``TransformStamped`` from the core's ``(qw, qx, qy, qz, tx, ty, tz)`` tuple.

    The fast path of lookups (no ``Transform`` object); ``parent`` goes to ``header.frame_id``.
    The message is the one the constructors would build, filled through rosidl's slots
    (``rclpy_internals.transform_stamped``); with ``ROS_PYTHON_CHECK_FIELDS=1``, or frame
    ids that are not ``str``, it takes the checked constructors.
    """
    qw, qx, qy, qz, tx, ty, tz = pose
    sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
    if FIELD_CHECKS or not (isinstance(parent, str) and isinstance(child, str)):
        msg = TransformStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = parent
        msg.child_frame_id = child
        tr, rot = msg.transform.translation, msg.transform.rotation
        tr.x, tr.y, tr.z = float(tx), float(ty), float(tz)
        rot.x, rot.y, rot.z, rot.w = float(qx), float(qy), float(qz), float(qw)
        return msg
    return transform_stamped(sec, nanosec, parent, child, float(tx), float(ty), float(tz),
                             float(qx), float(qy), float(qz), float(qw))


def pose_tuple_from_transform_stamped(
        msg: TransformStamped) -> tuple[tuple[float, ...], str, str, int]:
    """Split a ``TransformStamped`` into ``((qw, qx, qy, qz, tx, ty, tz), parent, child, ns)``."""
    values = transform_stamped_values(msg)   # the generated classes' slots: the insert path
    if values is not None:
        return values
    r, t, stamp = msg.transform.rotation, msg.transform.translation, msg.header.stamp
    return ((r.w, r.x, r.y, r.z, t.x, t.y, t.z), msg.header.frame_id, msg.child_frame_id,
            stamp.sec * _NS_PER_S + stamp.nanosec)
