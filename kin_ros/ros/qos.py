"""QoS profiles and topic names of the transform transport (the one place they are defined).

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

__all__ = ['TF_TOPIC', 'TF_STATIC_TOPIC', 'TF_DEPTH', 'TF_STATIC_DEPTH',
           'TF_STATIC_BROADCASTER_DEPTH', 'tf_qos', 'tf_static_qos']

TF_TOPIC = '/tf'
TF_STATIC_TOPIC = '/tf_static'
#: Keep-last depth of ``/tf``, publishers and subscribers (messages, each a ``TFMessage``).
TF_DEPTH = 100
#: Keep-last depth of a ``/tf_static`` subscriber (tf2_ros's listener): a late joiner gets one
#: latched message from each static broadcaster, up to this many at once.
TF_STATIC_DEPTH = 100
#: Keep-last depth of a ``/tf_static`` publisher: its one latest message holds every static
#: transform it sends.
TF_STATIC_BROADCASTER_DEPTH = 1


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
