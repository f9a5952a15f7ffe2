"""Reliability of recordings: bad files, and a recorder stopped every way while a simulator runs.

Bad files given to the ``kin_ros`` command each give one line of reason (exit 1, no
traceback). A 50 Hz ``diff_drive_sim`` is recorded by three ``mcap_record`` processes at once,
ended by SIGINT, SIGTERM and SIGKILL: the first two leave complete files with every odometry
message the simulator published while they ran (checked against a subscriber in the test); the
killed one loses less than a second and ``kin_ros bag recover`` makes it valid.
"""

from pathlib import Path
import resource
import signal
import subprocess
import time
import warnings

from geometry_msgs.msg import Twist
from mcap.writer import IndexType, Writer
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import serialize_message

from kin_ros.bag import BagWarning, read_messages, summary
from kin_ros.interfaces.definitions import schema_for
from kin_ros.ros.conversions import time_msg_to_ns

from conftest import wait_for
from procs import executable
from reliability_log import S, record

TOPICS = ('/odom', '/tf', '/joint_states')


def kin_ros(*args) -> subprocess.CompletedProcess:
    """Run the ``kin_ros`` command line as a user would."""
    return subprocess.run([executable('kin_ros'), *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def _odom_bytes(x: float, stamp_ns: int) -> bytes:
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, S)
    m.header.frame_id, m.child_frame_id = 'odom', 'base_link'
    m.pose.pose.position.x = x
    return serialize_message(m)


def bad_files(tmp: Path) -> dict[str, tuple[Path, str]]:
    """Write each kind of bad recording; return name -> (path, words of its reason)."""
    cases = {}
    empty = tmp / 'empty.mcap'
    empty.write_bytes(b'')
    cases['empty file'] = (empty, 'file is empty')
    text = tmp / 'notes.mcap'
    text.write_text('not a recording\n')
    cases['not MCAP'] = (text, 'not an MCAP file')
    foreign = tmp / 'foreign.mcap'
    with open(foreign, 'wb') as f:
        w = Writer(f)
        w.start(profile='', library='test')
        w.add_message(w.register_channel('/pose', 'json', w.register_schema('P', 'jsonschema',
                                                                            b'{}')), 1, b'{}', 1)
        w.finish()
    cases['no ROS profile'] = (foreign, "profile is '', not 'ros2'")
    alien = tmp / 'alien.mcap'
    with open(alien, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2', library='test')
        sid = w.register_schema('alien_msgs/msg/Probe', 'ros2msg', b'float64[[ x\n')
        w.add_message(w.register_channel('/probe', 'cdr', sid), 1, b'\x00\x01\x00\x00', 1)
        w.finish()
    cases['undecodable schema'] = (alien, 'cannot be decoded')
    bag = tmp / 'broken_meta'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    (bag / 'broken_meta_0.mcap').write_bytes(b'')
    cases['broken metadata.yaml'] = (bag, 'cannot parse metadata.yaml')
    cases['missing file'] = (tmp / 'nothing_here.mcap', 'no such file')
    return cases


def test_bad_files_give_one_line_reasons_on_the_command_line(tmp_path):
    for name, (path, words) in bad_files(tmp_path).items():
        # plot decodes every message (info only reads the summary): both must say why.
        for verb in (['info', path], ['plot', path, '-o', tmp_path / 'p.png']):
            r = kin_ros('bag', *verb)
            if name == 'undecodable schema' and verb[0] == 'info':
                assert r.returncode == 0    # the summary is fine; decoding is what fails
                continue
            assert r.returncode == 1, (name, verb, r.stdout, r.stderr)
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and 'Traceback' not in r.stderr, (name, r.stderr)
            if name == 'undecodable schema' and verb[0] == 'plot':
                words = 'no nav_msgs/msg/Odometry topic to plot'   # nothing it can draw
            assert lines[0].startswith('kin_ros bag: ') and words in lines[0], (name, lines)
            assert str(path) in lines[0]
    record('files', 'bad recordings on the command line (info, plot): empty, not MCAP, no ROS '
           'profile, undecodable schema, broken metadata.yaml, missing',
           '6 files x 2 commands', 'none (one line each, exit 1)')


def test_summary_missing_reads_every_message_and_recover_adds_it(tmp_path):
    plain = tmp_path / 'plain.mcap'
    with open(plain, 'wb') as f:
        w = Writer(f, index_types=IndexType.NONE, use_statistics=False,
                   use_summary_offsets=False, repeat_channels=False, repeat_schemas=False)
        w.start(profile='ros2', library='test')
        s = schema_for('nav_msgs/msg/Odometry')
        cid = w.register_channel('/odom', 'cdr', w.register_schema(s.name, s.encoding, s.data))
        for i in range(50):
            w.add_message(cid, S + i, _odom_bytes(float(i), S + i), S + i)
        w.finish()
    with pytest.warns(BagWarning, match='no summary section'):
        got = [m.pose.pose.position.x for _, m, _ in read_messages(plain)]
    assert got == [float(i) for i in range(50)]
    r = kin_ros('bag', 'recover', plain, tmp_path / 'fixed')
    assert r.returncode == 0, r.stderr
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        s = summary(tmp_path / 'fixed')
        again = [m.pose.pose.position.x for _, m, _ in read_messages(tmp_path / 'fixed')]
    assert s.complete and s.message_count == 50 and again == got


def _stamps(path, topic='/odom') -> list[int]:
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', BagWarning)
        return [time_msg_to_ns(m.header.stamp) for _, m, _ in read_messages(path, [topic])]


def _count(output: str, topic: str) -> int:
    import re
    found = re.findall(rf'{re.escape(topic)} (\d+) msgs', output)
    return int(found[-1]) if found else 0


def test_recorder_ended_by_sigint_sigterm_and_sigkill_while_a_simulator_runs(
        spawn, probe, tmp_path):
    seen = probe.collect(Odometry, 'odom')
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-p', 'cmd_vel_timeout:=0.0'])
    cmd = probe.node.create_publisher(Twist, 'cmd_vel', 10)
    drive = Twist()
    drive.linear.x, drive.angular.z = 0.4, 0.5
    probe.node.create_timer(0.1, lambda: cmd.publish(drive))
    assert wait_for(lambda: len(seen) > 10, 40), spawn.output(sim)
    recorders = {
        'int': spawn([executable('mcap_record'), '-o', tmp_path / 'int', *TOPICS],
                     name='rec_int'),
        'term': spawn([executable('mcap_record'), '-o', tmp_path / 'term.mcap', *TOPICS,
                       '--compression', 'none'], name='rec_term'),
        'kill': spawn([executable('mcap_record'), '-o', tmp_path / 'kill', *TOPICS],
                      name='rec_kill'),
    }
    for proc in recorders.values():
        assert wait_for(lambda p=proc: _count(spawn.output(p), '/odom') >= 100, 60), \
            spawn.output(proc)
    killed_at = time.time_ns()
    spawn.stop(recorders['kill'], signal.SIGKILL)
    assert spawn.stop(recorders['int'], signal.SIGINT, timeout=20) == 0
    assert spawn.stop(recorders['term'], signal.SIGTERM, timeout=20) == 0
    assert sim.poll() is None

    def published_through(last_ns: int) -> list[int]:
        # The probe is another subscriber: it may not yet have what a recorder last wrote.
        assert wait_for(lambda: time_msg_to_ns(seen[-1].header.stamp) >= last_ns, 20)
        return sorted(time_msg_to_ns(m.header.stamp) for m in list(seen))

    figures = {}
    for name, path in (('int', tmp_path / 'int'), ('term', tmp_path / 'term.mcap')):
        with warnings.catch_warnings():
            warnings.simplefilter('error', BagWarning)
            s = summary(path)
            got = _stamps(path)
        assert s.complete and set(TOPICS) <= set(s.topics)
        # Nothing lost: every message the simulator published between the first and the last
        # one recorded is in the file, in order, once.
        expected = [t for t in published_through(got[-1]) if got[0] <= t <= got[-1]]
        assert got == expected, (name, len(got), len(expected))
        figures[name] = len(got)

    # SIGKILL: read up to the last complete chunk; at most the last second is missing.
    kill = tmp_path / 'kill'
    with pytest.warns(BagWarning, match='truncated'):
        kept = list(read_messages(kill, ['/odom']))
    # The rosbag2 metadata record written when the file was opened survived the SIGKILL.
    killed_meta = summary(kill).metadata
    assert killed_meta is not None and killed_meta['ros_distro'] == 'jazzy', killed_meta
    assert killed_meta['relative_file_paths'] == ['kill_0.mcap']
    last_log = kept[-1][2]
    lost_s = (killed_at - last_log) * 1e-9
    assert lost_s < 1.0, lost_s
    got = [time_msg_to_ns(m.header.stamp) for _, m, _ in kept]
    assert got == [t for t in published_through(got[-1]) if got[0] <= t <= got[-1]]
    r = kin_ros('bag', 'recover', kill, tmp_path / 'kill_fixed')
    assert r.returncode == 0, r.stderr
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        fixed = summary(tmp_path / 'kill_fixed')
        assert _stamps(tmp_path / 'kill_fixed') == got
    assert fixed.complete and (tmp_path / 'kill_fixed' / 'metadata.yaml').exists()
    record('faults', 'mcap_record of a running simulator ended by SIGINT / SIGTERM / SIGKILL',
           f'{figures["int"]} / {figures["term"]} / {len(got)} odometry messages',
           f'none / none / last {lost_s:.2f} s (SIGKILL; recover made it valid)',
           sigkill_lost_s=round(lost_s, 3))


def test_a_message_that_does_not_decode_as_its_type_gives_one_line(tmp_path):
    path = tmp_path / 'corrupt.mcap'
    with open(path, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2', library='test')
        sid = w.register_schema('nav_msgs/msg/Odometry', 'ros2msg', b'')
        w.add_message(w.register_channel('/odom', 'cdr', sid), 1, b'\x00\x01\x00\x00\x05', 1)
        w.finish()
    # Bytes that are not an Odometry are never returned as one: the message is skipped and the
    # one warning of the file says so.
    with pytest.warns(BagWarning, match='1 messages on /odom do not decode') as caught:
        assert list(read_messages(path)) == []
    assert len([w for w in caught if issubclass(w.category, BagWarning)]) == 1
    r = kin_ros('bag', 'plot', path, '-o', tmp_path / 'p.png')
    assert r.returncode == 1 and 'Traceback' not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 2 and 'Traceback' not in r.stderr, r.stderr
    assert lines[0].startswith('kin_ros bag: warning: ') and 'do not decode' in lines[0]
    assert lines[1].startswith('kin_ros bag: ') and 'no odometry message of /odom' in lines[1]


def test_an_output_path_that_cannot_be_created_gives_one_line(spawn):
    for out in ('/proc/no_such_dir/bag', '/proc/x.mcap'):
        rec = spawn([executable('mcap_record'), '-o', out, '/odom'])
        assert rec.wait(timeout=60) == 1
        text = spawn.output(rec)
        assert 'Traceback' not in text and text.startswith('mcap_record: cannot create'), text


def _disk_of_300_kb() -> None:
    """Limit the files the child writes to 300 kB: its 'disk' fills up (EFBIG)."""
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))


def test_a_full_disk_stops_the_recorder_cleanly_with_a_readable_file(spawn, tmp_path):
    sim = spawn([executable('diff_drive_sim')])
    rec = spawn([executable('mcap_record'), '-o', tmp_path / 'full', *TOPICS,
                 '--compression', 'none'], preexec_fn=_disk_of_300_kb)
    assert wait_for(lambda: rec.poll() is not None, 90), spawn.output(rec)
    out = spawn.output(rec)
    assert rec.returncode == 1 and 'Traceback' not in out, out[-3000:]
    assert 'cannot write' in out and 'File too large' in out and 'recording stopped' in out
    with pytest.warns(BagWarning, match='truncated'):
        n = len(list(read_messages(tmp_path / 'full')))
    assert n > 100
    r = kin_ros('bag', 'recover', tmp_path / 'full', tmp_path / 'fixed')
    assert r.returncode == 0, r.stderr
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        s = summary(tmp_path / 'fixed')
    assert s.complete and s.message_count == n and sim.poll() is None
    record('faults', 'full disk while recording (300 kB file-size limit on mcap_record)',
           f'{n} messages written before it filled', 'none of what was written (the recorder '
           'says so and exits 1; the file reads to its last chunk; recover makes it complete)')
