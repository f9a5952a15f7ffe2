"""Vehicle messages: odometry, covariance arrays, joint states, ``/clock``, paths and markers.

Built from core values: planar poses ``(x, y, yaw)`` in metres and radians (REP 103), stamps
``stamp_ns`` in integer nanoseconds.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

from geometry_msgs.msg import Pose, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

from kin_ros.geometry import Quaternion, Transform
from kin_ros.ros.conversions.core import ns_to_time_msg, pose_from_msg, pose_to_msg

__all__ = [
    'covariance_from_diagonal', 'diagonal_from_covariance', 'pose2d_to_transform',
    'pose2d_to_msg', 'pose2d_from_msg', 'odometry_msg', 'joint_state_msg', 'clock_msg',
    'pose_stamped_msg', 'path_msg', 'twist_components', 'twist_msg', 'box_marker',
    'line_strip_marker', 'update_odometry', 'update_pose2d_transform', 'update_joint_state',
]


def covariance_from_diagonal(diagonal: Sequence[float]) -> list[float]:
    """Return a row-major 6x6 covariance (36 floats) with ``diagonal`` on its diagonal.

    Order of the diagonal: x, y, z, rotation about x, y, z (units m^2, rad^2; for twists
    (m/s)^2, (rad/s)^2), as in ``nav_msgs/Odometry``.
    """
    values = [float(d) for d in diagonal]
    if len(values) != 6:
        raise ValueError(f'a covariance diagonal needs 6 values, got {len(values)}')
    cov = [0.0] * 36
    for i, d in enumerate(values):
        cov[7 * i] = d
    return cov


def diagonal_from_covariance(covariance: Sequence[float]) -> list[float]:
    """Return the 6 diagonal entries of a row-major 6x6 covariance (36 floats)."""
    return [float(covariance[7 * i]) for i in range(6)]


def pose2d_to_transform(x: float, y: float, yaw: float) -> Transform:
    """Return ``T_frame_body`` of a planar pose (z = 0, rotation about z by ``yaw``)."""
    return Transform.from_pose2d(float(x), float(y), float(yaw))


def pose2d_to_msg(x: float, y: float, yaw: float) -> Pose:
    """Convert a planar pose to ``geometry_msgs/Pose``."""
    return pose_to_msg(pose2d_to_transform(x, y, yaw))


def pose2d_from_msg(msg: Pose) -> tuple[float, float, float]:
    """Return (x, y, yaw) of a ``geometry_msgs/Pose`` (z, roll and pitch are dropped)."""
    x, y, yaw = pose_from_msg(msg).to_pose2d()
    return float(x), float(y), float(yaw)


def odometry_msg(stamp_ns: int, odom_frame: str, base_frame: str,
                 pose: tuple[float, float, float], v: float, w: float,
                 pose_covariance: Sequence[float], twist_covariance: Sequence[float]) -> Odometry:
    """Build ``nav_msgs/Odometry``: pose of ``base_frame`` in ``odom_frame``, body twist.

    ``v`` (m/s) along the body x axis and ``w`` (rad/s) about z, in ``base_frame``
    (``child_frame_id``); covariances are 36-float row-major arrays.
    """
    msg = Odometry()
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    msg.header.frame_id = odom_frame
    msg.child_frame_id = base_frame
    msg.pose.pose = pose2d_to_msg(*pose)
    msg.pose.covariance = list(pose_covariance)
    msg.twist.twist.linear.x = float(v)
    msg.twist.twist.angular.z = float(w)
    msg.twist.covariance = list(twist_covariance)
    return msg


def joint_state_msg(stamp_ns: int, names: Sequence[str], positions: Iterable[float],
                    velocities: Iterable[float]) -> JointState:
    """Build ``sensor_msgs/JointState`` (positions in rad, velocities in rad/s)."""
    msg = JointState()
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    msg.name = list(names)
    msg.position = [float(p) for p in positions]
    msg.velocity = [float(v) for v in velocities]
    return msg


def clock_msg(stamp_ns: int) -> Clock:
    """Build ``rosgraph_msgs/Clock`` for ``stamp_ns``."""
    return Clock(clock=ns_to_time_msg(stamp_ns))


def pose_stamped_msg(stamp_ns: int, frame: str, pose: tuple[float, float, float]) -> PoseStamped:
    """Build a ``PoseStamped`` of a planar pose in ``frame``."""
    msg = PoseStamped()
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    msg.header.frame_id = frame
    msg.pose = pose2d_to_msg(*pose)
    return msg


def path_msg(stamp_ns: int, frame: str, poses: Iterable[PoseStamped]) -> Path:
    """Build ``nav_msgs/Path`` in ``frame`` from ``PoseStamped`` messages (oldest first)."""
    msg = Path()
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    msg.header.frame_id = frame
    msg.poses = list(poses)
    return msg


def twist_components(msg: Twist | TwistStamped) -> tuple[float, float]:
    """Return (linear.x, angular.z) of a ``Twist`` or ``TwistStamped``."""
    twist = msg.twist if isinstance(msg, TwistStamped) else msg
    return float(twist.linear.x), float(twist.angular.z)


def twist_msg(v: float, w: float, *, stamped: bool = False, stamp_ns: int = 0,
              frame_id: str = '') -> Twist | TwistStamped:
    """Return a planar velocity command: ``linear.x = v`` (m/s), ``angular.z = w`` (rad/s).

    With ``stamped`` a ``TwistStamped`` with ``stamp_ns`` and ``frame_id`` in its header.
    """
    twist = Twist()
    twist.linear.x = float(v)
    twist.angular.z = float(w)
    if not stamped:
        return twist
    msg = TwistStamped()
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    msg.header.frame_id = frame_id
    msg.twist = twist
    return msg


def _marker(kind: int, ns: str, marker_id: int, frame: str, stamp_ns: int,
            rgba: Sequence[float]) -> Marker:
    m = Marker()
    m.header.stamp = ns_to_time_msg(stamp_ns)
    m.header.frame_id = frame
    m.ns = ns
    m.id = int(marker_id)
    m.type = kind
    m.action = Marker.ADD
    m.frame_locked = True
    m.color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]),
                        a=float(rgba[3]))
    return m


def box_marker(ns: str, marker_id: int, frame: str, stamp_ns: int,
               center: Sequence[float], yaw: float, size: Sequence[float],
               rgba: Sequence[float]) -> Marker:
    """Build a CUBE marker of ``size`` (m) centred at ``center`` (m) in ``frame``, yawed."""
    m = _marker(Marker.CUBE, ns, marker_id, frame, stamp_ns, rgba)
    m.pose = pose_to_msg(Transform(Quaternion.from_yaw(float(yaw)),
                                   [float(c) for c in center]))
    m.scale.x, m.scale.y, m.scale.z = (float(s) for s in size)
    return m


def line_strip_marker(ns: str, marker_id: int, frame: str, stamp_ns: int,
                      points: Sequence[Sequence[float]], width: float,
                      rgba: Sequence[float]) -> Marker:
    """Build a LINE_STRIP marker through ``points`` ((x, y, z) in m) of line ``width`` (m)."""
    from geometry_msgs.msg import Point
    m = _marker(Marker.LINE_STRIP, ns, marker_id, frame, stamp_ns, rgba)
    m.pose.orientation.w = 1.0
    m.scale.x = float(width)
    m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    return m


# In-place updates for a publisher that re-sends the same message every step (a simulator):
# rclpy serialises a message during ``publish``, so the object can be filled again at once.
# Only the fields that change are written; frames and covariances stay as first built.

def _set_stamp(stamp, stamp_ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)


def update_odometry(msg: Odometry, stamp_ns: int, pose: tuple[float, float, float], v: float,
                    w: float) -> Odometry:
    """Refill an ``Odometry`` from ``odometry_msg``: stamp, planar pose (m, rad), twist.

    The orientation is the yaw rotation about z, as ``Quaternion.from_yaw``; returns ``msg``.
    """
    _set_stamp(msg.header.stamp, stamp_ns)
    _set_planar_pose(msg.pose.pose.position, msg.pose.pose.orientation, pose)
    t = msg.twist.twist
    t.linear.x = float(v)
    t.angular.z = float(w)
    return msg


def update_pose2d_transform(msg, stamp_ns: int, pose: tuple[float, float, float]):
    """Refill a ``TransformStamped`` with a planar pose (m, rad) and ``stamp_ns``; return it."""
    _set_stamp(msg.header.stamp, stamp_ns)
    _set_planar_pose(msg.transform.translation, msg.transform.rotation, pose)
    return msg


def _set_planar_pose(position, orientation, pose: tuple[float, float, float]) -> None:
    """Write a planar pose (x, y in m, yaw in rad about z) into a point and a quaternion.

    Only x, y of ``position`` and z, w of ``orientation`` are written: the other fields of a
    message refilled in place stay 0 from ``odometry_msg`` / the planar transform builder.
    """
    x, y, yaw = pose
    position.x = float(x)
    position.y = float(y)
    h = 0.5 * float(yaw)
    orientation.z = math.sin(h)
    orientation.w = math.cos(h)


def update_joint_state(msg: JointState, stamp_ns: int, positions: Sequence[float],
                       velocities: Sequence[float]) -> JointState:
    """Refill a ``JointState`` from ``joint_state_msg``: stamp, positions (rad), velocities."""
    _set_stamp(msg.header.stamp, stamp_ns)
    msg.position = positions
    msg.velocity = velocities
    return msg
