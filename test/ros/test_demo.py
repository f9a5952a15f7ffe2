"""The demo end to end: it records, answers the lecture's question, summarises, and survives ^C.

Each test runs ``demo`` in its own process group (the ``spawn`` fixture) with a short
``--duration`` into a temporary directory, then checks the recording through ``kin_ros.bag``.
"""

import math
import os
from pathlib import Path
import re
import signal
import socket
import sys

import numpy as np
import pytest

from kin_ros.bag import buffer_from_bag, read_messages, summary, trajectory
from kin_ros.demo.report import path_length
from kin_ros.demo.settings import load_settings

from conftest import wait_for

pytestmark = pytest.mark.slow

ANSWER = re.compile(r'object in (\S+): \(([-+\d.]+), ([-+\d.]+), ([-+\d.]+)\) m  '
                    r'\(stamp (\d+) ns\)')
TRAVELLED = re.compile(r'(\w+): (\d+) odometry messages .*travelled ([\d.]+) m, final pose in '
                       r'(\S+): x = ([-+\d.]+) m, y = ([-+\d.]+) m, yaw = ([-+\d.]+) rad')
PIDS = re.compile(r'\((mcap_record|bringup|foxglove_bridge), pid (\d+)')
SETTINGS = load_settings()
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def executable(name: str) -> str:
    """Path of an installed console script (test/conftest.py's is shadowed here)."""
    return str(Path(sys.executable).parent / name)


def answers(text: str) -> list[tuple[str, np.ndarray, int]]:
    return [(m.group(1), np.array([float(m.group(i)) for i in (2, 3, 4)]), int(m.group(5)))
            for m in ANSWER.finditer(text)]


def assert_answers_match_recording(found, bag: Path, interrupted: bool = False) -> None:
    """Each printed answer equals T_target_source p_source looked up offline at its stamp.

    The listener may hear a transform or two before the recorder's subscription has matched
    the publishers, so at most the first answer may predate the recorded transforms. After
    Ctrl-C (``interrupted``: the whole process group gets SIGINT at once) the recorder may stop
    before the last transforms the listener heard, so at most the last answer may postdate
    them too.
    """
    buffer = buffer_from_bag(bag)
    first_ns = max(buffer.frame_info(f'{r}/base_link').oldest_stamp_ns for r in SETTINGS.robots)
    last_ns = buffer.get_latest_common_time(SETTINGS.target, SETTINGS.source)
    checked = [a for a in found if first_ns <= a[2] and (not interrupted or a[2] <= last_ns)]
    assert len(checked) >= max(1, len(found) - (2 if interrupted else 1)), (first_ns, last_ns,
                                                                             found)
    for frame, point, stamp_ns in checked:
        assert frame == SETTINGS.target
        T = buffer.lookup_transform(SETTINGS.target, SETTINGS.source, stamp_ns).transform
        np.testing.assert_allclose(point, T.apply_point(SETTINGS.point), atol=2e-4)


def assert_children_gone(text: str) -> None:
    pids = [int(p) for _, p in PIDS.findall(text)]
    assert len(pids) >= 2, text
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_demo_records_answers_and_summarises(spawn, tmp_path):
    out = tmp_path / 'demo'
    proc = spawn([executable('demo'), '--duration', '8', '--output', out])
    assert proc.wait(timeout=150) == 0, spawn.output(proc)
    text = spawn.output(proc)

    # The recording: every requested topic; both odometry streams at most the sims' 50 Hz
    # (less on a loaded machine: the simulators integrate the measured dt) over the whole run.
    info = summary(out)
    assert info.complete and (out / 'metadata.yaml').exists()
    assert set(SETTINGS.record) <= set(info.topics), sorted(info.topics)
    for robot in SETTINGS.robots:
        odom = info.topics[f'/{robot}/odom']
        assert odom.type == 'nav_msgs/msg/Odometry'
        assert 5.0 < odom.rate_hz < 55.0, odom
        span_s = (odom.last_ns - odom.first_ns) * 1e-9
        assert span_s > 8.0 and odom.count == pytest.approx(odom.rate_hz * span_s, rel=0.05), odom
    statics = {t.child_frame_id for _, m, _ in read_messages(out, ['/tf_static'])
               for t in m.transforms}
    assert statics == {'robot1/odom', 'car1/odom', 'robot1/camera'}

    # The lecture's question, once a second, agrees with an offline lookup on the recording.
    found = answers(text)
    assert len(found) >= 6, text
    assert_answers_match_recording(found, out)
    moved = np.linalg.norm(found[-1][1] - found[0][1])
    assert moved > 0.5, 'the object should move in car1/base_link as both robots drive'

    # The summary: distances and final poses are what the recording says.
    buffer = buffer_from_bag(out)
    rows = {m.group(1): m for m in TRAVELLED.finditer(text)}
    assert set(rows) == set(SETTINGS.robots), text
    for robot, row in rows.items():
        traj = trajectory(out, f'/{robot}/odom')
        assert float(row.group(3)) == pytest.approx(path_length(traj.x, traj.y), abs=0.006)
        assert 1.0 < float(row.group(3)) < 8 * 0.5   # driving at 0.3 and 0.4 m/s for < 8 s
        assert row.group(4) == SETTINGS.world
        x, y, yaw = buffer.lookup_transform('world', f'{robot}/base_link').transform.to_pose2d()
        assert float(row.group(5)) == pytest.approx(x, abs=6e-4)
        assert float(row.group(6)) == pytest.approx(y, abs=6e-4)
        assert math.remainder(float(row.group(7)) - yaw, math.tau) == pytest.approx(0, abs=6e-4)
    for line in ('world', '├── car1/odom', '│   └── car1/base_link', '└── robot1/odom',
                 '        └── robot1/camera'):
        assert f'\n  {line}\n' in text, text
    assert f'mcap_replay {out}' in text

    # The pictures are real PNG files of a sensible size.
    import matplotlib.image
    for name in ('trajectories.png', 'frames.png'):
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC, name
        h, w = matplotlib.image.imread(out / name).shape[:2]
        assert h > 200 and w > 200, (name, h, w)
    assert_children_gone(text)


def test_demo_interrupted_leaves_a_valid_recording_and_live_view_stops(spawn, tmp_path):
    out = tmp_path / 'demo'
    port = free_port()
    proc = spawn([executable('demo'), '--duration', '120', '--output', out, '--live',
                  '--live-port', port])
    assert wait_for(lambda: len(answers(spawn.output(proc))) >= 3 or proc.poll() is not None,
                    timeout=90), spawn.output(proc)
    text = spawn.output(proc)
    assert f'ws://127.0.0.1:{port}' in text and 'foxglove_layout.json' in text, text
    with socket.create_connection(('127.0.0.1', port), timeout=5):
        pass   # the bridge listens on loopback
    os.killpg(proc.pid, signal.SIGINT)   # what Ctrl-C does to the demo's process group
    assert proc.wait(timeout=90) == 0, spawn.output(proc)
    text = spawn.output(proc)
    assert 'interrupted' in text

    info = summary(out)
    assert info.complete, info.problems
    odom = list(read_messages(out, ['/robot1/odom']))
    assert len(odom) > 2 * 5
    assert_answers_match_recording(answers(text), out, interrupted=True)
    assert (out / 'trajectories.png').read_bytes()[:8] == PNG_MAGIC
    assert_children_gone(text)
    with pytest.raises(OSError):
        socket.create_connection(('127.0.0.1', port), timeout=2).close()


# -- the demo's pure parts: no processes ---------------------------------------------------------

def test_tree_text_draws_the_lectures_tree():
    from kin_ros.demo.report import tree_text
    parents = {'B': 'A', 'C': 'B', 'D': 'A', 'E': 'D', 'F': 'A', 'G': 'F', 'y': 'x'}
    assert tree_text(parents) == '\n'.join([
        'A', '├── B', '│   └── C', '├── D', '│   └── E', '└── F', '    └── G', 'x', '└── y'])


def test_path_length_of_a_sampled_circle():
    t = np.linspace(0.0, 2 * np.pi, 10001)
    assert path_length(2.0 * np.cos(t), 2.0 * np.sin(t)) == pytest.approx(4 * np.pi, rel=1e-6)
    assert path_length(np.array([1.0]), np.array([2.0])) == 0.0


def test_prepare_output_replaces_a_recording_and_refuses_anything_else(tmp_path):
    from kin_ros.nodes.demo import prepare_output
    out = tmp_path / 'demo'
    out.mkdir()
    for name in ('metadata.yaml', 'demo_0.mcap', 'trajectories.png'):
        (out / name).write_bytes(b'x')
    prepare_output(out)
    assert not out.exists() and out.parent.is_dir()
    out.mkdir()
    (out / 'notes.txt').write_text('mine')
    with pytest.raises(ValueError, match='notes.txt'):
        prepare_output(out)
    assert (out / 'notes.txt').exists()


def test_demo_yaml_scene_matches_its_question():
    from kin_ros.nodes.bringup import load_config
    from kin_ros.nodes.demo import parse_command_line
    config = load_config(SETTINGS.config)
    sims = {(e.type, e.namespace): e.parameters for e in config.nodes if e.type.endswith('_sim')}
    assert sims[('diff_drive_sim', 'robot1')]['wheel_radius'] == 0.05
    assert sims[('diff_drive_sim', 'robot1')]['wheel_separation'] == 0.15
    assert ('ackermann_sim', 'car1') in sims
    statics = {(t['parent'], t['child']) for e in config.nodes for t in e.transforms}
    assert statics == {('world', 'robot1/odom'), ('world', 'car1/odom'),
                       ('robot1/base_link', 'robot1/camera')}
    patterns = {e.namespace: e.parameters['pattern'] for e in config.nodes
                if e.type == 'drive_pattern'}
    assert patterns == {'robot1': 'figure_eight', 'car1': 'lane_change'}
    assert (SETTINGS.source, SETTINGS.target) == ('robot1/camera', 'car1/base_link')
    assert {f'/{r}/{t}' for r in SETTINGS.robots for t in ('odom', 'joint_states', 'cmd_vel')} \
        | {'/tf', '/tf_static'} <= set(SETTINGS.record)
    assert SETTINGS.duration < 60
    with pytest.raises(SystemExit):
        parse_command_line(['--duration', '0'])
