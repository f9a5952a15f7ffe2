"""Damaged and foreign files, recovery, offline transforms and trajectories, the CLI."""

import math
import os
from pathlib import Path
import warnings

from geometry_msgs.msg import TransformStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message
import yaml

from kin_ros.bag import (
    BagError,
    BagWarning,
    BagWriter,
    buffer_from_bag,
    read_messages,
    summary,
    trajectory,
)
from kin_ros.bag.export_tf2 import export_tf2
from kin_ros.bag.qos_yaml import qos_to_dict
from kin_ros.bag.recover import recover
from kin_ros.bag.writer import LIBRARY
from kin_ros.cli import format_info
from kin_ros.cli import main as cli_main

RADIUS = 2.0        # metres
OMEGA = 0.5         # rad/s
RATE = 50           # Hz
N = 150             # 3 s


def _circle(i: int):
    """Pose on a circle about the origin, driving counter-clockwise at v = R * omega."""
    t = i / RATE
    theta = OMEGA * t
    return t, RADIUS * math.sin(theta), RADIUS * (1 - math.cos(theta)), theta


def _stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)


def _tf(parent, child, x, y, yaw, t_ns):
    ts = TransformStamped()
    ts.header.frame_id, ts.child_frame_id = parent, child
    _stamp(ts, t_ns)
    ts.transform.translation.x, ts.transform.translation.y = x, y
    ts.transform.rotation.z, ts.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return ts


T0 = 1_700_000_000 * 10**9


def write_run(path, chunk_size=1 << 20, flush_every=None):
    """Record a circular drive: /odom, /kin/tf (odom->base_link), /kin/tf_static."""
    latched = qos_to_dict(QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    w = BagWriter(path, chunk_size=chunk_size)
    w.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_to_dict(QoSProfile(depth=10))])
    w.add_topic('/kin/tf', 'geometry_msgs/msg/TransformStamped',
                [qos_to_dict(QoSProfile(depth=100))])
    w.add_topic('/kin/tf_static', 'geometry_msgs/msg/TransformStamped', [latched])
    for child, x in (('laser', 0.3), ('imu', -0.1)):
        w.write('/kin/tf_static', serialize_message(_tf('base_link', child, x, 0.0, 0.0, T0)),
                T0, T0)
    w.write('/kin/tf_static', serialize_message(_tf('map', 'odom', 1.0, 2.0, math.pi / 2, T0)),
            T0, T0)
    for i in range(N):
        t, x, y, yaw = _circle(i)
        t_ns = T0 + round(t * 1e9)
        odom = Odometry()
        _stamp(odom, t_ns)
        odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation.z = math.sin(yaw / 2)
        odom.pose.pose.orientation.w = math.cos(yaw / 2)
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = RADIUS * OMEGA, OMEGA
        w.write('/odom', serialize_message(odom), t_ns + 1000, t_ns)
        w.write('/kin/tf', serialize_message(_tf('odom', 'base_link', x, y, yaw, t_ns)),
                t_ns + 2000, t_ns)
        if flush_every and i % flush_every == flush_every - 1:
            w.flush()
    w.close()
    return w


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'run.mcap'
    write_run(path, flush_every=10)
    return path


def test_trajectory_matches_the_circle(run):
    traj = trajectory(run, '/odom')
    t = np.arange(N) / RATE
    assert len(traj.t) == N
    np.testing.assert_allclose(traj.t - T0 / 1e9, t, atol=1e-6)
    np.testing.assert_allclose(traj.x, RADIUS * np.sin(OMEGA * t), atol=1e-12)
    np.testing.assert_allclose(traj.y, RADIUS * (1 - np.cos(OMEGA * t)), atol=1e-12)
    np.testing.assert_allclose(traj.yaw, OMEGA * t, atol=1e-12)
    np.testing.assert_allclose(traj.v, RADIUS * OMEGA)
    np.testing.assert_allclose(traj.w, OMEGA)
    with pytest.raises(BagError, match='no topic /nope'):
        trajectory(run, '/nope')
    with pytest.raises(BagError, match='not nav_msgs/msg/Odometry'):
        trajectory(run, '/kin/tf')


def test_buffer_from_bag_looks_up_after_the_fact(run):
    buf = buffer_from_bag(run)
    assert {'map', 'odom', 'base_link', 'laser', 'imu'} <= set(buf.frames())
    # Between two samples: interpolated on the circle (slerp of yaw, lerp of position).
    i = 73
    t, x, y, yaw = _circle(i)
    t_mid = T0 + round((t + 0.5 / RATE) * 1e9)
    st_mid = buf.lookup_transform('odom', 'base_link', t_mid)
    _, x1, y1, yaw1 = _circle(i + 1)
    assert st_mid.translation_xyz[0] == pytest.approx((x + x1) / 2, abs=1e-9)
    assert st_mid.transform.yaw == pytest.approx((yaw + yaw1) / 2, abs=1e-9)
    # Through static and dynamic links: the laser in map at sample i.
    T = buf.lookup_transform('map', 'laser', T0 + round(t * 1e9)).transform
    p_odom = np.array([x + 0.3 * math.cos(yaw), y + 0.3 * math.sin(yaw), 0.0])
    expected = np.array([1.0 - p_odom[1], 2.0 + p_odom[0], 0.0])  # yaw pi/2 then (1, 2)
    np.testing.assert_allclose(T.translation, expected, atol=1e-9)
    assert T.yaw == pytest.approx(yaw + math.pi / 2, abs=1e-9)


def test_export_tf2_reads_back_as_the_same_tree(run, tmp_path):
    out = tmp_path / 'tf2.mcap'
    report = export_tf2(run, out)
    assert report.messages == {'/odom': N, '/tf': N, '/tf_static': 3}
    s = summary(out)
    assert s.topics['/tf'].type == 'tf2_msgs/msg/TFMessage'
    assert s.topics['/tf_static'].qos_profiles[0]['durability'] == 'transient_local'
    assert s.topics['/tf_static'].qos_profiles[0]['depth'] == 1
    # The last /tf_static message carries every static transform (depth-1 latching).
    last = list(read_messages(out, ['/tf_static']))[-1][1]
    assert sorted(t.child_frame_id for t in last.transforms) == ['imu', 'laser', 'odom']
    original, exported = buffer_from_bag(run), buffer_from_bag(out)
    for i in (0, 40, 149):
        stamp = T0 + round(_circle(i)[0] * 1e9)
        a = original.lookup_transform('map', 'imu', stamp).as_tuple()
        b = exported.lookup_transform('map', 'imu', stamp).as_tuple()
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_truncated_file_reads_complete_chunks_and_recovers(run, tmp_path):
    data = run.read_bytes()
    full = [(t, m, lt) for t, m, lt in read_messages(run)]
    with open(run, 'rb') as f:
        chunk_ends = sorted(ci.chunk_start_offset + ci.chunk_length
                            for ci in make_reader(f).get_summary().chunk_indexes)
    assert len(chunk_ends) >= 10
    cut = chunk_ends[6] + 20  # inside the 8th chunk's message index or the next chunk
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(data[:cut])
    with pytest.warns(BagWarning, match=r'truncated .* up to the last complete chunk'):
        got = list(read_messages(broken))
    assert 0 < len(got) < len(full)
    assert [(t, lt) for t, _, lt in got] == [(t, lt) for t, _, lt in _file_order(run)[:len(got)]]
    assert all(m == full_m for (_, m, _), (_, full_m, _) in zip(got, _file_order(run)))
    assert not summary(broken).complete
    fixed = tmp_path / 'fixed'
    report = recover(broken, fixed)
    assert report.total == len(got) and 'truncated' in report.files['broken.mcap']
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        again = list(read_messages(fixed))
        s = summary(fixed)
    assert s.complete and s.message_count == len(got)
    assert sorted((t, lt) for t, _, lt in again) == sorted((t, lt) for t, _, lt in got)
    assert (fixed / 'metadata.yaml').exists()


def _file_order(path):
    # The mcap package's own reader, in file order (an independent reader of the same file).
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from kin_ros.interfaces import message_class
    with open(path, 'rb') as f:
        return [(c.topic, deserialize_message(m.data, message_class(s.name)), m.log_time)
                for s, c, m in make_reader(f).iter_messages(log_time_order=False)]


@settings(max_examples=30, deadline=None)
@given(cut=st.one_of(st.integers(min_value=0, max_value=120),
                     st.floats(min_value=0.0, max_value=0.999)))
def test_cutting_anywhere_gives_a_prefix_or_one_error(run, tmp_path_factory, cut):
    data = run.read_bytes()
    cut = cut if isinstance(cut, int) else int(len(data) * cut)
    path = tmp_path_factory.mktemp('cut') / 'cut.mcap'
    path.write_bytes(data[:cut])
    ordered = _file_order(run)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', BagWarning)
            got = list(read_messages(path))
    except BagError as err:
        assert str(err).startswith(str(path)) and '\n' not in str(err)
        header_end = 8 + 9 + (4 + len('ros2')) + (4 + len(LIBRARY))  # magic, header record
        assert cut < header_end  # only when not even the header survived
        return
    assert [(t, lt) for t, _, lt in got] == [(t, lt) for t, _, lt in ordered[:len(got)]]


def test_bad_files_give_one_line_errors(tmp_path, run):
    cases = {}
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    cases[empty] = 'file is empty'
    text = tmp_path / 'notes.mcap'
    text.write_text('hello, not a recording\n')
    cases[text] = 'not an MCAP file'
    foreign = tmp_path / 'foreign.mcap'
    with open(foreign, 'wb') as f:
        w = Writer(f)
        w.start(profile='', library='test')
        sid = w.register_schema('Pose', 'jsonschema', b'{}')
        cid = w.register_channel('/pose', 'json', sid)
        w.add_message(cid, 1, b'{}', 1)
        w.finish()
    cases[foreign] = "MCAP profile is '', not 'ros2'"
    alien = tmp_path / 'alien.mcap'
    with open(alien, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2', library='test')
        sid = w.register_schema('alien_msgs/msg/Probe', 'ros2msg', b'float64[[ x y\n')
        cid = w.register_channel('/probe', 'cdr', sid)
        w.add_message(cid, 1, b'\x00\x01\x00\x00', 1)
        w.finish()
    # An undecodable channel is skipped with a warning naming it; when it is the only one,
    # nothing can be read: one BagError naming why, never an empty iterator.
    with pytest.warns(BagWarning, match=r'topic /probe is skipped: the definition of '
                      r'alien_msgs/msg/Probe in the file does not parse'):
        with pytest.raises(BagError, match=r'alien.mcap: no topic can be decoded: /probe: the '
                           r'definition of alien_msgs/msg/Probe in the file does not parse'):
            list(read_messages(alien))
    assert [t for t, *_ in read_messages(alien, raw=True)] == ['/probe']
    assert cli_main(['bag', 'info', str(alien)]) == 0
    missing = tmp_path / 'nothing_here'
    cases[missing] = 'no such file'
    for path, problem in cases.items():
        with pytest.raises(BagError) as info:
            list(read_messages(path))
        message = str(info.value)
        assert message.startswith(str(path)) and problem in message, message
        assert '\n' not in message
        assert cli_main(['bag', 'info', str(path)]) == 1


def test_no_summary_and_broken_metadata_yaml(tmp_path, run):
    plain = tmp_path / 'plain.mcap'
    with open(plain, 'wb') as f:
        w = Writer(f, index_types=IndexType.NONE, use_statistics=False,
                   use_summary_offsets=False, repeat_channels=False, repeat_schemas=False)
        w.start(profile='ros2', library='test')
        from kin_ros.interfaces.definitions import schema_for
        s = schema_for('nav_msgs/msg/Odometry')
        cid = w.register_channel('/odom', 'cdr', w.register_schema(s.name, s.encoding, s.data))
        for i in range(5):
            odom = Odometry()
            odom.pose.pose.position.x = float(i)
            w.add_message(cid, 10 + i, serialize_message(odom), 10 + i)
        w.finish()
    with pytest.warns(BagWarning, match='no summary section'):
        got = list(read_messages(plain))
    assert [m.pose.pose.position.x for _, m, _ in got] == [0.0, 1.0, 2.0, 3.0, 4.0]

    bag = tmp_path / 'bag'
    write_run(bag)
    meta = bag / 'metadata.yaml'
    meta.write_text('rosbag2_bagfile_information: [unclosed\n')
    with pytest.raises(BagError, match=r'metadata.yaml: cannot parse metadata.yaml'):
        summary(bag)
    meta.write_text('something: else\n')
    with pytest.raises(BagError, match='not a rosbag2 metadata.yaml'):
        list(read_messages(bag))
    meta.write_text(yaml.safe_dump({'rosbag2_bagfile_information': {
        'version': 9, 'relative_file_paths': ['bag_0.mcap', 'bag_1.mcap']}}))
    with pytest.raises(BagError, match='lists bag_1.mcap, which is missing'):
        list(read_messages(bag))
    meta.unlink()  # without metadata.yaml the directory's .mcap files are read
    assert summary(bag).message_count == 2 * N + 3


def test_cli_info_and_plot(run, tmp_path, capsys):
    text = format_info(str(run))
    assert 'Messages:          303' in text
    assert 'Topic: /odom | Type: nav_msgs/msg/Odometry | Count: 150 | Rate: 50.34 Hz' in text
    assert 'Compression:       zstd' in text
    assert 'Duration:          2.980002000s' in text
    out = tmp_path / 'paths.png'
    assert cli_main(['bag', 'plot', str(run), '-o', str(out)]) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and out.stat().st_size > 10_000


def test_plot_maps_paths_into_a_common_frame(run, tmp_path):
    from kin_ros.bag.plot import _common_frame, _in_frame
    buf = buffer_from_bag(run)
    assert _common_frame(buf, ['map', 'odom']) == 'map'
    traj = trajectory(run, '/odom')
    x, y, yaw = _in_frame(buf, 'map', 'odom', traj.stamp_ns, traj.x, traj.y, traj.yaw)
    # map -> odom is a quarter turn then (1, 2): (x, y) in odom is (1 - y, 2 + x) in map.
    np.testing.assert_allclose(x, 1.0 - traj.y, atol=1e-9)
    np.testing.assert_allclose(y, 2.0 + traj.x, atol=1e-9)
    np.testing.assert_allclose(np.unwrap(yaw), np.unwrap(traj.yaw + math.pi / 2), atol=1e-9)


def test_topic_rates_in_the_summary():
    """Every topic's rate is tf2's rule: its messages over its own span, at least 100 us."""
    golden = Path(__file__).resolve().parents[1] / 'data' / 'golden_drive'
    s = summary(golden)
    odom = s.topics['/odom']
    steady = odom.count / ((odom.last_ns - odom.first_ns) * 1e-9)
    assert odom.rate_hz == pytest.approx(steady, rel=1e-12)
    assert 19.0 < odom.rate_hz < 21.0  # the golden drive publishes at 20 Hz
    static = s.topics['/kin/tf_static']   # a burst at start-up: the span is the floor
    span_s = max((static.last_ns - static.first_ns) * 1e-9, 1e-4)
    assert static.rate_hz == pytest.approx(static.count / span_s, rel=1e-12)


def test_new_files_never_replace_existing_ones(tmp_path):
    from std_msgs.msg import String

    kept = tmp_path / 'run_1.mcap'
    kept.write_bytes(b'precious')
    with pytest.raises(BagError, match=r'run_1.mcap: output file exists'):
        BagWriter(kept)
    data = serialize_message(String(data='x' * 1000))
    w = BagWriter(tmp_path / 'run.mcap', max_bag_size=4000, chunk_size=1000)
    w.add_topic('/s', 'std_msgs/msg/String')
    with pytest.raises(BagError, match=r'run_1.mcap: output file exists: choose a new name'):
        for i in range(100):
            w.write('/s', data, T0 + i)
            w.flush()
    w.close()
    assert kept.read_bytes() == b'precious'
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)   # the first file was finished whole
        assert len(list(read_messages(tmp_path / 'run.mcap'))) == i


def test_unwritable_output_paths_are_one_line(run, tmp_path, capsys):
    assert cli_main(['bag', 'recover', str(run), '/proc/self/nope/out.mcap']) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith('kin_ros bag: cannot create /proc/self/nope: ') and '\n' not in err
    ro = tmp_path / 'ro'
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if not os.access(ro, os.W_OK):   # not root
            assert cli_main(['bag', 'recover', str(run), str(ro / 'out.mcap')]) == 1
            assert 'out.mcap: Permission denied' in capsys.readouterr().err
    finally:
        ro.chmod(0o700)
