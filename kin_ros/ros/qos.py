"""QoS profiles of the transform transport (names and depths: ``kin_ros.interfaces.topics``).

Transforms travel as ``tf2_msgs/msg/TFMessage`` on ``/tf`` and ``/tf_static`` with tf2_ros's
QoS, so tf2_ros nodes (rviz2, robot_state_publisher, ``tf2_echo``) and kin_ros see each other:

========================  ==========  ===============  ==========================
topic                     reliability durability       history
========================  ==========  ===============  ==========================
``/tf``                   reliable    volatile         keep last 100
``/tf_static`` publisher  reliable    transient local  keep last 1 (one message
                                                       holds all its transforms)
``/tf_static`` listener   reliable    transient local  keep last 100
========================  ==========  ===============  ==========================

The names are absolute, as tf2_ros's are; ``--ros-args -r /tf:=/robot/tf`` remaps them.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from kin_ros.interfaces.topics import (
    TF_DEPTH,
    TF_STATIC_BROADCASTER_DEPTH,
    TF_STATIC_DEPTH,
    TF_STATIC_TOPIC,
    TF_TOPIC,
)

__all__ = ['TF_TOPIC', 'TF_STATIC_TOPIC', 'TF_DEPTH', 'TF_STATIC_DEPTH',
           'TF_STATIC_BROADCASTER_DEPTH', 'tf_qos', 'tf_static_qos']


def tf_qos(depth: int = TF_DEPTH) -> QoSProfile:
    """Return the QoS of ``/tf``: reliable, volatile, keep-last ``depth`` (100)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def tf_static_qos(depth: int = TF_STATIC_DEPTH) -> QoSProfile:
    """Return the QoS of ``/tf_static``: reliable, transient local, keep-last ``depth``.

    The default (100) is the subscriber's; a broadcaster uses ``TF_STATIC_BROADCASTER_DEPTH``.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
