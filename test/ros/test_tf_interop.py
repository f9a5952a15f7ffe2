"""kin_ros against a tf peer that is not kin_ros code (plain rclpy + tf2_msgs), both directions.

The peer (``plain_tf_peer.py``) publishes and subscribes as tf2_ros Jazzy does: ``TFMessage``
with many transforms per message on ``/tf``, one latched message with several transforms on
``/tf_static``, and tf2_ros's QoS. kin_ros's broadcasters must reach it, and kin_ros's listener
must take what it sends, also when either side joins late.
"""

import json
import math
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rclpy.time import Time
from tf2_msgs.msg import TFMessage

from kin_ros.bag import buffer_from_bag, summary
from kin_ros.bag.offline import transforms_in
from kin_ros.geometry import Quaternion, Transform
from kin_ros.ros import (
    Buffer,
    StaticTransformBroadcaster,
    TransformBroadcaster,
    TransformListener,
)
from kin_ros.ros.conversions import to_transform_stamped, transform_from_msg

from conftest import wait_for
from procs import executable

HERE = Path(__file__).resolve().parent
PEER = HERE / 'plain_tf_peer.py'
REPO = HERE.parents[1]
JAZZY_TFMESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def _messages(output: str, topic: str) -> list[list[list]]:
    """Return the peer's received messages on ``topic``, each a list of transform rows."""
    prefix = f'MSG {topic} '
    return [json.loads(line[len(prefix):]) for line in output.splitlines()
            if line.startswith(prefix)]


def _tf(parent: str, child: str, x: float, y: float, z: float, yaw: float,
        stamp_ns: int):
    return to_transform_stamped(Transform(Quaternion.from_rpy(0.0, 0.0, yaw), [x, y, z]),
                                parent, child, stamp_ns)


def _row(parent, child, x, y, z, yaw, stamp_ns) -> list:
    sec, nanosec = divmod(stamp_ns, 10**9)
    return [parent, child, sec, nanosec, x, y, z, 0.0, 0.0, math.sin(yaw / 2),
            math.cos(yaw / 2)]


def _assert_rows(got: list[list], want: list[list]) -> None:
    assert [r[:4] for r in got] == [r[:4] for r in want]
    assert np.allclose([r[4:] for r in got], [r[4:] for r in want], atol=1e-15)


def _start_listener_peer(spawn) -> object:
    peer = spawn([sys.executable, PEER, 'listen'], name='plain_listener')
    assert wait_for(lambda: 'listening' in spawn.output(peer), 30), spawn.output(peer)
    return peer


# -- kin_ros -> plain rclpy ------------------------------------------------------------------


def test_send_transform_list_is_one_tfmessage_to_a_plain_listener(spawn, probe):
    broadcaster = TransformBroadcaster(probe.node)
    peer = _start_listener_peer(spawn)
    assert wait_for(lambda: broadcaster.pub_tf.get_subscription_count() >= 1, 30)
    stamp = 1_700_000_000_123_456_789
    chain = [('odom', 'base_link', 1.0, 2.0, 0.0, 0.5), ('base_link', 'arm', 0.1, 0.0, 0.3, -0.2),
             ('arm', 'hand', 0.0, 0.4, 0.0, 1.0)]
    broadcaster.send_transform([_tf(*link, stamp) for link in chain])
    broadcaster.sendTransform(_tf('map', 'odom', -3.0, 0.5, 0.0, 0.25, stamp + 1))
    assert wait_for(lambda: len(_messages(spawn.output(peer), '/tf')) >= 2, 20), \
        spawn.output(peer)
    first, second = _messages(spawn.output(peer), '/tf')[:2]
    _assert_rows(first, [_row(*link, stamp) for link in chain])        # one message of three
    _assert_rows(second, [_row('map', 'odom', -3.0, 0.5, 0.0, 0.25, stamp + 1)])


def test_static_broadcaster_latches_every_transform_in_one_message_for_a_late_peer(
        spawn, probe):
    broadcaster = StaticTransformBroadcaster(probe.node)
    broadcaster.send_transform(_tf('base', 'laser', 0.2, 0.0, 0.1, 0.0, 5))
    broadcaster.send_transform([_tf('base', 'imu', 0.0, 0.0, 0.05, 0.0, 6),
                                _tf('base', 'camera', 0.3, 0.0, 0.2, 0.7, 7)])
    broadcaster.send_transform(_tf('base', 'laser', 0.25, 0.0, 0.1, 0.1, 8))  # replaces laser
    assert [t.child_frame_id for t in broadcaster.transforms] == ['laser', 'imu', 'camera']
    peer = _start_listener_peer(spawn)                                 # joins after all sends
    assert wait_for(lambda: _messages(spawn.output(peer), '/tf_static'), 20), spawn.output(peer)
    latched = _messages(spawn.output(peer), '/tf_static')[0]
    _assert_rows(latched, [_row('base', 'laser', 0.25, 0.0, 0.1, 0.1, 8),
                           _row('base', 'imu', 0.0, 0.0, 0.05, 0.0, 6),
                           _row('base', 'camera', 0.3, 0.0, 0.2, 0.7, 7)])


def test_static_transform_publisher_params_file_is_one_latched_message(spawn):
    stp = spawn([executable('static_transform_publisher'), '--ros-args', '--params-file',
                 REPO / 'config' / 'static_transforms.yaml'])
    assert wait_for(lambda: 'camera_link' in spawn.output(stp), 30), spawn.output(stp)
    peer = _start_listener_peer(spawn)
    assert wait_for(lambda: _messages(spawn.output(peer), '/tf_static'), 20), spawn.output(peer)
    rows = _messages(spawn.output(peer), '/tf_static')[0]
    assert [(r[0], r[1]) for r in rows] == [('base_link', 'laser'), ('base_link', 'imu_link'),
                                            ('base_link', 'camera_link')]
    assert rows[0][4:7] == pytest.approx([0.15, 0.0, 0.25])


def test_publishers_offer_tf2_ros_qos_and_type(probe):
    tf = TransformBroadcaster(probe.node)
    static = StaticTransformBroadcaster(probe.node)
    for pub, durability, depth in ((tf.pub_tf, DurabilityPolicy.VOLATILE, 100),
                                   (static.pub_tf, DurabilityPolicy.TRANSIENT_LOCAL, 1)):
        q = pub.qos_profile
        assert (q.reliability, q.durability, q.history, q.depth) == (
            ReliabilityPolicy.RELIABLE, durability, HistoryPolicy.KEEP_LAST, depth)
    assert (tf.pub_tf.topic_name, static.pub_tf.topic_name) == ('/tf', '/tf_static')
    for topic, durability in (('/tf', DurabilityPolicy.VOLATILE),
                              ('/tf_static', DurabilityPolicy.TRANSIENT_LOCAL)):
        infos = [i for i in probe.node.get_publishers_info_by_topic(topic)
                 if i.node_name == probe.node.get_name()]
        assert len(infos) == 1
        assert infos[0].topic_type == 'tf2_msgs/msg/TFMessage'
        assert str(infos[0].topic_type_hash) == JAZZY_TFMESSAGE_HASH
        assert infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert infos[0].qos_profile.durability == durability
    # tf2_ros's second argument: a depth or a profile.
    assert TransformBroadcaster(probe.node, 10).pub_tf.qos_profile.depth == 10
    assert StaticTransformBroadcaster(probe.node, qos=3).pub_tf.qos_profile.durability == (
        DurabilityPolicy.TRANSIENT_LOCAL)
    with pytest.raises(TypeError):
        TransformBroadcaster(probe.node, '/tf')
    with pytest.raises(TypeError, match='got str'):
        tf.send_transform(['not a transform'])
    with pytest.raises(TypeError, match='got TFMessage'):
        static.send_transform(TFMessage())
    assert static.transforms == []


# -- plain rclpy -> kin_ros ------------------------------------------------------------------


def _lookup(buffer: Buffer, target: str, source: str, at: Time | None = None) -> Transform:
    at = Time() if at is None else at
    return transform_from_msg(buffer.lookup_transform(target, source, at).transform)


def test_plain_latched_static_message_reaches_a_late_kin_ros_listener(spawn, probe):
    peer = spawn([sys.executable, PEER, 'static', '4'], name='plain_static')
    assert wait_for(lambda: 'published 4' in spawn.output(peer), 30), spawn.output(peer)
    buffer = Buffer(node=probe.node)
    TransformListener(buffer, probe.node)                              # joins after the send
    children = [f'peer_s{i}' for i in range(4)]
    assert wait_for(lambda: all(buffer.can_transform('peer_base', c, Time()) for c in children),
                    30), spawn.output(peer)
    for i in range(4):
        got = _lookup(buffer, 'peer_base', f'peer_s{i}')
        assert got.translation == pytest.approx([i, 0.5 * i, -0.25 * i], abs=1e-12)
        assert got.rotation.to_rpy()[2] == pytest.approx(0.1 * i, abs=1e-12)
    # Between two children: T_s1_s3 = T_base_s1^-1 T_base_s3.
    want = np.linalg.inv(Transform(Quaternion.from_rpy(0, 0, 0.1), [1, 0.5, -0.25]).matrix()) \
        @ Transform(Quaternion.from_rpy(0, 0, 0.3), [3, 1.5, -0.75]).matrix()
    assert np.allclose(_lookup(buffer, 'peer_s1', 'peer_s3').matrix(), want, atol=1e-12)


def test_plain_dynamic_chain_of_ten_per_message_into_kin_ros(spawn, probe):
    buffer = Buffer(node=probe.node)
    TransformListener(buffer, probe.node)
    peer = spawn([sys.executable, PEER, 'dynamic', '10', '--rate', '50'], name='plain_dynamic')
    assert wait_for(lambda: buffer.can_transform('peer_base', 'peer_d9', Time()), 30), \
        spawn.output(peer)
    # Every link of one message shares its stamp: look all of them up at the chain's stamp.
    stamped = buffer.lookup_transform('peer_base', 'peer_d9', Time())
    at = Time.from_msg(stamped.header.stamp)
    frames = ['peer_base'] + [f'peer_d{k}' for k in range(10)]
    links = [_lookup(buffer, frames[k], frames[k + 1], at) for k in range(10)]
    c = links[0].rotation.to_rpy()[2]           # 0.001 t of that message
    yaws = [0.01 * k + c for k in range(10)]
    for k, link in enumerate(links):
        assert link.translation == pytest.approx([0.1 * (k + 1), 0.0, 0.0], abs=1e-12)
        assert link.rotation.to_rpy()[2] == pytest.approx(yaws[k], abs=1e-12)
    # The composed chain, planar: position sum_k Rz(Y_k) (0.1 (k+1), 0), Y_k the yaw before k.
    position = np.zeros(2)
    heading = 0.0
    for k in range(10):
        position += 0.1 * (k + 1) * np.array([math.cos(heading), math.sin(heading)])
        heading += yaws[k]
    chain = transform_from_msg(stamped.transform)
    assert chain.translation[:2] == pytest.approx(position, abs=1e-12)
    assert chain.rotation.to_rpy()[2] == pytest.approx(math.remainder(heading, math.tau),
                                                       abs=1e-12)


# -- recordings made before the move ---------------------------------------------------------


def test_old_recording_converted_by_export_tf2_replays_onto_tf(spawn, probe, tmp_path):
    """The golden recording has /kin/tf (TransformStamped); export-tf2 makes it /tf again."""
    golden = REPO / 'test' / 'data' / 'golden_drive'
    out = tmp_path / 'converted'
    done = subprocess.run([executable('kin_ros'), 'bag', 'export-tf2', str(golden), str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    topics = summary(out).topics
    assert topics['/tf'].type == topics['/tf_static'].type == 'tf2_msgs/msg/TFMessage'
    assert '/kin/tf' not in topics and '/kin/tf_static' not in topics
    old = buffer_from_bag(golden)
    stamps = [stamp for *_, stamp, _ in transforms_in(golden, ['/kin/tf'])]
    buffer = Buffer(node=probe.node)
    TransformListener(buffer, probe.node)
    play = spawn([executable('mcap_replay'), out, '--topics', '/tf', '/tf_static',
                  '--wait-for-subscribers', '1', '--no-progress'], name='mcap_replay')
    last = Time(nanoseconds=stamps[-1])
    assert wait_for(lambda: buffer.can_transform('odom', 'laser', last), 30), spawn.output(play)
    for stamp_ns in (stamps[0], stamps[len(stamps) // 2], stamps[-1]):
        live = _lookup(buffer, 'odom', 'laser', Time(nanoseconds=stamp_ns))
        offline = old.lookup_transform('odom', 'laser', stamp_ns).transform
        assert np.allclose(live.matrix(), offline.matrix(), atol=1e-12)
