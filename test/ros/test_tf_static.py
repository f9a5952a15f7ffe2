"""Static transforms across processes: publisher before/after the listener, many frames, YAML."""

import math
from pathlib import Path
import sys

import numpy as np
import pytest
from rclpy.time import Time
from tf2_msgs.msg import TFMessage

from kin_ros.geometry import Quaternion, Transform
from kin_ros.ros import Buffer, StaticTransformBroadcaster, TransformListener
from kin_ros.ros.conversions import to_transform_stamped, transform_from_msg

from conftest import wait_for
from procs import executable

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
HELPER = HERE / 'tf_test_broadcaster.py'


def _listen(probe, **kwargs):
    buffer = Buffer(node=probe.node)
    listener = TransformListener(buffer, probe.node, **kwargs)
    return buffer, listener


def _lookup(buffer, target, source):
    return transform_from_msg(buffer.lookup_transform(target, source, Time()).transform)


def _expected(x=0.0, y=0.0, z=0.0, roll=0.0, pitch=0.0, yaw=0.0):
    return Transform(Quaternion.from_rpy(roll, pitch, yaw), [x, y, z])


def test_publisher_started_before_the_listener(spawn, probe):
    stp = spawn([executable('static_transform_publisher'), '--x', '1.5', '--y', '-0.25',
                 '--z', '0.3', '--roll', '0.1', '--pitch', '-0.2', '--yaw', '0.5',
                 '--frame-id', 'base_link', '--child-frame-id', 'laser'])
    seen = probe.collect_transforms('/tf_static', latched=True)
    assert wait_for(lambda: seen, 20), spawn.output(stp)   # it is up and has published
    buffer, _ = _listen(probe)                             # a listener joining late
    assert wait_for(lambda: buffer.can_transform('base_link', 'laser', Time()), 20)
    got = _lookup(buffer, 'base_link', 'laser')
    want = _expected(1.5, -0.25, 0.3, 0.1, -0.2, 0.5)
    assert np.allclose(got.matrix(), want.matrix(), atol=1e-12)
    # The inverse direction: T_laser_base = T_base_laser^-1.
    inv = _lookup(buffer, 'laser', 'base_link')
    assert np.allclose(inv.matrix(), np.linalg.inv(want.matrix()), atol=1e-12)


def test_publisher_started_after_the_listener_with_a_quaternion(spawn, probe):
    buffer, _ = _listen(probe)
    s = math.sqrt(0.5)
    stp = spawn([executable('static_transform_publisher'), '--x', '2', '--qx', '0', '--qy',
                 '0', '--qz', str(s), '--qw', str(s), '--frame-id', 'map',
                 '--child-frame-id', 'odom'])
    assert wait_for(lambda: buffer.can_transform('map', 'odom', Time()), 20), spawn.output(stp)
    got = _lookup(buffer, 'map', 'odom')
    assert np.allclose(got.apply_point([1.0, 0.0, 0.0]), [2.0, 1.0, 0.0], atol=1e-12)
    assert got.rotation.xyzw == pytest.approx((0.0, 0.0, s, s), abs=1e-12)


def test_fifty_static_frames_reach_a_late_listener(spawn, probe):
    seen = probe.collect_transforms('/tf_static', latched=True)
    helper = spawn([sys.executable, HELPER, 'static', '50'])
    assert wait_for(lambda: len({m.child_frame_id for m in seen}) == 50, 30), \
        spawn.output(helper)
    buffer, _ = _listen(probe)
    names = [f'static_{i}' for i in range(50)]
    assert wait_for(lambda: all(buffer.can_transform('base_link', n, Time()) for n in names),
                    30), buffer.all_frames_as_string()
    for i in (0, 17, 49):
        got = _lookup(buffer, 'base_link', f'static_{i}')
        assert got.translation == pytest.approx([0.1 * i, 0.01 * i, 0.0], abs=1e-12)
        assert got.rotation.to_rpy()[2] == pytest.approx(0.01 * i, abs=1e-12)


def test_params_file_publishes_every_transform(spawn, probe):
    buffer, _ = _listen(probe)
    stp = spawn([executable('static_transform_publisher'), '--ros-args', '--params-file',
                 REPO / 'config' / 'static_transforms.yaml'])
    children = ['laser', 'imu_link', 'camera_link']
    assert wait_for(lambda: all(buffer.can_transform('base_link', c, Time()) for c in children),
                    20), spawn.output(stp)
    assert np.allclose(_lookup(buffer, 'base_link', 'laser').matrix(),
                       _expected(0.15, 0.0, 0.25).matrix(), atol=1e-12)
    assert np.allclose(_lookup(buffer, 'base_link', 'imu_link').matrix(),
                       _expected(z=0.1).matrix(), atol=1e-12)
    assert np.allclose(_lookup(buffer, 'base_link', 'camera_link').matrix(),
                       _expected(0.2, 0.0, 0.3, pitch=math.radians(15)).matrix(), atol=1e-12)


def test_quaternion_and_rpy_together_is_an_error(spawn):
    proc = spawn([executable('static_transform_publisher'), '--qz', '1', '--yaw', '0.5',
                  '--frame-id', 'a', '--child-frame-id', 'b'])
    assert proc.wait(timeout=30) == 2
    assert 'not both' in spawn.output(proc) or 'both a quaternion' in spawn.output(proc)
    proc = spawn([executable('static_transform_publisher'), '--x', '1', '--frame-id', 'a'])
    assert proc.wait(timeout=30) == 2
    assert '--child-frame-id' in spawn.output(proc)


def test_resent_child_is_updated_and_one_latched_message_holds_them_all(probe):
    """Re-sending a child replaces it in place; a late subscriber gets one message of all."""
    broadcaster = StaticTransformBroadcaster(probe.node)
    for i in range(10):
        broadcaster.send_transform(to_transform_stamped(
            Transform(None, [float(i), 0.0, 0.0]), 'root', f'leaf_{i}', 0))
    for value in (1.0, 2.0, 3.0):   # three updates of one child
        broadcaster.sendTransform(to_transform_stamped(
            Transform(None, [0.0, value, 0.0]), 'root', 'leaf_0', 0))
    assert [t.child_frame_id for t in broadcaster.transforms] == [f'leaf_{i}' for i in range(10)]
    assert broadcaster.pub_tf.qos_profile.depth == 1
    latched = probe.collect(TFMessage, '/tf_static', latched=True)   # a late subscriber
    assert wait_for(lambda: latched, 20)
    assert [t.child_frame_id for t in latched[0].transforms] == [f'leaf_{i}' for i in range(10)]
    assert latched[0].transforms[0].transform.translation.y == 3.0
    buffer, _ = _listen(probe)
    names = [f'leaf_{i}' for i in range(10)]
    assert wait_for(lambda: all(buffer.can_transform('root', n, Time()) for n in names), 20)
    assert _lookup(buffer, 'root', 'leaf_0').translation == pytest.approx([0.0, 3.0, 0.0])
    assert _lookup(buffer, 'root', 'leaf_9').translation == pytest.approx([9.0, 0.0, 0.0])


def test_command_line_forms_agree():
    """Flags, the deprecated positional RPY form (yaw pitch roll order) and a quaternion."""
    from kin_ros.nodes.static_transform_publisher import parse_command_line
    flags = parse_command_line(['--x', '1', '--y', '2', '--z', '3', '--roll', '0.1', '--pitch',
                                '0.2', '--yaw', '0.3', '--frame-id', 'a', '--child-frame-id',
                                'b'])
    positional = parse_command_line(['1', '2', '3', '0.3', '0.2', '0.1', 'a', 'b'])
    qx, qy, qz, qw = flags.transform.rotation.xyzw
    quaternion = parse_command_line(['1', '2', '3', str(qx), str(qy), str(qz), str(qw), 'a',
                                     'b'])
    want = _expected(1, 2, 3, 0.1, 0.2, 0.3).matrix()
    for spec in (flags, positional, quaternion):
        assert (spec.parent, spec.child) == ('a', 'b')
        assert np.allclose(spec.transform.matrix(), want, atol=1e-12)
    assert parse_command_line([]) is None
    # An unnormalised quaternion is normalised; a zero one is refused.
    half = parse_command_line(['--qz', '2', '--qw', '2', '--frame-id', 'a', '--child-frame-id',
                               'b'])
    assert half.transform.rotation.xyzw == pytest.approx((0, 0, math.sqrt(0.5), math.sqrt(0.5)))
    with pytest.raises(SystemExit):
        parse_command_line(['--qw', '0', '--frame-id', 'a', '--child-frame-id', 'b'])
    with pytest.raises(SystemExit):
        parse_command_line(['--frame-id', 'a', '--child-frame-id', 'a'])


def test_bad_params_file_exits_2_naming_the_entry(spawn, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    transforms:\n      names: [a]\n      a:\n'
                   '        parent: base\n        child: x\n        translation: [1.0, 2.0]\n'
                   '        rotation_rpy: [0.0, 0.0, 0.0]\n        rotation_xyzw: [0, 0, 0, 1]\n')
    proc = spawn([executable('static_transform_publisher'), '--ros-args', '--params-file', bad])
    assert proc.wait(timeout=30) == 2
    assert 'transforms.a' in spawn.output(proc)
