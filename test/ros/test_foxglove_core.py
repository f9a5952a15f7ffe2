"""The bridge's pieces without a bridge process: topic selection, QoS matching, configuration."""

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo

from kin_ros.ros.foxglove_bridge_core import (
    LATCHED_DEPTH,
    VOLATILE_DEPTH,
    BridgeConfig,
    TopicFilter,
    subscription_qos,
)
from kin_ros.ros.qos import tf_qos, tf_static_qos


def publisher(qos: QoSProfile) -> TopicEndpointInfo:
    return TopicEndpointInfo(node_name='pub', topic_type='geometry_msgs/msg/TransformStamped',
                             qos_profile=qos)


def test_topic_filter_lists_names_and_excludes_by_regex():
    every = TopicFilter()
    assert every.accepts('/kin/tf') and every.accepts('/rosout')
    listed = TopicFilter(['kin/tf', '/robot1/odom', ''])   # relative names become absolute
    assert listed.topics == frozenset({'/kin/tf', '/robot1/odom'})
    assert listed.accepts('/kin/tf') and not listed.accepts('/kin/tf_static')
    excluding = TopicFilter(exclude=r'^/(rosout|parameter_events)$')
    assert not excluding.accepts('/rosout') and not excluding.accepts('/parameter_events')
    assert excluding.accepts('/rosout_agg')
    both = TopicFilter(['/a', '/b'], exclude='b')
    assert [t for t in ('/a', '/b', '/c') if both.accepts(t)] == ['/a']


def test_subscription_qos_matches_every_publisher():
    assert subscription_qos([]) is None
    static = subscription_qos([publisher(tf_static_qos())])
    assert (static.durability, static.reliability, static.depth) == (
        DurabilityPolicy.TRANSIENT_LOCAL, ReliabilityPolicy.RELIABLE, LATCHED_DEPTH)
    dynamic = subscription_qos([publisher(tf_qos())])
    assert (dynamic.durability, dynamic.reliability, dynamic.depth) == (
        DurabilityPolicy.VOLATILE, ReliabilityPolicy.RELIABLE, VOLATILE_DEPTH)
    # One volatile or best-effort publisher: ask for what every publisher offers.
    best_effort = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
    mixed = subscription_qos([publisher(tf_static_qos()), publisher(best_effort),
                              publisher(tf_qos())])
    assert (mixed.durability, mixed.reliability) == (DurabilityPolicy.VOLATILE,
                                                     ReliabilityPolicy.BEST_EFFORT)


def test_config_rejects_bad_values_with_the_fix():
    assert BridgeConfig() == BridgeConfig('127.0.0.1', 8765, (), '', 1.0)
    with pytest.raises(ValueError, match='out of range'):
        BridgeConfig(port=65536)
    with pytest.raises(ValueError, match='not a regular expression'):
        BridgeConfig(exclude='(')
    with pytest.raises(ValueError, match='must be > 0'):
        BridgeConfig(discovery_period_s=0.0)
    with pytest.raises(ValueError, match='host must not be empty'):
        BridgeConfig(host='')


def test_message_class_imports_by_type_name():
    from nav_msgs.msg import Odometry

    from kin_ros.interfaces import message_class

    assert message_class('nav_msgs/msg/Odometry') is Odometry
    with pytest.raises(ValueError, match="no Python package 'no_such_msgs'"):
        message_class('no_such_msgs/msg/Thing')
    with pytest.raises(ValueError, match='not a ROS 2 type name'):
        message_class('Odometry')
