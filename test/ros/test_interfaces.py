"""kin_ros.interfaces with the message packages: message_class, QoS adapted to offers, fields."""

import copy

from geometry_msgs.msg import TransformStamped, Twist
import numpy as np
import pytest
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPresetProfiles,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.topic_endpoint_info import TopicEndpointInfo
from std_srvs.srv import SetBool

from kin_ros.geometry import Quaternion, Transform
from kin_ros.interfaces import UnknownTypeError, get_message_class, message_class
from kin_ros.interfaces.fields import from_transform_stamped
from kin_ros.interfaces.qos import adapt_to_offers
from kin_ros.nodes.mcap_record import SUBSCRIPTION_DEPTH, request_qos
from kin_ros.ros.conversions import to_transform_stamped
from kin_ros.ros.qos import tf_qos, tf_static_qos


def test_message_class_is_the_one_lookup():
    assert message_class('geometry_msgs/msg/Twist') is Twist
    assert get_message_class is message_class
    # Service events as rosbag2 records them: nested classes of the service.
    assert message_class('std_srvs/srv/SetBool_Event') is SetBool.Event
    assert message_class('std_srvs/srv/SetBool_Request') is SetBool.Request
    with pytest.raises(UnknownTypeError, match="std_srvs has no message 'SetBool'"):
        message_class('std_srvs/srv/SetBool')   # a service is not a message
    with pytest.raises(UnknownTypeError, match='did you mean geometry_msgs/msg/Twist'):
        message_class('geometry_msgs/msg/Twst')


def offer(reliability, durability, depth=7):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


def info(qos):
    return TopicEndpointInfo(node_name='pub', topic_type='std_msgs/msg/String', qos_profile=qos)


def test_qos_matches_every_offer():
    R, B = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
    T, V = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE
    assert adapt_to_offers([]) is None
    latched = adapt_to_offers([offer(R, T), info(offer(R, T))], depth=100, latched_depth=5)
    assert (latched.reliability, latched.durability, latched.depth) == (R, T, 5)
    mixed = adapt_to_offers([offer(R, T), offer(B, T)], depth=100, latched_depth=5)
    assert (mixed.reliability, mixed.durability, mixed.depth) == (B, T, 5)
    volatile = adapt_to_offers([info(offer(R, T)), info(offer(R, V))], depth=100,
                               latched_depth=5)
    assert (volatile.reliability, volatile.durability, volatile.depth) == (R, V, 100)
    # The recorder's request: keep last 1000 whatever the offers.
    recorder = request_qos([tf_static_qos(), tf_qos()])
    assert (recorder.reliability, recorder.durability, recorder.depth) == (
        R, V, SUBSCRIPTION_DEPTH)
    assert request_qos([]) is None


def test_qos_adapts_a_base_profile_without_changing_it():
    # ros2cli's echo: the --qos-profile preset, adapted; rclpy's presets are shared objects.
    preset = QoSPresetProfiles.get_from_short_key('sensor_data')
    before = copy.copy(preset)
    adapted = adapt_to_offers([info(tf_static_qos())], preset)
    assert adapted.reliability == ReliabilityPolicy.RELIABLE
    assert adapted.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert adapted.depth == preset.depth == before.depth
    assert (preset.reliability, preset.durability) == (before.reliability, before.durability)


def test_fields_read_generated_messages_as_the_conversions_write_them():
    T = Transform(Quaternion.from_axis_angle([0.3, -0.2, 0.9], 1.1), [1.5, -2.0, 0.25])
    msg = to_transform_stamped(T, 'world', 'robot1/odom', 1797062931529518878)
    assert isinstance(msg, TransformStamped)
    back, parent, child, stamp_ns = from_transform_stamped(msg)
    assert (parent, child, stamp_ns) == ('world', 'robot1/odom', 1797062931529518878)
    np.testing.assert_allclose(back.matrix(), T.matrix(), atol=1e-12)
