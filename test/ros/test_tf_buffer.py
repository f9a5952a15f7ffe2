"""The tf2_ros surface of Buffer without DDS: message transforms, aliases, errors, spin_thread."""

import math

from geometry_msgs.msg import PointStamped, PoseStamped, PoseWithCovarianceStamped, Vector3Stamped
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.time import Time
from scipy.spatial.transform import Rotation

from kin_ros.geometry import Quaternion, Transform
import kin_ros.ros as kr
from kin_ros.ros import Buffer, StaticTransformBroadcaster, TransformListener
from kin_ros.ros.conversions import ns_to_time_msg, to_transform_stamped
from kin_ros.tree.drawing import frame_poses_in, plot_frames

from conftest import call_service, wait_for

ROT = Rotation.from_euler('xyz', [0.3, -0.2, 1.1])
T_MAP_ODOM = Transform(Quaternion.from_xyzw(*ROT.as_quat()), [1.0, -2.0, 0.5])


def _buffer() -> Buffer:
    buffer = Buffer()
    buffer.set_transform_static(to_transform_stamped(T_MAP_ODOM, 'map', 'odom', 0), 'test')
    for i in range(3):
        buffer.set_transform(to_transform_stamped(
            Transform(Quaternion.from_rpy(0, 0, 0.1 * i), [float(i), 0.0, 0.0]), 'odom',
            'base_link', 10**9 * (i + 1)), 'test')
    return buffer


def _header(msg, frame, stamp_ns):
    msg.header.frame_id = frame
    msg.header.stamp = ns_to_time_msg(stamp_ns)
    return msg


def test_transform_point_pose_vector_against_scipy():
    buffer = _buffer()
    p = _header(PointStamped(), 'odom', 0)
    p.point.x, p.point.y, p.point.z = 0.5, 1.5, -1.0
    got = buffer.transform(p, 'map')
    want = ROT.apply([0.5, 1.5, -1.0]) + [1.0, -2.0, 0.5]
    assert got.header.frame_id == 'map'
    assert [got.point.x, got.point.y, got.point.z] == pytest.approx(want, abs=1e-12)

    v = _header(Vector3Stamped(), 'odom', 0)
    v.vector.x, v.vector.y, v.vector.z = 0.5, 1.5, -1.0
    got = buffer.transform(v, 'map')
    assert [got.vector.x, got.vector.y, got.vector.z] == pytest.approx(
        ROT.apply([0.5, 1.5, -1.0]), abs=1e-12)               # rotated only, not translated

    pose = _header(PoseStamped(), 'odom', 0)
    pose.pose.position.x = 2.0
    q_body = Rotation.from_euler('z', 0.7)
    qx, qy, qz, qw = q_body.as_quat()
    pose.pose.orientation.x, pose.pose.orientation.y = qx, qy
    pose.pose.orientation.z, pose.pose.orientation.w = qz, qw
    got = buffer.transform(pose, 'map')
    assert [got.pose.position.x, got.pose.position.y, got.pose.position.z] == pytest.approx(
        ROT.apply([2.0, 0, 0]) + [1.0, -2.0, 0.5], abs=1e-12)
    o = got.pose.orientation
    assert np.allclose(Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix(),
                       (ROT * q_body).as_matrix(), atol=1e-12)


def test_transform_at_the_message_stamp_interpolates():
    buffer = _buffer()
    p = _header(PointStamped(), 'base_link', 1_500_000_000)   # between samples 1 s and 2 s
    got = buffer.transform(p, 'odom')
    assert (got.point.x, got.point.y) == pytest.approx((0.5, 0.0), abs=1e-12)
    assert got.header.stamp.sec == 1 and got.header.stamp.nanosec == 500_000_000


def test_pose_with_covariance_rotates_the_covariance():
    buffer = _buffer()
    msg = _header(PoseWithCovarianceStamped(), 'odom', 0)
    C = np.diag([0.1, 0.2, 0.3, 0.01, 0.02, 0.03])
    C[0, 1] = C[1, 0] = 0.05
    msg.pose.covariance = [float(c) for c in C.reshape(36)]
    got = buffer.transform(msg, 'map')
    R = ROT.as_matrix()
    G = np.block([[R, np.zeros((3, 3))], [np.zeros((3, 3)), R]])
    out = np.array(got.pose.covariance).reshape(6, 6)
    assert np.allclose(out, G @ C @ G.T, atol=1e-12)
    # Positional variance of a rotated covariance is R C_pp R^T (checked independently).
    assert np.allclose(out[:3, :3], R @ C[:3, :3] @ R.T, atol=1e-12)
    assert np.trace(out) == pytest.approx(np.trace(C), abs=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi),
       st.tuples(*[st.floats(-10, 10)] * 3))
def test_lookup_inverse_and_composition(roll, pitch, yaw, t):
    buffer = Buffer()
    T = Transform(Quaternion.from_rpy(roll, pitch, yaw), list(t))
    buffer.set_transform_static(to_transform_stamped(T, 'a', 'b', 0), 'test')
    buffer.set_transform_static(to_transform_stamped(T_MAP_ODOM, 'b', 'c', 0), 'test')
    ab = buffer.lookup_transform('a', 'c', Time()).transform
    want = (T * T_MAP_ODOM).matrix()
    got = Transform(Quaternion(ab.rotation.w, ab.rotation.x, ab.rotation.y, ab.rotation.z),
                    [ab.translation.x, ab.translation.y, ab.translation.z]).matrix()
    assert np.allclose(got, want, atol=1e-9)


def test_tf2_ros_names_and_errors():
    buffer = _buffer()
    assert Buffer.lookupTransform is Buffer.lookup_transform
    assert Buffer.canTransform is Buffer.can_transform
    assert kr.StaticTransformBroadcaster.sendTransform is \
        kr.StaticTransformBroadcaster.send_transform
    for name in ('TransformException', 'LookupException', 'ConnectivityException',
                 'ExtrapolationException', 'InvalidArgumentException', 'TimeoutException'):
        assert issubclass(getattr(kr, name), kr.TransformException)
    with pytest.raises(kr.LookupException, match='nowhere'):
        buffer.lookup_transform('map', 'nowhere', Time())
    with pytest.raises(kr.ExtrapolationException):
        buffer.lookup_transform('odom', 'base_link', Time(seconds=10))
    buffer.set_transform_static(to_transform_stamped(Transform(), 'island', 'reef', 0), 't')
    with pytest.raises(kr.ConnectivityException):
        buffer.lookup_transform('map', 'reef', Time())
    ok, reason = buffer.can_transform('map', 'reef', Time(), return_debug_tuple=True)
    assert not ok and reason
    # A timeout waits, then raises the real reason (as tf2_ros does).
    with pytest.raises(kr.LookupException):
        buffer.lookup_transform('map', 'nowhere', Time(), timeout=Duration(seconds=0.1))
    full = buffer.lookup_transform_full('base_link', Time(seconds=1), 'base_link',
                                        Time(seconds=3), 'odom')
    # T_base(1 s)_base(3 s) via odom: base moved from x = 0 (yaw 0) to x = 2 (yaw 0.2).
    assert full.transform.translation.x == pytest.approx(2.0, abs=1e-12)
    assert full.transform.rotation.z == pytest.approx(math.sin(0.1), abs=1e-12)
    assert buffer.can_transform_core('map', 'nowhere', Time())[0] is False
    core = buffer.lookup_transform_core('odom', 'base_link', Time(seconds=2))
    assert core.transform.translation.x == pytest.approx(1.0)
    # Both argument orders of the constructor.
    assert Buffer(Duration(seconds=3)).core.cache_time_ns == 3 * 10**9
    assert Buffer(cache_time=Duration(seconds=4), node=None).core.cache_time_ns == 4 * 10**9


def test_invalid_transform_is_rejected_not_raised():
    buffer = Buffer()
    msg = to_transform_stamped(Transform(), 'a', 'b', 0)
    msg.transform.rotation.w = 0.0
    assert buffer.set_transform(msg, 'test') is None               # tf2_ros returns None
    assert buffer.core.last_rejection.startswith('TF_DENORMALIZED_QUATERNION')
    assert not buffer.can_transform('a', 'b', Time())


def test_insert_transform_returns_the_refusal_as_its_value():
    buffer = Buffer()
    good = to_transform_stamped(Transform(None, [1.0, 2.0, 3.0]), 'a', 'b', 20 * 10**9)
    assert buffer.insert_transform(good, 'test') is None
    assert buffer.lookup_transform('a', 'b', Time()).transform.translation.z == 3.0
    assert buffer.insert_transform(good, 'test', static=True).code == 'TF_KIND_SWITCH'
    old = to_transform_stamped(Transform(), 'a', 'b', 10**9)
    rejection = buffer.insert_transform(old, 'test')
    assert (rejection.code, rejection.frame) == ('TF_OLD_DATA', 'b')
    assert buffer.insert_transform('not a message', 'test').code == 'TF_BAD_INPUT'
    assert buffer.core.rejection_counts == {'TF_KIND_SWITCH': 1, 'TF_OLD_DATA': 1,
                                            'TF_BAD_INPUT': 1}


def test_spin_thread_listener_receives_without_an_executor(probe):
    """With spin_thread=True nothing needs to spin the user's node; blocking waits work."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('unspun', context=context)
        buffer = Buffer(node=node)
        listener = TransformListener(buffer, node, spin_thread=True)
        StaticTransformBroadcaster(probe.node).send_transform(
            to_transform_stamped(T_MAP_ODOM, 'map', 'odom', 0))
        msg = buffer.lookup_transform('map', 'odom', Time(), timeout=Duration(seconds=20))
        assert msg.transform.translation.y == -2.0
        listener.unregister()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_frame_drawing_places_every_frame():
    buffer = _buffer()
    poses = frame_poses_in(buffer, 'map')
    assert sorted(poses) == ['base_link', 'map', 'odom']
    assert np.allclose(poses['odom'].matrix(), T_MAP_ODOM.matrix())
    fig = plot_frames(poses, 'map')
    ax = fig.axes[0]
    colours = [line.get_color() for line in ax.get_lines()]
    assert colours == ['red', 'green', 'blue'] * 3            # x, y, z per frame
    labels = {t.get_text().strip() for t in ax.texts}
    assert {'map', 'odom', 'base_link', 'x', 'y', 'z'} <= labels
    # The x axis of odom points along its rotated x, from its origin.
    x_line = ax.get_lines()[3 * sorted(poses).index('odom')]
    xs, ys, zs = (np.asarray(v) for v in x_line.get_data_3d())
    direction = np.array([xs[1] - xs[0], ys[1] - ys[0], zs[1] - zs[0]])
    assert np.allclose(direction / np.linalg.norm(direction), ROT.as_matrix()[:, 0])


def _ts(parent, child, stamp_ns, x=0.0):
    return to_transform_stamped(Transform(None, [x, 0.0, 0.0]), parent, child, stamp_ns)


def test_tf2_ros_module_names_hold_the_same_classes():
    from kin_ros.ros import (
        buffer,
        buffer_interface,
        static_transform_broadcaster,
        transform_broadcaster,
        transform_listener,
    )
    assert buffer.Buffer is kr.Buffer and issubclass(kr.Buffer, buffer_interface.BufferInterface)
    assert transform_listener.TransformListener is kr.TransformListener
    assert transform_broadcaster.TransformBroadcaster is kr.TransformBroadcaster
    assert static_transform_broadcaster.StaticTransformBroadcaster is \
        kr.StaticTransformBroadcaster
    assert buffer_interface.TypeException is kr.TypeException
    for name in ('ForwardExtrapolationException', 'BackwardExtrapolationException',
                 'NoDataForExtrapolationException'):
        assert issubclass(getattr(kr, name), kr.ExtrapolationException)
    # The abstract interface refuses, as tf2_ros's does.
    with pytest.raises(kr.NotImplementedException) as err:
        buffer_interface.BufferInterface().lookup_transform('a', 'b', Time())
    assert err.value.errstr == 'CanTransform or LookupTransform not implemented'
    with pytest.raises(kr.TypeException, match='not loaded or supported') as err:
        _buffer().transform(_ts('odom', 'x', 0), 'map')
    assert isinstance(err.value, TypeError) and 'TransformStamped' in err.value.errstr


def test_buffer_core_methods_never_wait_and_say_why():
    buffer = _buffer()
    assert buffer.set_transform(_ts('odom', 'wheel', 2 * 10**9), 'test') is None
    assert buffer.set_transform_static(_ts('map', 'dock', 0, 3.0), 'test') is None
    ok, why = buffer.can_transform_core('map', 'base_link', Time(seconds=2))
    assert (ok, why) == (True, '')
    ok, why = buffer.can_transform_core('map', 'base_link', Time(seconds=9))
    assert ok is False and 'extrapolation into the future' in why
    ok, why = buffer.can_transform_full_core('base_link', Time(seconds=1), 'base_link',
                                             Time(seconds=3), 'odom')
    assert ok is True and why == ''
    got = buffer.lookup_transform_full_core('base_link', Time(seconds=1), 'base_link',
                                            Time(seconds=3), 'odom')
    assert got.transform.translation.x == pytest.approx(2.0, abs=1e-12)
    # base_link's newest stamp is 3 s, wheel's 2 s: the path's latest common time is 2 s.
    t = buffer.get_latest_common_time('base_link', 'wheel')
    assert t == Time(seconds=2) and t.clock_type == rclpy.clock.ClockType.SYSTEM_TIME
    assert buffer.get_latest_common_time('map', 'dock') == Time()
    with pytest.raises(kr.LookupException):
        buffer.get_latest_common_time('map', 'nowhere')
    # tf2's YAML: the static frame with rate 10000.000 and stamps 0, the dynamic one as is.
    yaml_text = buffer.all_frames_as_yaml()
    assert ("dock: \n  parent: 'map'\n  broadcaster: 'test'\n  rate: 10000.000\n"
            '  most_recent_transform: 0.000000\n  oldest_transform: 0.000000\n'
            '  buffer_length: 0.000\n') in yaml_text
    assert "base_link: \n  parent: 'odom'\n  broadcaster: 'test'\n  rate: 1.500\n" in yaml_text
    buffer.clear()
    assert not buffer.can_transform('odom', 'base_link', Time())
    assert buffer.lookup_transform('map', 'dock', Time()).transform.translation.x == 3.0


def test_async_lookups_are_coroutines_as_in_tf2_ros():
    buffer = Buffer()
    msg = _ts('foo', 'bar', 5 * 10**9, 4.0)
    stamp = Time(seconds=5)
    # Not yet available: the coroutine waits; the insert completes it in the inserting thread.
    coro = buffer.lookup_transform_async('foo', 'bar', stamp)
    coro.send(None)
    full = buffer.lookup_transform_full_async('foo', stamp, 'bar', stamp, 'foo')
    full.send(None)
    assert len(buffer.core._waiting.pending) == 2
    buffer.set_transform(msg, 'test')
    with pytest.raises(StopIteration) as done:
        coro.send(None)
    assert done.value.value == msg
    with pytest.raises(StopIteration) as done:
        full.send(None)
    assert done.value.value == msg
    assert buffer.core._waiting.pending == []
    # Already available: the first send finishes.
    with pytest.raises(StopIteration) as done:
        buffer.lookup_transform_async('foo', 'bar', stamp).send(None)
    assert done.value.value == msg
    # Malformed arguments fail the future at once instead of waiting for ever.
    fut = buffer.wait_for_transform_async('', 'bar', stamp)
    assert isinstance(fut.exception(), kr.InvalidArgumentException)


def test_tf2_frames_service_answers_the_yaml(probe):
    from tf2_msgs.srv import FrameGraph
    buffer = Buffer(node=probe.node)
    buffer.set_transform_static(_ts('map', 'odom', 0), 'test')
    client = probe.node.create_client(FrameGraph, 'tf2_frames')
    assert wait_for(client.service_is_ready, timeout=30)
    answer = call_service(client, FrameGraph.Request())
    assert answer.frame_yaml == buffer.all_frames_as_yaml()
    assert answer.frame_yaml.startswith("odom: \n  parent: 'map'")
