"""The pure parts of the kin_ros commands, with rclpy and the message packages blocked.

Close-name suggestions, ``topic hz``/``bw`` statistics and their output lines, the nesting of
``param dump``, and message <-> YAML on a hand-made message class (rosidl_parser types only):
``kin_ros.interfaces`` and the command parsers must work without ROS.
"""

import math
import subprocess
import sys
import textwrap
import types

import numpy as np
import pytest

from kin_ros.commands.common import (
    BwWindow,
    CommandError,
    HzWindow,
    absolute_node_name,
    close_names,
    format_bw,
    split_node_name,
    unknown,
)
from kin_ros.commands.param import nest_parameters
from kin_ros.interfaces import MessageValueError, message_from_yaml, message_to_yaml
from kin_ros.interfaces.message_yaml import message_to_ordereddict, reference_yaml

TOPICS = ['/robot1/odom', '/robot1/cmd_vel', '/robot1/path', '/robot1/markers', '/car1/odom',
          '/tf', '/tf_static', '/parameter_events', '/rosout']


def test_close_names_prefer_spelling_then_the_same_last_part():
    assert close_names('/robot1/odm', TOPICS) == ['/robot1/odom']
    assert close_names('/odom', TOPICS) == ['/car1/odom', '/robot1/odom']
    assert close_names('/robot2/cmd_vel', TOPICS) == ['/robot1/cmd_vel']
    assert close_names('/nothing_alike', TOPICS) == []


def test_unknown_names_are_one_line_with_a_hint():
    err = unknown('topic', '/robot1/odm', TOPICS)
    assert str(err) == "Unknown topic '/robot1/odm' (did you mean /robot1/odom?)"
    assert '9 topics exist' in str(unknown('topic', '/zzz', TOPICS))
    assert 'is anything running' in str(unknown('node', '/sim', []))
    assert '\n' not in str(err)


def test_node_names():
    assert absolute_node_name('robot1/sim') == '/robot1/sim'
    assert absolute_node_name('/sim') == '/sim'
    assert split_node_name('/robot1/sim') == ('/robot1', 'sim')
    assert split_node_name('sim') == ('/', 'sim')
    assert split_node_name('/a/b/c') == ('/a/b', 'c')


def test_hz_statistics_are_ros2_topic_hz_on_the_intervals():
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.normal(0.02, 0.002, 400)) * 1e9
    window = HzWindow(10000)
    for t in times.astype(np.int64):
        window.add(int(t))
    deltas = np.diff(times.astype(np.int64))
    rate, low, high, std, n = window.stats()
    assert n == len(deltas) == 399
    assert rate == pytest.approx(1e9 / deltas.mean(), rel=1e-12)
    assert low == pytest.approx(deltas.min() * 1e-9) and high == pytest.approx(deltas.max() * 1e-9)
    assert std == pytest.approx(deltas.std() * 1e-9, rel=1e-9)
    # A short window keeps only the last intervals.
    short = HzWindow(10)
    for t in times.astype(np.int64):
        short.add(int(t))
    assert short.stats()[4] == 10
    assert short.stats()[0] == pytest.approx(1e9 / deltas[-10:].mean())


def test_hz_reports_once_per_second_of_messages_in_ros2s_format():
    window = HzWindow()
    lines = []
    for i in range(251):                       # 5 s at exactly 50 Hz
        window.add(1_000_000_000 + i * 20_000_000)
        text = window.report()
        if text is not None:
            lines.append(text)
    # The second message arms the report; then one each second of message time.
    assert [line.rsplit(' ', 1)[1] for line in lines] == ['51', '101', '151', '201']
    assert lines[-1] == ('average rate: 50.000\n\tmin: 0.020s max: 0.020s std dev: 0.00000s '
                         'window: 201')
    assert window.report() is None             # nothing new since
    window.add(500)                            # time went back (/clock reset): start again
    assert window.stats() is None


def test_bw_lines_use_the_unit_of_the_rate():
    assert format_bw(500.0, 10, 50.0, 40, 60) == (
        '500 B/s from 10 messages\n\tMessage size mean: 50 B min: 40 B max: 60 B')
    assert format_bw(36500.0, 50, 730.0, 730, 730) == (
        '36.50 KB/s from 50 messages\n\tMessage size mean: 0.73 KB min: 0.73 KB max: 0.73 KB')
    assert format_bw(2.5e6, 100, 25000.0, 1, 50000).startswith('2.50 MB/s from 100 messages')
    window = BwWindow(3)
    assert window.report(10) is None
    for i in range(5):
        window.add(i * 100_000_000, 100 + 10 * i)
    # The last three samples (t = 0.2, 0.3, 0.4 s) over 0.2 .. 0.5 s: 390 bytes / 0.3 s.
    assert window.report(500_000_000) == ('1.30 KB/s from 3 messages\n\tMessage size mean: '
                                          '0.13 KB min: 0.12 KB max: 0.14 KB')
    with pytest.raises(ValueError):
        HzWindow(0)


def test_param_dump_nests_dotted_names():
    flat = {'linear.x.max_velocity': math.nan, 'linear.x.max_jerk': 1.0, 'wheel_radius': 0.05,
            'a': 1, 'a.b': 2, 'use_sim_time': False}
    assert nest_parameters(flat) == {
        'a': 1, 'a.b': 2, 'use_sim_time': False, 'wheel_radius': 0.05,
        'linear': {'x': {'max_jerk': 1.0, 'max_velocity': flat['linear.x.max_velocity']}}}


def _fake_messages():
    """Make a package ``fake_msgs`` with two message classes from rosidl_parser types."""
    from rosidl_parser import definition as idl

    module = types.ModuleType('fake_msgs.msg')

    class _Base:
        FIELDS: dict = {}

        def __init__(self):
            for name, (_, default) in self.FIELDS.items():
                setattr(self, name, default())

        @classmethod
        def get_fields_and_field_types(cls):
            return {name: label for name, (label, _) in cls.FIELDS.items()}

        def __eq__(self, other):
            return type(self) is type(other) and all(
                np.array_equal(getattr(self, n), getattr(other, n)) for n in self.FIELDS)

    class Inner(_Base):
        FIELDS = {'x': ('double', float), 'flag': ('boolean', bool)}
        SLOT_TYPES = (idl.BasicType('double'), idl.BasicType('boolean'))

    inner_type = idl.NamespacedType(['fake_msgs', 'msg'], 'Inner')

    class Outer(_Base):
        FIELDS = {'name': ('string', str), 'count': ('uint8', int),
                  'values': ('double[3]', lambda: np.zeros(3)),
                  'inner': ('fake_msgs/Inner', Inner),
                  'items': ('sequence<fake_msgs/Inner>', list)}
        SLOT_TYPES = (idl.UnboundedString(), idl.BasicType('uint8'),
                      idl.Array(idl.BasicType('double'), 3), inner_type,
                      idl.UnboundedSequence(inner_type))

    for cls in (Inner, Outer):
        cls.__module__ = 'fake_msgs.msg'
        setattr(module, cls.__name__, cls)
    package = types.ModuleType('fake_msgs')
    package.msg = module
    sys.modules['fake_msgs'] = package
    sys.modules['fake_msgs.msg'] = module
    return Outer, Inner


def test_message_yaml_works_on_any_rosidl_class_without_ros():
    Outer, Inner = _fake_messages()
    msg, _ = message_from_yaml('fake_msgs/msg/Outer', textwrap.dedent("""
        name: 'yes'
        count: 255
        values: [1, 2.5, -3]
        inner: {x: 0.5, flag: true}
        items: [{x: 1.0}, {flag: true}]
    """))
    assert msg.count == 255 and list(msg.values) == [1.0, 2.5, -3.0]
    assert msg.inner.x == 0.5 and [i.x for i in msg.items] == [1.0, 0.0]
    text = message_to_yaml(msg)
    assert text == reference_yaml(message_to_ordereddict(msg))
    assert text == textwrap.dedent("""\
        name: 'yes'
        count: 255
        values:
        - 1.0
        - 2.5
        - -3.0
        inner:
          x: 0.5
          flag: true
        items:
        - x: 1.0
          flag: false
        - x: 0.0
          flag: true
        """)
    assert message_from_yaml(Outer, text)[0] == msg
    with pytest.raises(MessageValueError, match=r"field 'count': 256 is out of the range of "
                                                r'uint8 \[0, 255\]'):
        message_from_yaml(Outer, 'count: 256')
    with pytest.raises(MessageValueError, match=r"field 'items\[1\]\.flag': expected true"):
        message_from_yaml(Outer, 'items: [{}, {flag: 2}]')


def test_interfaces_and_command_parsers_import_without_ros():
    code = textwrap.dedent("""
        import sys
        for name in ('rclpy', 'geometry_msgs', 'nav_msgs', 'std_msgs', 'builtin_interfaces',
                     'rcl_interfaces', 'sensor_msgs'):
            sys.modules[name] = None
        import kin_ros.interfaces, kin_ros.commands
        from kin_ros.cli import build_parser
        ns = build_parser().parse_args(['topic', 'echo', '/robot1/odom', '--once',
                                        '--qos-reliability', 'best_effort'])
        assert ns.once and ns.qos_reliability == 'best_effort'
        ns = build_parser().parse_args(['topic', 'pub', '/cmd_vel', 'geometry_msgs/msg/Twist',
                                        '{linear: {x: 0.2}}', '-r', '10', '-t', '3'])
        assert (ns.rate, ns.times, ns.values) == (10.0, 3, '{linear: {x: 0.2}}')
        ros = sorted(m for m in sys.modules if m.startswith('rclpy') and sys.modules[m])
        assert not ros, ros
        print('ok')
    """)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'


class _Future:
    def __init__(self, answer):
        self.answer = answer

    def done(self) -> bool:
        return self.answer is not None

    def exception(self):
        return None

    def result(self):
        return self.answer


class _DroppingClient:
    """A service client whose first ``drops`` requests get no answer (a lost response)."""

    def __init__(self, drops: int):
        self.drops, self.sent, self.removed = drops, 0, 0

    def service_is_ready(self) -> bool:
        return True

    def call_async(self, request):
        self.sent += 1
        return _Future(None if self.sent <= self.drops else f'answer to {request}')

    def remove_pending_request(self, future) -> None:
        self.removed += 1


class _FakeCli:
    def __init__(self, client):
        self.client = client
        self.node = self
        self.waited: list[float] = []

    def create_client(self, srv_type, name):
        return self.client

    def spin_until(self, done, timeout):
        self.waited.append(timeout)
        return done()

    def spin_future(self, future, timeout):
        return self.spin_until(future.done, timeout)


def test_a_parameter_request_without_an_answer_is_sent_again_until_the_timeout(monkeypatch):
    from kin_ros.commands import param_client as param
    client = _DroppingClient(drops=2)
    cli = _FakeCli(client)
    assert param.ParamClient(cli, '/sim', 10.0).call(None, 'get_parameters', 'get') == \
        'answer to get'
    assert (client.sent, client.removed) == (3, 2)
    assert all(0 < w <= param.RESEND_S for w in cli.waited[1:])
    # Never answered: the one-line error once the timeout has passed.
    clock = iter(range(0, 1000, 3))
    monkeypatch.setattr(param.time, 'monotonic', lambda: float(next(clock)))
    silent = _DroppingClient(drops=10**6)
    with pytest.raises(CommandError, match=r"node '/sim' did not answer /sim/get_parameters "
                       r'within 10 s'):
        param.ParamClient(_FakeCli(silent), '/sim', 10.0).call(None, 'get_parameters', 'get')
    assert 2 <= silent.sent <= 5
