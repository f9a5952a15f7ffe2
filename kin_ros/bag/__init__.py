"""MCAP recording and reading in rosbag2 Jazzy's format (see docs/mcap.md).

``read_messages``, ``summary``, ``buffer_from_bag`` and ``trajectory`` read recordings;
``BagWriter`` writes them; ``message_definition``, ``type_hash`` and ``schema_for`` give the
``ros2msg`` schemas rosbag2 stores; ``kin_ros.bag.replay`` plays a recording through publish
callables (the player of ``mcap_replay``, without rclpy). The offline helpers import rclpy and
the message packages when called.
"""

from kin_ros.bag.errors import BagError
from kin_ros.bag.reader import (
    BagSummary,
    BagWarning,
    ReadLimits,
    TopicSummary,
    read_messages,
    summary,
)
from kin_ros.bag.writer import BagWriter
from kin_ros.interfaces.definitions import message_definition, schema_for, type_hash

__all__ = ['BagError', 'BagSummary', 'BagWarning', 'BagWriter', 'ReadLimits', 'TopicSummary',
           'buffer_from_bag', 'message_definition', 'read_messages', 'schema_for', 'summary',
           'trajectory', 'type_hash']


def buffer_from_bag(path, topics=None, cache_time_ns=None):
    """Return a ``TransformBuffer`` of every recorded transform (see ``kin_ros.bag.offline``)."""
    from kin_ros.bag.offline import buffer_from_bag as _impl
    return _impl(path, topics, cache_time_ns)


def trajectory(path, topic='/odom'):
    """Return an odometry topic as arrays (t, x, y, yaw, v, w) (see ``kin_ros.bag.offline``)."""
    from kin_ros.bag.offline import trajectory as _impl
    return _impl(path, topic)
