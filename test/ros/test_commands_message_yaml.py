"""Message <-> YAML (kin_ros.interfaces.message_yaml) on the installed message classes.

Every message type the package uses, filled in every field with random values, goes to YAML
(as ``kin_ros topic echo`` prints it) and back (as ``kin_ros topic pub`` reads it) unchanged;
also after a CDR round trip (float32 rounding). The fast emitter is held equal to PyYAML's
dump of the same data (which is what ros2cli prints) on every installed message type.
"""

import importlib
import random

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser import definition as idl
from sensor_msgs.msg import JointState
import yaml

from kin_ros.interfaces import (
    MessageValueError,
    UnknownTypeError,
    get_message_class,
    message_from_yaml,
    message_to_csv,
    message_to_ordereddict,
    message_to_yaml,
    select_field,
    set_message_fields,
    type_name_of,
)
from kin_ros.interfaces.message_yaml import reference_yaml, walk_types

#: Every message type kin_ros publishes, subscribes, records or converts.
USED = ['nav_msgs/msg/Odometry', 'geometry_msgs/msg/Twist', 'geometry_msgs/msg/TwistStamped',
        'geometry_msgs/msg/TransformStamped', 'geometry_msgs/msg/PoseWithCovarianceStamped',
        'geometry_msgs/msg/PoseStamped', 'sensor_msgs/msg/JointState',
        'rosgraph_msgs/msg/Clock', 'nav_msgs/msg/Path', 'visualization_msgs/msg/Marker',
        'visualization_msgs/msg/MarkerArray', 'rcl_interfaces/msg/ParameterEvent',
        'rcl_interfaces/msg/Log', 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time',
        'tf2_msgs/msg/TFMessage']

PACKAGES = ['builtin_interfaces', 'std_msgs', 'geometry_msgs', 'nav_msgs', 'sensor_msgs',
            'visualization_msgs', 'rcl_interfaces', 'rosgraph_msgs', 'tf2_msgs',
            'diagnostic_msgs', 'shape_msgs', 'trajectory_msgs', 'stereo_msgs', 'actionlib_msgs',
            'unique_identifier_msgs', 'lifecycle_msgs', 'action_msgs', 'statistics_msgs',
            'type_description_interfaces', 'service_msgs']

_INT = {f'int{b}': (-(2 ** (b - 1)), 2 ** (b - 1) - 1) for b in (8, 16, 32, 64)}
_INT.update({f'uint{b}': (0, 2 ** b - 1) for b in (8, 16, 32, 64)})


def _installed_types() -> list[str]:
    names = []
    for package in PACKAGES:
        try:
            module = importlib.import_module(f'{package}.msg')
        except ImportError:
            continue
        names += [f'{package}/msg/{n}' for n in dir(module)
                  if not n.startswith('_') and hasattr(getattr(module, n),
                                                       'get_fields_and_field_types')]
    return sorted(names)


def _tf2_or_skip(type_name: str) -> type:
    try:
        return get_message_class(type_name)
    except UnknownTypeError:
        pytest.skip(f'{type_name} is not built into this .venv (tf2_msgs missing)')


def _random_value(t, rng: random.Random, depth: int):
    if isinstance(t, idl.AbstractNestedType):
        if isinstance(t, idl.Array):
            n = t.size
        elif isinstance(t, idl.BoundedSequence):
            n = rng.randint(0, t.maximum_size)
        else:
            n = rng.randint(0, 3 if depth < 2 else 1)
        return [_random_value(t.value_type, rng, depth + 1) for _ in range(n)]
    if isinstance(t, idl.NamespacedType):
        cls = getattr(importlib.import_module('.'.join(t.namespaces)), t.name)
        return _random_message(cls, rng, depth + 1)
    if isinstance(t, (idl.AbstractString, idl.AbstractWString)):
        alphabet = 'abc XYZ/_-:#\'"é01.'
        limit = t.maximum_size if t.has_maximum_size() else 12
        return ''.join(rng.choice(alphabet) for _ in range(rng.randint(0, limit)))
    name = t.typename
    if name == 'boolean':
        return rng.random() < 0.5
    if name in _INT:
        low, high = _INT[name]
        return rng.choice([low, high, 0, rng.randint(low, high)])
    if name == 'float':
        return float(rng.choice([0.0, -1.5, 0.25, 1e-7, 3.0e38]))
    if name in ('double', 'long double'):
        return rng.choice([0.0, -0.0, 1e17, 1e-300, rng.uniform(-1e3, 1e3)])
    if name == 'octet':
        return bytes([rng.randint(0, 255)])
    if name in ('char', 'wchar'):
        return chr(rng.randint(32, 126))
    raise AssertionError(f'no sample for {name}')


def _random_message(cls, rng: random.Random, depth: int = 0):
    msg = cls()
    for name, t in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, name, _random_value(t, rng, depth))
    return msg


def _round_trip(msg):
    text = message_to_yaml(msg)
    back, setters = message_from_yaml(type(msg), text)
    assert not setters
    return text, back


@pytest.mark.parametrize('type_name', USED)
def test_every_used_type_round_trips_through_echo_and_pub_yaml(type_name):
    cls = _tf2_or_skip(type_name) if type_name.startswith('tf2') else get_message_class(type_name)
    rng = random.Random(type_name)
    for _ in range(5):
        msg = _random_message(cls, rng)
        text, back = _round_trip(msg)
        assert back == msg, text
        # Over the wire float32 fields are rounded: what echo prints of that is exact too.
        wire = deserialize_message(serialize_message(msg), cls)
        assert _round_trip(wire)[1] == wire


@pytest.mark.parametrize('type_name', _installed_types())
def test_every_installed_type_round_trips_and_matches_pyyaml(type_name):
    cls = get_message_class(type_name)
    assert type_name_of(cls) == type_name
    msg = _random_message(cls, random.Random(type_name))
    data = message_to_ordereddict(msg)
    assert message_to_yaml(msg) == reference_yaml(data)
    for limit in (0, 1, 3):     # truncated strings and arrays, as echo --truncate-length
        assert message_to_yaml(msg, truncate_length=limit) == reference_yaml(
            message_to_ordereddict(msg, truncate_length=limit))
    assert message_from_yaml(cls, message_to_yaml(msg))[0] == msg


def test_odometry_yaml_is_ros2_topic_echo_output():
    odom = Odometry()
    odom.header.stamp = Time(sec=12, nanosec=500)
    odom.header.frame_id = 'robot1/odom'
    odom.child_frame_id = 'robot1/base_link'
    odom.pose.pose.position.x = 1.25
    odom.twist.twist.angular.z = -1e-05
    text = message_to_yaml(odom)
    assert text.startswith('header:\n  stamp:\n    sec: 12\n    nanosec: 500\n'
                           '  frame_id: robot1/odom\nchild_frame_id: robot1/base_link\n'
                           'pose:\n  pose:\n    position:\n      x: 1.25\n')
    assert '  covariance:\n  - 0.0\n' in text
    assert '    angular:\n      x: 0.0\n      y: 0.0\n      z: -1.0e-05\n' in text
    assert yaml.safe_load(text)['pose']['covariance'] == [0.0] * 36


def test_truncation_no_arr_no_str_and_bytes():
    joints = JointState(name=['a', 'b', 'c'], position=[1.0, 2.0, 3.0])
    joints.header.frame_id = 'x' * 10
    d = message_to_ordereddict(joints, truncate_length=2)
    assert d['name'] == ['a', 'b', '...']
    assert d['position'] == [1.0, 2.0, '...']
    assert d['header']['frame_id'] == 'xx...'
    d = message_to_ordereddict(joints, no_arr=True, no_str=True)
    assert d['position'] == '<sequence type: double, length: 3>'
    assert d['header']['frame_id'] == '<string length: <10>>'
    uuid = get_message_class('unique_identifier_msgs/msg/UUID')(uuid=list(range(16)))
    assert message_to_ordereddict(uuid)['uuid'] == list(range(16))
    assert message_to_ordereddict(uuid, no_arr=True)['uuid'] == '<array type: uint8[16]>'


def test_csv_and_field_selection():
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.2, -0.5
    assert message_to_csv(twist) == '0.2,0.0,0.0,0.0,0.0,-0.5'
    odom = Odometry()
    odom.pose.pose.position.y = 3.0
    assert select_field(odom, 'pose.pose.position').y == 3.0
    assert select_field(odom, 'header.frame_id') == ''
    with pytest.raises(MessageValueError, match="pose has no field 'pos' "
                                                r'\(fields: pose, covariance\)'):
        select_field(odom, 'pose.pos')
    with pytest.raises(MessageValueError, match='is not a message'):
        select_field(odom, 'child_frame_id.x')


def test_pub_yaml_fills_the_message_and_times():
    twist, setters = message_from_yaml('geometry_msgs/msg/Twist',
                                       '{linear: {x: 0.2}, angular: {z: 1}}')
    assert (twist.linear.x, twist.angular.z, setters) == (0.2, 1.0, [])
    assert isinstance(twist.angular.z, float)
    odom, setters = message_from_yaml(Odometry, 'header: auto\nchild_frame_id: base',
                                      expand_header_auto=True)
    assert len(setters) == 1 and odom.child_frame_id == 'base'
    setters[0](Time(sec=5, nanosec=6))
    assert odom.header.stamp == Time(sec=5, nanosec=6)
    clock, setters = message_from_yaml('rosgraph_msgs/msg/Clock', '{clock: now}',
                                       expand_time_now=True)
    setters[0](Time(sec=7))
    assert clock.clock.sec == 7
    # Without the flags 'auto' and 'now' are values like any other: they do not fit.
    with pytest.raises(MessageValueError, match="field 'header'"):
        message_from_yaml(Odometry, 'header: auto')
    empty, _ = message_from_yaml(Twist, '')
    assert empty == Twist()


@pytest.mark.parametrize('text, field, problem', [
    ('{linear: {x: fast}}', 'linear.x', 'expected a number'),
    ('{linear: {q: 1}}', 'linear.q', 'no such field'),
    ('{lienar: {x: 1}}', 'lienar', "did you mean 'linear'"),
    ('{linear: 3}', 'linear', 'expected a mapping'),
    ('{linear: {x: true}}', 'linear.x', 'expected a number'),
])
def test_twist_yaml_errors_name_the_field(text, field, problem):
    with pytest.raises(MessageValueError, match=problem) as err:
        message_from_yaml(Twist, text)
    assert err.value.field == field
    assert str(err.value).startswith(f"field '{field}': ")


def test_value_errors_of_other_types():
    cases = [
        (Odometry, '{pose: {covariance: [1, 2]}}', 'pose.covariance',
         'expected exactly 36 values, got 2'),
        (JointState, '{name: [a, 3]}', 'name[1]', 'expected a string'),
        (JointState, '{header: {stamp: {sec: 2147483648}}}', 'header.stamp.sec',
         'out of the range of int32'),
        (JointState, '{header: {stamp: {nanosec: -1}}}', 'header.stamp.nanosec',
         'out of the range of uint32'),
        (JointState, '{header: {stamp: {sec: 1.5}}}', 'header.stamp.sec',
         'expected an integer'),
        (get_message_class('std_msgs/msg/ColorRGBA'), '{r: 1.0e+39}', 'r',
         'out of the range of float32'),
        (get_message_class('std_msgs/msg/Bool'), '{data: 1}', 'data', 'expected true or false'),
    ]
    for cls, text, field, problem in cases:
        with pytest.raises(MessageValueError, match=problem) as err:
            message_from_yaml(cls, text)
        assert err.value.field == field, text
    with pytest.raises(MessageValueError, match='not valid YAML at column'):
        message_from_yaml(Twist, '{linear: {x: 1')
    with pytest.raises(MessageValueError, match='expected a mapping'):
        set_message_fields(Twist(), [1, 2])


def test_octet_and_byte_strings():
    cls = get_message_class('std_msgs/msg/Byte')
    msg, _ = message_from_yaml(cls, '{data: 7}')
    assert msg.data == b'\x07'
    text = message_to_yaml(msg)
    assert text == 'data: "\\a"\n'
    assert message_from_yaml(cls, text)[0] == msg
    image = get_message_class('sensor_msgs/msg/CompressedImage')(data=[0, 200, 255])
    assert message_from_yaml(type(image), message_to_yaml(image))[0] == image


def test_unknown_types_are_one_line():
    with pytest.raises(UnknownTypeError, match="no Python package 'nope_msgs'"):
        get_message_class('nope_msgs/msg/Twist')
    with pytest.raises(UnknownTypeError, match='did you mean geometry_msgs/msg/Twist'):
        get_message_class('geometry_msgs/msg/Twst')
    with pytest.raises(UnknownTypeError, match='expected pkg/msg/Type'):
        get_message_class('Twist')
    assert get_message_class('geometry_msgs/Twist') is Twist


def test_walk_types_finds_nested_classes():
    names = {type_name_of(c) for c in walk_types(Odometry)}
    assert names == {'nav_msgs/msg/Odometry', 'std_msgs/msg/Header',
                     'builtin_interfaces/msg/Time', 'geometry_msgs/msg/PoseWithCovariance',
                     'geometry_msgs/msg/Pose', 'geometry_msgs/msg/Point',
                     'geometry_msgs/msg/Quaternion', 'geometry_msgs/msg/TwistWithCovariance',
                     'geometry_msgs/msg/Twist', 'geometry_msgs/msg/Vector3'}
