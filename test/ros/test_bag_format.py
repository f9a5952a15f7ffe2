"""MCAP files in rosbag2 Jazzy's format: schemas, hashes, QoS YAML, layout, independent readers."""

import io
import json
from pathlib import Path
import sys
import time

from geometry_msgs.msg import TransformStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap import writer as mcap_writer
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, SeekingReader, make_reader
from mcap.records import Chunk, MessageIndex
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
import pytest
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.serialization import serialize_message
import yaml
import zstandard

from kin_ros.bag import BagWarning, BagWriter, read_messages, summary
from kin_ros.bag.export_tf2 import encode_tf_message
from kin_ros.bag.qos_yaml import (
    dump_qos_profiles,
    parse_qos_profiles,
    profile_to_qos,
    qos_to_dict,
    replay_profile,
)
from kin_ros.bag.recover import recover
from kin_ros.bag.writer import LIBRARY
from kin_ros.interfaces.definitions import (
    compute_type_hash,
    message_definition,
    schema_for,
    type_hash,
)

SHARE = Path(sys.prefix) / 'share'
DELIM = '\n' + '=' * 80 + '\n'
ROSBAG2_QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                    'liveliness', 'liveliness_lease_duration',
                    'avoid_ros_namespace_conventions']
# Jazzy's published hash of tf2_msgs/msg/TFMessage (ros2 topic info -v on /tf).
TF_MESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def _msg(pkg, name):
    return (SHARE / pkg / 'msg' / f'{name}.msg').read_text()


def test_odometry_schema_is_rosbag2_text():
    # rosbag2's LocalMessageDefinitionSource: the .msg text, then dependencies depth-first,
    # each message's dependencies in std::set (sorted) order, named as the field writes them.
    order = [('geometry_msgs', 'PoseWithCovariance'), ('geometry_msgs', 'Pose'),
             ('geometry_msgs', 'Point'), ('geometry_msgs', 'Quaternion'),
             ('geometry_msgs', 'TwistWithCovariance'), ('geometry_msgs', 'Twist'),
             ('geometry_msgs', 'Vector3'), ('std_msgs', 'Header'),
             ('builtin_interfaces', 'Time')]
    expected = _msg('nav_msgs', 'Odometry') + ''.join(
        f'{DELIM}MSG: {pkg}/{name}\n{_msg(pkg, name)}' for pkg, name in order)
    assert message_definition('nav_msgs/msg/Odometry') == expected
    schema = schema_for(Odometry)
    assert schema.name == 'nav_msgs/msg/Odometry' and schema.encoding == 'ros2msg'
    assert schema.data == expected.encode()
    # The text keeps comments and blank lines (rosbag2 copies the file).
    assert '# Estimated pose that is typically relative to a fixed world frame.' in expected


def test_type_hashes_match_rosidl():
    assert type_hash('nav_msgs/msg/Odometry') == json.loads(
        (SHARE / 'nav_msgs/msg/Odometry.json').read_text())['type_hashes'][0]['hash_string']
    # Our own RIHS01 computation reproduces every installed geometry/nav type description ...
    for path in sorted((SHARE / 'geometry_msgs/msg').glob('*.json')) + sorted(
            (SHARE / 'nav_msgs/msg').glob('*.json')):
        data = json.loads(path.read_text())
        assert compute_type_hash(data['type_description_msg']) == \
            data['type_hashes'][0]['hash_string'], path.name
    # ... and gives Jazzy's hash for TFMessage, whose package is not installed here.
    assert type_hash('tf2_msgs/msg/TFMessage') == TF_MESSAGE_HASH


def test_qos_yaml_has_rosbag2_keys_and_string_enums():
    offer = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       liveliness=LivelinessPolicy.AUTOMATIC,
                       deadline=Duration(seconds=1, nanoseconds=500))
    text = dump_qos_profiles([qos_to_dict(offer)])
    parsed = yaml.safe_load(text)
    assert list(parsed[0]) == ROSBAG2_QOS_KEYS
    assert parsed[0]['history'] == 'keep_last' and parsed[0]['depth'] == 7
    assert parsed[0]['reliability'] == 'best_effort'
    assert parsed[0]['durability'] == 'transient_local'
    assert parsed[0]['liveliness'] == 'automatic'
    assert parsed[0]['deadline'] == {'sec': 1, 'nsec': 500}
    back = profile_to_qos(parse_qos_profiles(text)[0])
    assert (back.reliability, back.durability, back.depth) == (
        ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.TRANSIENT_LOCAL, 7)
    assert back.deadline.nanoseconds == 1_000_000_500
    # Bags before version 9 wrote integers: still read.
    legacy = ('- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n  deadline:\n'
              '    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 0\n    nsec: 0\n'
              '  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
              '  avoid_ros_namespace_conventions: false')
    old = parse_qos_profiles(legacy)[0]
    assert (old['reliability'], old['durability']) == ('reliable', 'transient_local')
    assert old['deadline'] == {'sec': 9223372036, 'nsec': 854775807}  # Foxy infinity
    # Replay keeps every latched message for late joiners, and adapts unknown history.
    play = replay_profile([dict(old, history='unknown')], message_count=250)
    assert play['history'] == 'keep_last' and play['depth'] == 250


def _odometry(i: int) -> Odometry:
    m = Odometry()
    m.header.frame_id = 'odom'
    m.child_frame_id = 'base_link'
    m.header.stamp.sec, m.header.stamp.nanosec = 100 + i // 10, (i % 10) * 100_000_000
    m.pose.pose.position.x = 0.1 * i
    m.pose.pose.orientation.w = 1.0
    m.twist.twist.linear.x = 0.5
    return m


def _write_bag(path, n=200, compression='zstd', **kw):
    offer = qos_to_dict(QoSProfile(depth=10))
    with BagWriter(path, compression=compression, **kw) as w:
        w.add_topic('/odom', 'nav_msgs/msg/Odometry', [offer])
        w.add_topic('/kin/tf_static', 'geometry_msgs/msg/TransformStamped',
                    [qos_to_dict(QoSProfile(depth=1000,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))])
        ts = TransformStamped()
        ts.header.frame_id, ts.child_frame_id = 'base_link', 'laser'
        ts.transform.translation.x = 0.25
        ts.transform.rotation.w = 1.0
        w.write('/kin/tf_static', serialize_message(ts), 10**9, 10**9 - 5)
        for i in range(n):
            w.write('/odom', serialize_message(_odometry(i)), 10**9 + i * 10**7,
                    10**9 + i * 10**7 - 1000, sequence=i)
    return w


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_directory_layout_metadata_and_independent_readers(tmp_path, compression):
    bag = tmp_path / 'run1'
    _write_bag(bag, compression=compression)
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['run1_0.mcap']
    assert meta['message_count'] == 201
    assert meta['starting_time'] == {'nanoseconds_since_epoch': 10**9}
    assert meta['duration'] == {'nanoseconds': 199 * 10**7}
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert topics['/odom']['message_count'] == 200
    odom_meta = topics['/odom']['topic_metadata']
    assert odom_meta['type'] == 'nav_msgs/msg/Odometry'
    assert odom_meta['serialization_format'] == 'cdr'
    assert odom_meta['type_description_hash'] == type_hash('nav_msgs/msg/Odometry')
    assert list(odom_meta['offered_qos_profiles'][0]) == ROSBAG2_QOS_KEYS
    assert meta['files'][0]['message_count'] == 201 and meta['ros_distro'] == 'jazzy'

    with open(bag / 'run1_0.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert isinstance(reader, SeekingReader)
        assert reader.get_header().profile == 'ros2'
        s = reader.get_summary()
        assert s.statistics.message_count == 201 and s.statistics.chunk_count >= 1
        assert all(ci.message_index_offsets for ci in s.chunk_indexes)
        assert {ci.compression for ci in s.chunk_indexes} == {
            'zstd' if compression == 'zstd' else ''}
        channel = next(c for c in s.channels.values() if c.topic == '/odom')
        assert channel.message_encoding == 'cdr'
        assert s.schemas[channel.schema_id].encoding == 'ros2msg'
        assert channel.metadata['topic_type_hash'] == type_hash('nav_msgs/msg/Odometry')
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert list(qos[0]) == ROSBAG2_QOS_KEYS and qos[0]['reliability'] == 'reliable'
        # The rosbag2 metadata record carries the same metadata, serialized: written when the
        # file is opened (no topics yet, as rosbag2's SequentialWriter::open calls
        # update_metadata) and again when it is finished (the last one is the bag's).
        records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        assert len(records) == 2
        opened = yaml.safe_load(records[0].metadata['serialized_metadata'])
        assert opened['message_count'] == 0 and opened['topics_with_message_count'] == []
        assert opened['relative_file_paths'] == ['run1_0.mcap']
        # As a Jazzy file shows it (`mcap list metadata`): right after the header, starting
        # at time_point::max with duration 0 while nothing is recorded yet.
        assert opened['starting_time'] == {'nanoseconds_since_epoch': 2**63 - 1}
        assert opened['duration'] == {'nanoseconds': 0}
        header_end = 8 + 9 + 4 + len('ros2') + 4 + len(LIBRARY)
        assert min(i.offset for i in s.metadata_indexes) == header_end
        assert yaml.safe_load(records[-1].metadata['serialized_metadata']) == meta
        # mcap_ros2's decoder (an independent CDR reader using our schema text) decodes all.
        decoded = [(c.topic, m.log_time, m.publish_time, d) for _, c, m, d in
                   reader.iter_decoded_messages(topics=['/odom'])]
    assert len(decoded) == 200
    for i, (topic, log_time, publish_time, msg) in enumerate(decoded):
        assert topic == '/odom'
        assert log_time == 10**9 + i * 10**7 and publish_time == log_time - 1000
        assert msg.pose.pose.position.x == pytest.approx(0.1 * i)
        assert msg.header.frame_id == 'odom' and msg.child_frame_id == 'base_link'
    # The streaming readers read the whole file front to back, footer included.
    data = (bag / 'run1_0.mcap').read_bytes()
    n_stream = sum(1 for _ in NonSeekingReader(io.BytesIO(data)).iter_messages())
    records = list(StreamReader(io.BytesIO(data), validate_crcs=True).records)
    assert n_stream == 201 and type(records[-1]).__name__ == 'Footer'
    # Our reader: the real message classes, in log-time order.
    ours = list(read_messages(bag, ['/odom']))
    assert [t for _, _, t in ours] == [d[1] for d in decoded]
    assert all(isinstance(m, Odometry) for _, m, _ in ours)
    assert ours[37][1] == _odometry(37)


def test_single_file_and_split_by_size_and_duration(tmp_path):
    single = tmp_path / 'one.mcap'
    _write_bag(single, n=50)
    assert single.is_file() and not (tmp_path / 'metadata.yaml').exists()
    assert summary(single).message_count == 51
    bag = tmp_path / 'split'
    _write_bag(bag, n=300, compression='none', chunk_size=4096, max_bag_size=40_000)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    files = meta['relative_file_paths']
    assert len(files) >= 2 and files[0] == 'split_0.mcap' and files[1] == 'split_1.mcap'
    assert sum(f['message_count'] for f in meta['files']) == 301
    assert [t for _, _, t in read_messages(bag, ['/odom'])] == [
        10**9 + i * 10**7 for i in range(300)]
    # Every split file is complete and has the schemas and channels it needs.
    for name in files:
        assert summary(bag / name).complete
    timed = tmp_path / 'timed'
    _write_bag(timed, n=300, max_bag_duration_ns=10**9)  # 3 s of messages at 100 Hz
    s = summary(timed)
    assert len(s.files) == 3 and s.message_count == 301
    assert s.topics['/odom'].rate_hz == pytest.approx(300 / 2.99)  # 300 over 2.99 s


def test_tf_message_cdr_matches_an_independent_encoder():
    from kin_ros.interfaces.definitions import message_definition as definition
    text = definition('tf2_msgs/msg/TFMessage')
    assert text.startswith('geometry_msgs/TransformStamped[] transforms\n')
    transforms = []
    for i, (parent, child) in enumerate([('map', 'odom'), ('odom', 'base_link_long_name'),
                                         ('base_link', 'l')]):
        ts = TransformStamped()
        ts.header.stamp.sec, ts.header.stamp.nanosec = 1_700_000_000 + i, 123 + i
        ts.header.frame_id, ts.child_frame_id = parent, child
        ts.transform.translation.x, ts.transform.translation.y = 1.5 * i, -2.0
        ts.transform.rotation.z, ts.transform.rotation.w = 0.6, 0.8
        transforms.append(ts)
    for k in range(len(transforms) + 1):
        data = encode_tf_message(transforms[:k])
        decoded = generate_dynamic('tf2_msgs/msg/TFMessage', text)['tf2_msgs/msg/TFMessage'](
            data)
        assert len(decoded.transforms) == k
        for got, want in zip(decoded.transforms, transforms):
            assert got.header.frame_id == want.header.frame_id
            assert got.child_frame_id == want.child_frame_id
            assert got.header.stamp.nanosec == want.header.stamp.nanosec
            assert got.transform.translation.x == want.transform.translation.x
            assert got.transform.rotation.z == want.transform.rotation.z
        encode = serialize_dynamic('tf2_msgs/msg/TFMessage', text)['tf2_msgs/msg/TFMessage']
        plain = {'transforms': [
            {'header': {'stamp': {'sec': t.header.stamp.sec, 'nanosec': t.header.stamp.nanosec},
                        'frame_id': t.header.frame_id},
             'child_frame_id': t.child_frame_id,
             'transform': {'translation': {'x': t.transform.translation.x,
                                           'y': t.transform.translation.y,
                                           'z': t.transform.translation.z},
                           'rotation': {'x': t.transform.rotation.x,
                                        'y': t.transform.rotation.y,
                                        'z': t.transform.rotation.z,
                                        'w': t.transform.rotation.w}}}
            for t in transforms[:k]]}
        assert bytes(encode(plain)) == data
    # One transform: the element bytes equal rclpy's TransformStamped CDR, realigned.
    single = serialize_message(transforms[0])
    assert encode_tf_message(transforms[:1])[8:24] == single[4:20]


_ENUM = st.sampled_from
_PROFILE = st.fixed_dictionaries({
    'history': _ENUM(['keep_last', 'keep_all', 'system_default', 'unknown']),
    'depth': st.integers(0, 10_000),
    'reliability': _ENUM(['reliable', 'best_effort', 'system_default', 'best_available']),
    'durability': _ENUM(['volatile', 'transient_local', 'system_default', 'best_available']),
    'deadline': st.fixed_dictionaries({'sec': st.integers(0, 9223372035),
                                       'nsec': st.integers(0, 999_999_999)}),
    'lifespan': st.fixed_dictionaries({'sec': st.integers(0, 9223372035),
                                       'nsec': st.integers(0, 999_999_999)}),
    'liveliness': _ENUM(['automatic', 'manual_by_topic', 'system_default']),
    'liveliness_lease_duration': st.fixed_dictionaries({'sec': st.integers(0, 100),
                                                        'nsec': st.integers(0, 999_999_999)}),
    'avoid_ros_namespace_conventions': st.booleans(),
})


@settings(max_examples=60, deadline=None)
@given(profiles=st.lists(_PROFILE, max_size=3))
def test_qos_profiles_round_trip_through_yaml(profiles):
    text = dump_qos_profiles(profiles)
    assert parse_qos_profiles(text) == profiles
    assert yaml.safe_load(text) == (profiles or [])


@settings(max_examples=25, deadline=None)
@given(times=st.lists(st.tuples(st.sampled_from(['/a', '/b', '/c']),
                                st.integers(0, 5 * 10**9)), min_size=1, max_size=120),
       chunk=st.sampled_from([256, 4096, 1 << 20]))
def test_written_messages_read_back_in_log_time_order(tmp_path_factory, times, chunk):
    from std_msgs.msg import String
    path = tmp_path_factory.mktemp('prop') / 'p.mcap'
    with BagWriter(path, chunk_size=chunk, compression='none') as w:
        for topic in ('/a', '/b', '/c'):
            w.add_topic(topic, 'std_msgs/msg/String', [])
        for i, (topic, t) in enumerate(times):
            w.write(topic, serialize_message(String(data=f'{i}')), t, t)
            if i % 17 == 16:
                w.flush()
    got = [(topic, int(m.data), t) for topic, m, t in read_messages(path)]
    assert [t for *_, t in got] == sorted(t for _, t in times)
    assert sorted(got) == sorted((topic, i, t) for i, (topic, t) in enumerate(times))
    s = summary(path)
    assert s.message_count == len(times)
    assert s.start_ns == min(t for _, t in times) and s.end_ns == max(t for _, t in times)
    for topic in ('/a', '/b', '/c'):
        n = sum(1 for x, _ in times if x == topic)
        assert (s.topics[topic].count if topic in s.topics else 0) == n


def _index_disagreements(path) -> tuple[int, list[str]]:
    """Scan a file with the mcap library: (messages in its chunks, index entries that disagree).

    An entry disagrees when its offset falls outside its chunk's data or the record there is
    not a message of that channel and log time.
    """
    problems, messages, raw = [], 0, b''
    with open(path, 'rb') as stream:
        records = StreamReader(stream, emit_chunks=True).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception:   # noqa: BLE001 - the file ends without a footer
                break
            if isinstance(record, Chunk):
                raw = (zstandard.ZstdDecompressor().decompress(
                    record.data, max_output_size=record.uncompressed_size)
                    if record.compression == 'zstd' else record.data)
                messages += sum(isinstance(item, McapMessage) for item in _chunk_records(raw))
            elif isinstance(record, MessageIndex):
                for log_time, offset in record.records:
                    item = next(_chunk_records(raw[offset:]), None) if offset < len(
                        raw) else None
                    if not isinstance(item, McapMessage) or (
                            item.log_time, item.channel_id) != (log_time, record.channel_id):
                        problems.append(f'channel {record.channel_id} @ {log_time}: offset '
                                        f'{offset} of a chunk of {len(raw)} bytes')
    return messages, problems


def _chunk_records(raw: bytes):
    """Yield the records in a chunk's data (the mcap library's reader, to the data's end)."""
    records = StreamReader(io.BytesIO(raw), skip_magic=True).records
    while True:
        try:
            yield next(records)
        except (StopIteration, EndOfFile):
            return


@pytest.mark.parametrize('where', ['flush', 'chunk_full', 'close'])
def test_a_write_interrupted_inside_a_chunk_leaves_no_index_that_contradicts_it(
        tmp_path, monkeypatch, where):
    # KeyboardInterrupt (or a full disk) inside the MCAP writer's chunk close: the chunk's data
    # is already taken while its message index is not. Finishing such a file used to write an
    # empty chunk with a full index (Foxglove: "Message offset beyond chunk bounds").
    path = tmp_path / 'cut.mcap'
    writer = BagWriter(path, chunk_size=4096 if where == 'chunk_full' else 1 << 20)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_to_dict(QoSProfile(depth=10))])
    data = [serialize_message(_odometry(i)) for i in range(60)]
    for i in range(20):
        writer.write('/odom', data[i], 10**9 + i * 10**7)
    writer.flush()   # 20 messages in one complete chunk
    compress = mcap_writer.zstandard.compress

    def interrupted(chunk_data):
        monkeypatch.setattr(mcap_writer.zstandard, 'compress', compress)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        monkeypatch.setattr(mcap_writer.zstandard, 'compress', interrupted)
        for i in range(20, 60):
            writer.write('/odom', data[i], 10**9 + i * 10**7)
        if where == 'flush':
            writer.maybe_flush(now=time.monotonic() + 10.0)
        elif where == 'close':
            writer.close()
    assert writer.damaged
    writer.close()   # what a `with` block or the recorder's exit does next: nothing more
    writer.write('/odom', data[0], 2 * 10**9)   # ignored: the file is closed
    messages, problems = _index_disagreements(path)
    assert problems == [] and messages == 20, problems[:3]
    with pytest.warns(BagWarning, match='truncated'):
        got = [log_time for _, _, log_time in read_messages(path, raw=True)]
    assert got == [10**9 + i * 10**7 for i in range(20)]
    recover(path, tmp_path / 'fixed.mcap')
    assert summary(tmp_path / 'fixed.mcap').message_count == 20


def test_finished_recordings_have_indexes_that_agree_with_their_chunks(tmp_path):
    for name, kw in (('one', {}), ('small', {'chunk_size': 2048})):
        _write_bag(tmp_path / name, n=300, **kw)
        for file in sorted((tmp_path / name).glob('*.mcap')):
            messages, problems = _index_disagreements(file)
            assert problems == [] and messages == 301, (file, problems[:3])
