"""Each use of rclpy/rosidl below their public API (kin_ros.ros.rclpy_internals), checked.

One test per touch: each asserts the behaviour the touch relies on, so that an rclpy or rosidl
release that changes it fails here, not in a running robot.
"""

import threading
import time

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Quaternion as QuaternionMsg
from geometry_msgs.msg import Transform as TransformMsg
from geometry_msgs.msg import TransformStamped, Vector3
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.msg import ParameterEvent
import rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header, Int32

from kin_ros.ros.rclpy_internals import (
    PolledGroup,
    RCLError,
    SubscriptionPoller,
    UnknownROSArgsError,
    declare_quietly,
    detach_time_source,
    drain,
    raw_publisher,
    stop_executor_threads,
    transform_stamped,
    transform_stamped_values,
)

from conftest import wait_for

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope='module')
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def node(context, request):
    name = 'internals_' + ''.join(c if c.isalnum() else '_' for c in request.node.name)[:40]
    n = rclpy.create_node(name, context=context, start_parameter_services=False,
                          enable_rosout=False)
    yield n
    n.destroy_node()


def _queued(node, topic, count, msg_type=Int32, raw=False):
    """Return a polled subscription of ``topic`` holding ``Int32(0..count-1)``, its publisher."""
    sub = node.create_subscription(msg_type, topic, lambda *a: None, RELIABLE, raw=raw,
                                   callback_group=PolledGroup())
    pub = node.create_publisher(msg_type, topic, RELIABLE)
    assert wait_for(lambda: pub.get_subscription_count() == 1)
    for i in range(count):
        pub.publish(Int32(data=i))
    # Reliable: every message acknowledged is in the subscription's queue.
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    return sub, pub


# -- messages through rosidl's slots --------------------------------------------------------

def _fields(msg):
    """Every field of a message, recursively, through the public properties."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {f: _fields(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    return (type(msg), msg)


def test_the_slots_filled_are_every_slot_of_the_generated_classes():
    # transform_stamped fills _<field> of each class and _check_fields: a field added,
    # renamed or stored elsewhere by rosidl leaves a slot unset (or sets a dead one).
    for cls in (TimeMsg, Header, Vector3, QuaternionMsg, TransformMsg, TransformStamped):
        expected = {'_' + f for f in cls.get_fields_and_field_types()} | {'_check_fields'}
        assert set(cls.__slots__) == expected, cls


# No NUL: CDR strings end at one (a round trip cuts either message there).
ids = st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
              max_size=12)
reals = st.floats(allow_nan=False, width=64)


@settings(max_examples=200, deadline=None)
@given(sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 999_999_999),
       parent=ids, child=ids, values=st.tuples(*[reals] * 7))
def test_a_message_built_through_the_slots_is_the_constructors_message(
        sec, nanosec, parent, child, values):
    tx, ty, tz, qx, qy, qz, qw = values
    fast = transform_stamped(sec, nanosec, parent, child, tx, ty, tz, qx, qy, qz, qw)
    built = TransformStamped(
        header=Header(stamp=TimeMsg(sec=sec, nanosec=nanosec), frame_id=parent),
        child_frame_id=child,
        transform=TransformMsg(translation=Vector3(x=tx, y=ty, z=tz),
                               rotation=QuaternionMsg(x=qx, y=qy, z=qz, w=qw)))
    assert fast == built
    assert _fields(fast) == _fields(built)
    assert repr(fast) == repr(built)
    data = serialize_message(fast)
    assert data == serialize_message(built)
    assert deserialize_message(data, TransformStamped) == built
    # Read back through the slots: the same values as through the properties.
    assert transform_stamped_values(built) == (
        (qw, qx, qy, qz, tx, ty, tz), parent, child, sec * 1_000_000_000 + nanosec)
    # The message stays an ordinary one: its setters work and check as usual.
    fast.header.frame_id = 'other'
    fast.transform.translation.x = 1.5
    assert (fast.header.frame_id, fast.transform.translation.x) == ('other', 1.5)


def test_reading_the_slots_of_another_object_says_none():
    class Lookalike:
        transform = header = child_frame_id = None
    assert transform_stamped_values(Lookalike()) is None


# -- subscriptions: polled group, poller, drain ---------------------------------------------

def test_the_executor_never_waits_on_or_takes_a_polled_subscription(node):
    taken_by_executor = []
    sub = node.create_subscription(Int32, 'internals_polled', taken_by_executor.append,
                                   RELIABLE, callback_group=PolledGroup())
    pub = node.create_publisher(Int32, 'internals_polled', RELIABLE)
    assert wait_for(lambda: pub.get_subscription_count() == 1)
    for i in range(20):
        pub.publish(Int32(data=i))
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        assert executor.can_execute(sub) is False
        # With 20 messages queued the executor sleeps its timeouts: the subscription is not
        # in its wait set (in it, the wait would return at once and the loop burn the CPU).
        wall, cpu = time.monotonic(), time.thread_time()
        while time.monotonic() - wall < 1.0:
            executor.spin_once(timeout_sec=0.1)
        wall, cpu = time.monotonic() - wall, time.thread_time() - cpu
    finally:
        executor.remove_node(node)
        executor.shutdown()
    assert taken_by_executor == []
    assert cpu < 0.25 * wall, f'the executor spun {cpu:.2f} s of CPU in {wall:.2f} s'
    got = []
    assert drain(sub, lambda msg, info: got.append(msg.data), 100, context=node.context) == 20
    assert got == list(range(20))


def test_drain_takes_the_backlog_in_order_within_its_limit_and_budget(node):
    sub, _ = _queued(node, 'internals_drain', 30)
    got, infos = [], []

    def take(msg, info):
        got.append(msg.data)
        infos.append(info)
    assert drain(sub, take, 10, context=node.context) == 10
    assert drain(sub, take, 1, context=node.context, budget_s=0.0) == 1
    assert drain(sub, take, 1000, context=node.context) == 19
    assert drain(sub, take, 1000, context=node.context) == 0
    assert got == list(range(30))
    # rclpy's message info: the middleware's stamps in ns.
    assert all(i['source_timestamp'] > 0 and i['received_timestamp'] >= i['source_timestamp']
               for i in infos)


def test_drain_of_a_raw_subscription_gives_the_cdr_bytes(node):
    sub, _ = _queued(node, 'internals_raw', 3, raw=True)
    got = []
    assert drain(sub, lambda data, info: got.append(data), 10, context=node.context) == 3
    assert got == [serialize_message(Int32(data=i)) for i in range(3)]


def test_drain_ends_quietly_on_a_subscription_destroyed_at_shutdown():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    n = rclpy.create_node('internals_shutdown', context=ctx, start_parameter_services=False,
                          enable_rosout=False)
    sub, _ = _queued(n, 'internals_shutdown', 2)
    destroyed, _ = _queued(n, 'internals_destroyed', 2)
    n.destroy_subscription(destroyed)
    assert drain(destroyed, lambda *a: None, 10, context=ctx) == 0
    rclpy.shutdown(context=ctx)
    n.destroy_node()
    assert drain(sub, lambda *a: None, 10, context=ctx) == 0


class _FailingHandle:
    """A subscription handle whose take fails as rcl's does (``RCLError``)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def take_message(self, msg_type, raw):
        raise RCLError('failed to take')


class _FailingTake:
    """A subscription with that handle, for drain's own rule on failures."""

    msg_type, raw, handle = Int32, False, _FailingHandle()


def test_a_failing_take_raises_while_the_context_is_up_and_ends_the_drain_after(context):
    with pytest.raises(RCLError, match='failed to take'):
        drain(_FailingTake(), lambda *a: None, 10, context=context)
    down = rclpy.Context()
    rclpy.init(context=down)
    rclpy.shutdown(context=down)
    assert drain(_FailingTake(), lambda *a: None, 10, context=down) == 0


def test_the_poller_names_the_subscriptions_with_messages_queued(context, node):
    quiet = node.create_subscription(Int32, 'internals_quiet', lambda m: None, RELIABLE,
                                     callback_group=PolledGroup())
    busy, pub = _queued(node, 'internals_busy', 2)
    poller = SubscriptionPoller([quiet, busy], context)
    assert poller.ready(0) == [busy]
    drain(busy, lambda *a: None, 10, context=context)
    started = time.monotonic()
    assert poller.ready(200_000_000) == []          # waits its timeout, then nothing
    assert time.monotonic() - started >= 0.15
    pub.publish(Int32(data=7))
    assert wait_for(lambda: poller.ready(100_000_000) == [busy])


# -- publishing CDR bytes --------------------------------------------------------------------

def test_raw_publisher_sends_the_serialised_message(node):
    sub = node.create_subscription(Odometry, 'internals_odom', lambda m: None, RELIABLE,
                                   callback_group=PolledGroup())
    pub = node.create_publisher(Odometry, 'internals_odom', RELIABLE)
    assert wait_for(lambda: pub.get_subscription_count() == 1)
    sent = Odometry()
    sent.header.frame_id, sent.child_frame_id = 'odom', 'base_link'
    sent.header.stamp.sec, sent.header.stamp.nanosec = 12, 345
    sent.pose.pose.position.x, sent.twist.twist.angular.z = 1.25, -0.5
    sent.pose.covariance[7] = 0.01
    raw_publisher(pub)(serialize_message(sent))
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    got = []
    assert drain(sub, lambda msg, info: got.append(msg), 10, context=node.context) == 1
    assert got == [sent]


# -- init errors, executor threads, time source, parameters ---------------------------------

@pytest.mark.parametrize('args, error', [
    (['--ros-args', '-r'], RCLError),
    (['--ros-args', '-p', 'nonsense'], RCLError),
    (['--ros-args', '--no-such-flag'], UnknownROSArgsError),
])
def test_malformed_ros_args_raise_the_classes_named(args, error):
    with pytest.raises(error):
        rclpy.init(args=['prog', *args], context=rclpy.Context())


def test_stop_executor_threads_waits_for_a_running_callback(node):
    started, finished = threading.Event(), threading.Event()

    def slow():
        timer.cancel()
        started.set()
        time.sleep(0.5)
        finished.set()
    timer = node.create_timer(0.01, slow)
    executor = MultiThreadedExecutor(num_threads=2, context=node.context)
    executor.add_node(node)
    try:
        while not started.is_set():     # spin_once hands the callback to a pool thread
            executor.spin_once(timeout_sec=0.1)
        assert not finished.is_set()
        stop_executor_threads(executor)
        assert finished.is_set(), 'returned while the callback was still running'
    finally:
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_timer(timer)


def test_detach_time_source_drops_the_clock_subscription(context):
    n = rclpy.create_node('internals_sim_time', context=context,
                          start_parameter_services=False, enable_rosout=False,
                          parameter_overrides=[Parameter('use_sim_time', value=True)])
    try:
        def clock_subs():
            return [s for s in n.subscriptions if s.topic_name == '/clock']
        assert len(clock_subs()) == 1
        detach_time_source(n)
        assert clock_subs() == []
        assert n.get_parameter('use_sim_time').value is True
        detach_time_source(n)   # again: nothing left to drop
    finally:
        n.destroy_node()


def test_declare_quietly_declares_without_a_parameter_event(context, node):
    source = rclpy.create_node('internals_param_source', context=context,
                               start_parameter_services=False, enable_rosout=False)
    try:
        source.declare_parameter('gain', 2.5)
        descriptor = source.describe_parameter('gain')
        events = []
        sub = node.create_subscription(ParameterEvent, '/parameter_events', lambda m: None,
                                       QoSProfile(depth=1000), callback_group=PolledGroup())
        assert wait_for(lambda: node.count_publishers('/parameter_events') >= 2)
        declare_quietly(node, 'robot.gain', 2.5, descriptor)
        node.declare_parameter('announced', 1)   # a normal declaration: its event arrives

        def announced():
            drain(sub, lambda msg, info: events.append(msg), 1000, context=context)
            return any(p.name == 'announced' for e in events for p in e.new_parameters)
        assert wait_for(announced)
        names = {p.name for e in events if e.node == node.get_fully_qualified_name()
                 for p in e.new_parameters + e.changed_parameters}
        assert names == {'announced'}
        assert node.get_parameter('robot.gain').value == 2.5
        assert node.describe_parameter('robot.gain') == descriptor
        assert 'robot.gain' in node.list_parameters([], 0).names
        assert node.set_parameters([Parameter('robot.gain', value=4.0)])[0].successful
        assert node.get_parameter('robot.gain').value == 4.0
    finally:
        source.destroy_node()
