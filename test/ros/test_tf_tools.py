"""The tools' outputs parsed and checked: tf_echo, view_frames, tf_monitor."""

import math
from pathlib import Path
import re
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yaml

from conftest import wait_for
from procs import executable

HERE = Path(__file__).resolve().parent
HELPER = HERE / 'tf_test_broadcaster.py'
sys.path.insert(0, str(HERE))
from tf_test_broadcaster import motion  # noqa: E402

NUMBER = r'-?\d+(?:\.\d+)?(?:e[-+]?\d+)?'
POSE = {'x': 1.5, 'y': -0.5, 'z': 0.25, 'roll': 0.1, 'pitch': 0.2, 'yaw': 0.5}


def _static_publisher(spawn, parent='world', child='sensor'):
    args = [executable('static_transform_publisher')]
    for key, value in POSE.items():
        args += [f'--{key}', str(value)]
    return spawn(args + ['--frame-id', parent, '--child-frame-id', child])


def _vector(text: str, label: str) -> np.ndarray:
    m = re.search(re.escape(label) + r' \[([^\]]*)\]', text)
    assert m, f'{label!r} missing in:\n{text}'
    return np.array([float(v) for v in m.group(1).split(',')])


def _parse_echo(text: str) -> dict:
    block = text[text.rindex('At time'):]
    lines = block.splitlines()
    i = lines.index('- Matrix:')
    return {
        'time': float(re.match(r'At time (\S+)', lines[0]).group(1)),
        'translation': _vector(block, '- Translation:'),
        'xyzw': _vector(block, '- Rotation: in Quaternion (xyzw)'),
        'rpy': _vector(block, '- Rotation: in RPY (radian)'),
        'rpy_deg': _vector(block, '- Rotation: in RPY (degree)'),
        'matrix': np.array([[float(v) for v in line.split()] for line in lines[i + 1:i + 5]]),
    }


def _publishers_up(spawn, static, dynamic) -> None:
    """Wait until both publishers have sent: the tools below listen for a fixed time."""
    assert wait_for(lambda: ' -> ' in spawn.output(static)
                    and 'broadcasting' in spawn.output(dynamic), 60), \
        spawn.output(static) + spawn.output(dynamic)


def _run(spawn, args, timeout=60):
    proc = spawn(args)
    code = proc.wait(timeout=timeout)
    return code, spawn.output(proc)


def test_tf_echo_prints_the_published_transform(spawn):
    _static_publisher(spawn)
    code, out = _run(spawn, [executable('tf_echo'), 'world', 'sensor', '--once',
                             '--precision', '6', '--timeout', '30'])
    assert code == 0, out
    got = _parse_echo(out)
    rot = Rotation.from_euler('xyz', [POSE['roll'], POSE['pitch'], POSE['yaw']])
    assert got['translation'] == pytest.approx([1.5, -0.5, 0.25], abs=1e-6)
    assert got['xyzw'] == pytest.approx(rot.as_quat(), abs=1e-6)      # scipy is x y z w
    assert got['rpy'] == pytest.approx([0.1, 0.2, 0.5], abs=1e-6)
    assert got['rpy_deg'] == pytest.approx([math.degrees(a) for a in (0.1, 0.2, 0.5)],
                                           abs=1e-6)
    expected = np.eye(4)
    expected[:3, :3] = rot.as_matrix()
    expected[:3, 3] = [1.5, -0.5, 0.25]
    assert np.allclose(got['matrix'], expected, atol=1e-6)
    # SOURCE TARGET the other way round prints the inverse.
    code, out = _run(spawn, [executable('tf_echo'), 'sensor', 'world', '--once',
                             '--precision', '6', '--timeout', '30'])
    assert code == 0, out
    assert np.allclose(_parse_echo(out)['matrix'], np.linalg.inv(expected), atol=1e-5)


def test_tf_echo_of_moving_frame_matches_its_stamp(spawn):
    """Both ends remapped to /robot/tf: the tool follows the remap like any node."""
    remap = ['--ros-args', '-r', '/tf:=/robot/tf']
    spawn([sys.executable, HELPER, 'dynamic', '--rate', '50'] + remap)
    code, out = _run(spawn, [executable('tf_echo'), 'odom', 'base_link', '--once',
                             '--precision', '8', '--timeout', '30'] + remap)
    assert code == 0, out
    got = _parse_echo(out)
    want = motion(got['time'])
    assert got['translation'] == pytest.approx(want.translation, abs=1e-6)
    assert np.allclose(got['matrix'], want.matrix(), atol=1e-6)


def test_tf_echo_unknown_frame_reports_known_frames_and_fails(spawn):
    stp = _static_publisher(spawn)
    echo = spawn([executable('tf_echo'), 'world', 'nowhere', '--once', '--timeout', '30',
                  '--rate', '5'])
    # It keeps trying and says why, naming the frames it knows once they arrive.
    assert wait_for(lambda: re.search(r'Known frames: \[.*sensor.*\]', spawn.output(echo)), 30), \
        spawn.output(echo) + spawn.output(stp)
    assert '"nowhere"' in spawn.output(echo)
    spawn.stop(echo)
    code, out = _run(spawn, [executable('tf_echo'), 'world', 'nowhere', '--once', '--timeout',
                             '1'])
    assert code == 1, out
    assert 'no transform world -> nowhere' in out


def test_view_frames_writes_yaml_dot_and_pictures(spawn, tmp_path):
    static = _static_publisher(spawn, 'odom', 'sensor')
    dynamic = spawn([sys.executable, HELPER, 'dynamic', '--rate', '50'])
    _publishers_up(spawn, static, dynamic)
    prefix = tmp_path / 'out' / 'frames'
    # The tools listen for a fixed time from their start, discovery included: under a CPU burn
    # view_frames -t 3 heard nothing (test-repeat). 10 s leaves discovery room.
    code, out = _run(spawn, [executable('view_frames'), '-t', '10', '-o', prefix, '--3d',
                             'odom'], timeout=90)
    assert code == 0, out
    for suffix in ('.yaml', '.gv', '.png', '_3d.png'):
        path = prefix.with_name('frames' + suffix)
        assert path.is_file(), out
        if suffix.endswith('png'):
            assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    frames = yaml.safe_load(prefix.with_name('frames.yaml').read_text())
    assert frames['base_link']['parent'] == 'odom'
    assert frames['sensor']['parent'] == 'odom' and frames['sensor']['static'] is True
    assert frames['base_link']['broadcaster'] == '/tf_test_dynamic'
    assert 20.0 < frames['base_link']['rate'] < 60.0          # published at 50 Hz
    assert frames['base_link']['most_recent_transform'] > frames['base_link']['oldest_transform']
    dot = prefix.with_name('frames.gv').read_text()
    assert dot.startswith('digraph G {')
    assert '"odom" -> "base_link"' in dot and '"odom" -> "sensor"' in dot
    assert 'Broadcaster: /tf_test_dynamic' in dot


def test_tf_monitor_reports_rate_and_chain_delay(spawn):
    static = _static_publisher(spawn, 'base_link', 'sensor')
    dynamic = spawn([sys.executable, HELPER, 'dynamic', '--rate', '50'])
    _publishers_up(spawn, static, dynamic)
    code, out = _run(spawn, [executable('tf_monitor'), 'odom', 'sensor', '-t', '10'],
                     timeout=90)
    assert code == 0, out
    assert 'Chain is: odom -> base_link -> sensor' in out
    m = re.search(rf'Frame: base_link, parent odom, published by (\S+), rate ({NUMBER}) Hz, '
                  rf'Average Delay: ({NUMBER}), Max Delay: ({NUMBER})', out)
    assert m, out
    assert m.group(1) == '/tf_test_dynamic'
    assert 20.0 < float(m.group(2)) < 60.0                    # published at 50 Hz
    assert 0.0 <= float(m.group(3)) <= float(m.group(4))
    net = re.search(rf'Net delay +avg = ({NUMBER}): max = ({NUMBER})', out)
    assert net and 0.0 <= float(net.group(1)) <= float(net.group(2)), out
    assert re.search(r'Frame: sensor, parent base_link, published by \S+, rate static', out)
