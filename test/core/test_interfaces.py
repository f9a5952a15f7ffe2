"""kin_ros.interfaces without ROS: type names, message_class's refusals, fields, discovery."""

from types import SimpleNamespace

import numpy as np
import pytest

from kin_ros.interfaces import InterfaceError, UnknownTypeError, message_class, split_type_name
from kin_ros.interfaces.definitions import message_definition, type_hash
from kin_ros.interfaces.discovery import TopicDiscovery
from kin_ros.interfaces.errors import DefinitionError
from kin_ros.interfaces.fields import from_transform_stamped
from kin_ros.interfaces.topics import (
    LEGACY_TF_STATIC_TOPIC,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TRANSFORM_TOPICS,
    is_static_transform_topic,
)
from kin_ros.interfaces.types import type_name_of


def test_type_names_split_and_refuse():
    assert split_type_name('nav_msgs/msg/Odometry') == ('nav_msgs', 'msg', 'Odometry')
    assert split_type_name(' geometry_msgs/Twist ') == ('geometry_msgs', 'msg', 'Twist')
    assert split_type_name('std_srvs/srv/SetBool_Event') == ('std_srvs', 'srv', 'SetBool_Event')
    for bad in ('Odometry', 'a/b/c/d', '', 'nav_msgs/msg/', '1pkg/msg/T', None):
        with pytest.raises(UnknownTypeError, match='expected pkg/msg/Type'):
            split_type_name(bad)


def test_message_class_says_what_is_missing():
    with pytest.raises(UnknownTypeError, match="no Python package 'nope_msgs' "
                       r'\(pip install ros-jazzy-nope-msgs'):
        message_class('nope_msgs/msg/Thing')
    # rclpy and the message packages are blocked in this session (or simply absent).
    with pytest.raises(InterfaceError):
        message_class('json/msg/JSONDecoder')   # a name read from a file: never the stdlib
    with pytest.raises(UnknownTypeError, match='not a ROS 2 interface package'):
        message_class('os/path/join')
    with pytest.raises(ValueError, match='not a ROS 2 type name'):
        message_class('Odometry')


def test_type_name_of_generated_and_foreign_classes():
    generated = type('Odometry', (), {'__module__': 'nav_msgs.msg._odometry'})
    event = type('SetBool_Event', (), {'__module__': 'std_srvs.srv._set_bool'})
    assert type_name_of(generated) == 'nav_msgs/msg/Odometry'
    assert type_name_of(generated()) == 'nav_msgs/msg/Odometry'
    assert type_name_of(event) == 'std_srvs/srv/SetBool_Event'
    assert type_name_of('geometry_msgs/Twist') == 'geometry_msgs/msg/Twist'
    with pytest.raises(UnknownTypeError, match='not a generated ROS 2 message class'):
        type_name_of(SimpleNamespace)


def test_definitions_without_ros():
    # TFMessage's text and type description are built in; the dependency comes from share/.
    text = message_definition('tf2_msgs/msg/TFMessage')
    assert text.startswith('geometry_msgs/TransformStamped[] transforms\n')
    assert '\nMSG: geometry_msgs/TransformStamped\n' in text
    # Jazzy's published hash (the .json in share/, or computed from the built-in description).
    assert type_hash('tf2_msgs/msg/TFMessage') == (
        'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087')
    with pytest.raises(DefinitionError, match='no definition for nope_msgs/msg/Thing'):
        message_definition('nope_msgs/msg/Thing')
    assert issubclass(DefinitionError, InterfaceError)


def test_transform_stamped_fields_are_read_duck_typed():
    half = np.sqrt(0.5)
    msg = SimpleNamespace(
        header=SimpleNamespace(frame_id='world', stamp=SimpleNamespace(sec=1797062931,
                                                                       nanosec=529518878)),
        child_frame_id='robot1/odom',
        transform=SimpleNamespace(translation=SimpleNamespace(x=0.0, y=1.0, z=0.0),
                                  rotation=SimpleNamespace(x=0.0, y=0.0, z=half, w=half)))
    T, parent, child, stamp_ns = from_transform_stamped(msg)
    assert (parent, child, stamp_ns) == ('world', 'robot1/odom', 1797062931529518878)
    # 90 degrees about z, then 1 m along y: x of the child is y of the parent.
    np.testing.assert_allclose(T.apply_point([1.0, 0.0, 0.0]), [0.0, 2.0, 0.0], atol=1e-12)


def test_transform_topics():
    assert (TF_TOPIC, TF_STATIC_TOPIC) == ('/tf', '/tf_static')
    assert TRANSFORM_TOPICS == ('/tf', '/tf_static', '/kin/tf', '/kin/tf_static')
    assert [is_static_transform_topic(t) for t in TRANSFORM_TOPICS] == [
        False, True, False, True]
    assert is_static_transform_topic(LEGACY_TF_STATIC_TOPIC)


class FakeGraph:
    """The graph methods of an rclpy Node, over a dict topic -> (types, publisher infos)."""

    def __init__(self, topics):
        self.topics = topics
        self.calls = []

    def get_topic_names_and_types(self):
        return [(name, list(types)) for name, (types, _) in self.topics.items()]

    def get_publishers_info_by_topic(self, topic):
        self.calls.append(topic)
        return list(self.topics[topic][1])

    def count_publishers(self, topic):
        return len(self.topics[topic][1]) if topic in self.topics else 0


def test_discovery_offers_wanted_topics_with_publishers_and_reports_lost_ones():
    pub = SimpleNamespace(qos_profile='offer-a', topic_type_hash='RIHS01_abc')
    other = SimpleNamespace(qos_profile='offer-b', topic_type_hash='')
    graph = FakeGraph({
        '/odom': (['nav_msgs/msg/Odometry'], [pub, other]),
        '/cmd_vel': (['geometry_msgs/msg/Twist'], []),          # only subscribers so far
        '/rosout': (['rcl_interfaces/msg/Log'], [pub]),          # not wanted
        '/both': (['a/msg/A', 'b/msg/B'], [other]),
    })
    discovery = TopicDiscovery(graph, lambda t: t != '/rosout')
    change = discovery.poll()
    assert [(o.name, o.types) for o in change.offers] == [
        ('/odom', ('nav_msgs/msg/Odometry',)), ('/both', ('a/msg/A', 'b/msg/B'))]
    odom = change.offers[0]
    assert odom.offers == ['offer-a', 'offer-b'] and odom.type_hash == 'RIHS01_abc'
    assert change.offers[1].type_hash is None
    assert change.lost == [] and '/rosout' not in graph.calls

    # Held topics are not offered again; with report_lost, the held ones that lost every
    # publisher or left the graph are reported.
    graph.topics['/cmd_vel'] = (['geometry_msgs/msg/Twist'], [other])
    graph.topics['/both'] = (['a/msg/A', 'b/msg/B'], [])
    del graph.topics['/odom']
    change = discovery.poll({'/odom', '/both'}, report_lost=True)
    assert [o.name for o in change.offers] == ['/cmd_vel']
    assert sorted(change.lost) == ['/both', '/odom']
    assert discovery.poll({'/odom'}).lost == []   # not asked for
