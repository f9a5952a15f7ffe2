"""mcap_record against a live publisher: SIGINT, SIGTERM, SIGKILL, -a discovery, recover."""

import math
from pathlib import Path
import re
import signal
import sys
import time
import warnings

import numpy as np
import pytest
import yaml

from kin_ros.bag import BagWarning, buffer_from_bag, read_messages, summary, trajectory
from kin_ros.bag.reader import iter_records
from kin_ros.bag.recover import recover

from conftest import assert_receive_rate_follows_stamps, wait_for
from procs import executable

DATA = Path(__file__).resolve().parent.parent / 'data'
sys.path.insert(0, str(DATA))
from drive_publisher import OMEGA, RADIUS, pose_at  # noqa: E402

TOPICS = ('/odom', '/tf', '/tf_static')


def _count(output: str, topic: str) -> int:
    found = re.findall(rf'{re.escape(topic)} (\d+) msgs', output)
    return int(found[-1]) if found else 0


def _check_drive(path):
    """Assert a recording of drive_publisher: no loss, pose on the circle, rates, transforms."""
    odom = [(m, lt, pt) for _, m, lt, pt, _, _ in iter_records(path, ['/odom'])]
    assert len(odom) >= 20
    index = [int(m.pose.covariance[0]) for m, _, _ in odom]
    assert index == list(range(index[0], index[0] + len(index)))  # nothing lost in between
    for m, log_time, publish_time in odom:
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert stamp <= publish_time <= log_time  # stamped, then sent, then received
    traj = trajectory(path, '/odom')
    # Poses follow the commanded circle: yaw advances by OMEGA per second of stamp, and the
    # position is the circle's point for that yaw.
    yaw = np.unwrap(traj.yaw)
    np.testing.assert_allclose(yaw - yaw[0], OMEGA * (traj.t - traj.t[0]), atol=1e-6)
    x, y, _ = (np.array(v) for v in zip(*[pose_at(a / OMEGA) for a in yaw]))
    np.testing.assert_allclose(traj.x, x, atol=1e-9)
    np.testing.assert_allclose(traj.y, y, atol=1e-9)
    np.testing.assert_allclose(traj.v, RADIUS * OMEGA)
    np.testing.assert_allclose(traj.w, OMEGA)
    # The recorded rate is the rate the publisher stamped (receive times follow send times).
    s = summary(path)
    assert_receive_rate_follows_stamps(path, s, '/odom')
    # Every pose also went out on /tf (from the first /tf message on: with -a the recorder may
    # subscribe the two topics a few messages apart).
    tf_first = s.topics['/tf'].first_ns
    assert s.topics['/tf'].count >= sum(1 for _, lt, _ in odom if lt >= tf_first) - 1
    assert s.topics['/tf'].type == 'tf2_msgs/msg/TFMessage'
    # The latched static message (both transforms) published before the recorder started
    # was recorded.
    assert s.topics['/tf_static'].count == 1
    assert s.topics['/tf_static'].qos_profiles[0]['durability'] == 'transient_local'
    buf = buffer_from_bag(path)
    k = len(traj.t) // 2
    stamp_ns = int(traj.stamp_ns[k])
    T = buf.lookup_transform('odom', 'laser', stamp_ns).transform
    yaw = traj.yaw[k]
    np.testing.assert_allclose(
        T.translation, [traj.x[k] + 0.3 * math.cos(yaw), traj.y[k] + 0.3 * math.sin(yaw), 0.0],
        atol=1e-6)
    return s


def test_record_with_signals_and_recover(spawn, tmp_path):
    pub = spawn([sys.executable, DATA / 'drive_publisher.py', '--rate', '50',
                 '--late-topic-after', '0.5'], name='drive_publisher')
    assert wait_for(lambda: 'started' in spawn.output(pub), 20), spawn.output(pub)
    recorders = {
        'int': spawn([executable('mcap_record'), '-o', tmp_path / 'all', '-a',
                      '--exclude', '^/(rosout|parameter_events)$'], name='rec_int'),
        'term': spawn([executable('mcap_record'), '-o', tmp_path / 'term.mcap', *TOPICS,
                       '--compression', 'none'], name='rec_term'),
        'kill': spawn([executable('mcap_record'), '-o', tmp_path / 'kill', *TOPICS],
                      name='rec_kill'),
    }
    for proc in recorders.values():
        assert wait_for(lambda p=proc: _count(spawn.output(p), '/odom') >= 60, 40), \
            spawn.output(proc)
    assert wait_for(lambda: _count(spawn.output(recorders['int']), '/late_chatter') > 0, 20)
    killed_at = time.time_ns()
    spawn.stop(recorders['kill'], signal.SIGKILL)
    assert spawn.stop(recorders['int'], signal.SIGINT, timeout=20) == 0
    assert spawn.stop(recorders['term'], signal.SIGTERM, timeout=20) == 0
    spawn.stop(pub)

    # SIGINT: a complete bag directory with metadata.yaml; -a found the late topic.
    all_bag = tmp_path / 'all'
    meta = yaml.safe_load((all_bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    s = _check_drive(all_bag)
    assert s.complete and {'/odom', '/tf', '/tf_static', '/late_chatter'} <= set(s.topics)
    assert '/rosout' not in s.topics
    assert meta['message_count'] == s.message_count
    late = [m.data for _, m, _ in read_messages(all_bag, ['/late_chatter'])]
    assert late and all(x.startswith('late ') for x in late)

    # SIGTERM: a complete single file.
    s = _check_drive(tmp_path / 'term.mcap')
    assert s.complete and s.compression == ['none']

    # SIGKILL: no metadata.yaml, the file is read up to its last flushed chunk (< ~1 s lost).
    kill_bag = tmp_path / 'kill'
    assert not (kill_bag / 'metadata.yaml').exists()
    with pytest.warns(BagWarning, match='truncated'):
        got = list(read_messages(kill_bag, ['/odom']))
    assert got and got[-1][2] >= killed_at - 2 * 10**9
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', BagWarning)
        assert not summary(kill_bag).complete
    fixed = tmp_path / 'fixed'
    report = recover(kill_bag, fixed)
    assert report.messages['/odom'] == len(got)
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        s = _check_drive(fixed)
    assert s.complete and (fixed / 'metadata.yaml').exists()
