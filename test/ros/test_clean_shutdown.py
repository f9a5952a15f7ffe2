"""Every console script starts and stops the same way (kin_ros.nodes.runtime).

Ctrl-C and SIGTERM end it cleanly (exit 0, no traceback); a bad argument or parameter ends it
with exit status 2 and one line naming the program.
"""

import ast
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from kin_ros.bag import BagWriter
from kin_ros.bag.qos_yaml import qos_to_dict

from conftest import wait_for
from procs import executable

REPO = Path(__file__).resolve().parents[2]
GOLDEN = REPO / 'test' / 'data' / 'golden_drive'
T0 = 1_700_000_000 * 10**9


PUBLISHED = re.compile(r'mcap_replay: published (\d+) messages from ')


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_replay_interrupted_while_publishing(spawn, probe, sig):
    # Ctrl-C never cuts the player in the middle: it ends after the message going out and
    # says how many it published (at least what the probe received of one topic).
    odoms = probe.collect(Odometry, '/odom')
    proc = spawn([executable('mcap_replay'), GOLDEN, '--loop', '--rate', '2', '--no-progress'])
    assert wait_for(lambda: len(odoms) > 5, timeout=30), spawn.output(proc)
    assert spawn.stop(proc, sig) == 0, spawn.output(proc)
    out = spawn.output(proc)
    assert 'Traceback' not in out, out
    published = PUBLISHED.findall(out)
    assert len(published) == 1 and int(published[0]) >= len(odoms) > 5, (out, len(odoms))


def test_replay_interrupted_in_a_long_gap_ends_at_once(spawn, probe, tmp_path):
    # Two messages 60 s apart: Ctrl-C while the player waits for the second ends it within
    # seconds, after the one message it published.
    path = tmp_path / 'gap.mcap'
    with BagWriter(path) as w:
        w.add_topic('/gap', 'std_msgs/msg/String', [qos_to_dict(QoSProfile(depth=10))])
        for i, t_ns in enumerate((T0, T0 + 60 * 10**9)):
            w.write('/gap', serialize_message(String(data=f'm{i}')), t_ns, t_ns)
    got = probe.collect(String, '/gap')
    proc = spawn([executable('mcap_replay'), str(path), '--no-progress',
                  '--wait-for-subscribers', '1'])
    assert wait_for(lambda: got, timeout=30), spawn.output(proc)
    time.sleep(0.5)
    began = time.monotonic()
    assert spawn.stop(proc, signal.SIGINT, timeout=20) == 0, spawn.output(proc)
    assert time.monotonic() - began < 5.0, spawn.output(proc)
    assert [m.data for m in got] == ['m0']
    assert PUBLISHED.findall(spawn.output(proc)) == ['1'], spawn.output(proc)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_static_transform_publisher_interrupted(spawn, probe, sig):
    got = probe.collect_transforms('/tf_static', latched=True)
    proc = spawn([executable('static_transform_publisher'), '--x', '1', '--frame-id', 'a',
                  '--child-frame-id', 'b'])
    assert wait_for(lambda: got, timeout=20), spawn.output(proc)
    assert spawn.stop(proc, sig) == 0, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc), spawn.output(proc)


def _setup_names() -> list[str]:
    """Every console script that setup.py installs (its NODES and the ``kin_ros`` command)."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    nodes = next(node.value for node in ast.walk(tree) if isinstance(node, ast.Assign)
                 and any(getattr(t, 'id', '') == 'NODES' for t in node.targets))
    return [ast.literal_eval(node) for node in nodes.elts] + ['kin_ros']


#: name -> (a bad argument or parameter, a fragment of the one line it prints).
BAD = {
    'static_transform_publisher': (['--x', 'abc'], "argument --x: invalid float value: 'abc'"),
    'tf_echo': (['only_one_frame'], 'the following arguments are required: target'),
    'view_frames': (['-t', '-1'], '-t must be >= 0'),
    'tf_monitor': (['a'], 'give no frames or two'),
    'diff_drive_sim': (['--ros-args', '-p', 'publish_rate:=5000.0'], 'publish_rate out of range'),
    'ackermann_sim': (['--ros-args', '-p', 'max_steering_angle:=3.0'],
                      'max_steering_angle out of range'),
    'bringup': (['no_such_bringup.yaml'], "no such file 'no_such_bringup.yaml'"),
    'drive_pattern': (['--ros-args', '-p', 'speed:=-1.0'], 'speed out of range'),
    'teleop_keyboard': (['--ros-args', '-p', 'speed:=abc'], "'speed' to 'abc' of type 'STRING'"),
    'mcap_record': (['-o', 'unused'], 'name topics to record, or -a for all'),
    'mcap_replay': ([GOLDEN, '--rate', '-1'], '--rate must be a number >= 0'),
    'foxglove_bridge': (['--ros-args', '-p', 'port:=70000'], 'port out of range'),
    'demo': (['--duration', '0'], 'must be > 0'),
    'kin_ros': (['no_such_command'], "invalid choice: 'no_such_command'"),
}


def _one_line(spawn, proc) -> str:
    out = spawn.output(proc)
    assert 'Traceback' not in out, out
    lines = out.splitlines()
    assert len(lines) == 1, out
    return lines[0]


def test_every_console_script_is_covered():
    assert sorted(BAD) == sorted(_setup_names())
    assert sorted(START) == sorted(_setup_names())


@pytest.mark.parametrize('name', sorted(BAD))
def test_a_bad_argument_or_parameter_exits_2_with_one_line(spawn, name):
    args, fragment = BAD[name]
    proc = spawn([executable(name), *args])
    assert proc.wait(timeout=60) == 2, spawn.output(proc)
    line = _one_line(spawn, proc)
    assert line.startswith(f'{name}: ') and fragment in line, line


ROS_EXECUTABLES = sorted(set(BAD) - {'demo', 'kin_ros'})


@pytest.mark.parametrize('name', ROS_EXECUTABLES)
def test_malformed_ros_arguments_exit_2_with_one_line(spawn, name, tmp_path):
    own = START[name][0](tmp_path)
    proc = spawn([executable(name), *own, '--ros-args', '-r'])
    assert proc.wait(timeout=60) == 2, spawn.output(proc)
    line = _one_line(spawn, proc)
    assert line.startswith(f'{name}: bad --ros-args: ') and '-r' in line, line


def test_a_stray_ros1_style_parameter_is_refused_not_ignored(spawn):
    proc = spawn([executable('diff_drive_sim'), 'publish_rate:=10.0'])
    assert proc.wait(timeout=60) == 2, spawn.output(proc)
    assert "unexpected arguments ['publish_rate:=10.0']" in _one_line(spawn, proc)


def _bringup_file(tmp_path: Path) -> Path:
    path = tmp_path / 'one_static.yaml'
    path.write_text('nodes:\n  - type: static_transform_publisher\n    transforms:\n'
                    '      - {parent: p, child: c, translation: [1.0, 0.0, 0.0]}\n')
    return path


def _in_graph(node_name: str):
    return lambda probe, out: node_name in probe.node.get_node_names()


def _printed(text: str):
    return lambda probe, out: text in out


#: name -> (its arguments for a run that lasts until Ctrl-C, when it has started, the status
#: Ctrl-C gives, what it printed on the way out).
START = {
    'static_transform_publisher': (
        lambda d: ['--x', '1', '--frame-id', 'p', '--child-frame-id', 'c'],
        _printed('p -> c: translation'), 0, None),
    'tf_echo': (lambda d: ['p', 'c'], _printed('Waiting for transform p ->  c'), 0, None),
    'view_frames': (lambda d: ['-t', '600', '-o', str(d / 'frames')],
                    _printed('Listening to /tf'), 0, 'Generated 0 transforms'),
    'tf_monitor': (lambda d: [], _printed('RESULTS'), 0, None),
    'diff_drive_sim': (lambda d: [], _in_graph('diff_drive_sim'), 0, None),
    'ackermann_sim': (lambda d: [], _in_graph('ackermann_sim'), 0, None),
    'bringup': (lambda d: [str(_bringup_file(d))], _printed('bringup: 1 nodes'), 0, None),
    'drive_pattern': (lambda d: [], _in_graph('drive_pattern'), 0, None),
    'teleop_keyboard': (lambda d: [], _printed('Reading from the keyboard'), 0, None),
    'mcap_record': (lambda d: ['-o', str(d / 'rec'), '/odom'], _in_graph('mcap_record'), 0,
                    'mcap_record: wrote'),
    'mcap_replay': (lambda d: [GOLDEN, '--loop', '--no-progress'], _in_graph('mcap_replay'), 0,
                    None),
    'foxglove_bridge': (lambda d: ['--ros-args', '-p', 'port:=0'],
                        _printed('Foxglove WebSocket on'), 0, None),
    'demo': (lambda d: ['--duration', '120', '--output', str(d / 'demo')],
             _printed('demo: [3/4]'), 0, 'demo: interrupted'),
    # ros2cli's status after Ctrl-C is 2 (signal.SIGINT), and `kin_ros` keeps ros2cli's.
    'kin_ros': (lambda d: ['topic', 'pub', '/clean_shutdown', 'std_msgs/msg/String',
                           '{data: x}', '-r', '5'], _printed('publisher: beginning loop'), 2,
                None),
}


@pytest.mark.parametrize('name', sorted(START))
def test_every_console_script_exits_cleanly_on_sigint_after_start(spawn, probe, tmp_path,
                                                                 name):
    args, started, status, farewell = START[name]
    proc = spawn([executable(name), *args(tmp_path)], stdin=subprocess.PIPE)
    assert wait_for(lambda: started(probe, spawn.output(proc)) or proc.poll() is not None,
                    timeout=60), spawn.output(proc)
    assert proc.poll() is None, spawn.output(proc)
    assert spawn.stop(proc, signal.SIGINT, timeout=30) == status, spawn.output(proc)
    out = spawn.output(proc)
    assert 'Traceback' not in out, out
    if farewell:
        assert farewell in out, out
    if name == 'view_frames':  # Ctrl-C ends the listening early; the files are still written
        assert all((tmp_path / f'frames{ext}').is_file() for ext in ('.yaml', '.gv', '.png'))


#: A node whose timer callback runs for 1.5 s in small steps (printing ``begin``/``end``), run by
#: ``runtime.run`` with an on_exit that prints how spinning ended.
LONG_CALLBACK = """
import sys, time
from rclpy.node import Node
from kin_ros.nodes.runtime import Spin, run


def start(_options):
    node = Node('long_callback')
    if sys.argv[1:] == ['slow-start']:
        print('starting', flush=True)
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline:
            sum(range(1000))
        print('started', flush=True)

    def callback():
        print('begin', flush=True)
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline:
            sum(range(1000))   # many bytecodes: a raised Ctrl-C would land in here
        print('end', flush=True)

    node.create_timer(0.05, callback)

    def on_exit(ending):
        print(f'on_exit interrupted={ending.interrupted}', flush=True)
        return 0
    return Spin([node], threads=1, on_exit=on_exit)


raise SystemExit(run('long_callback', [], start))
"""


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_ends_spinning_between_callbacks_never_inside_one(spawn, tmp_path, sig):
    # A Ctrl-C raised inside a callback leaves whatever it was changing half done (the
    # recorder's chunk being closed: the file's index then contradicted its chunk).
    script = tmp_path / 'long_callback.py'
    script.write_text(LONG_CALLBACK)
    proc = spawn([sys.executable, script])
    assert wait_for(lambda: 'begin' in spawn.output(proc) or proc.poll() is not None,
                    timeout=30), spawn.output(proc)
    began = time.monotonic()
    assert spawn.stop(proc, sig, timeout=30) == 0, spawn.output(proc)
    out = spawn.output(proc)
    lines = [line for line in out.splitlines() if line in ('begin', 'end') or
             line.startswith('on_exit')]
    # Every callback that began also ended, and only then did the program finish.
    assert lines.count('begin') == lines.count('end') >= 1, out
    assert lines[-1] == 'on_exit interrupted=True' and lines[-2] == 'end', out
    assert 'Traceback' not in out, out
    assert time.monotonic() - began < 10, out


SPIN_TWICE = """
import itertools
from rclpy.node import Node
from kin_ros.nodes.runtime import init_ros, spin_nodes

init_ros()
node = Node('spin_twice')
ticks = itertools.count()
node.create_timer(0.02, lambda: next(ticks))
print('spinning', flush=True)
print('first', spin_nodes([node], threads=1), flush=True)
first = next(ticks)
print('second', spin_nodes([node], threads=1, until=lambda: next(ticks) > first + 10),
      flush=True)
"""


def test_a_ctrl_c_that_ended_one_spin_does_not_end_the_next(spawn, tmp_path):
    # The interrupt was noted for good: a library user's second spin_nodes returned at once.
    script = tmp_path / 'spin_twice.py'
    script.write_text(SPIN_TWICE)
    proc = spawn([sys.executable, script])
    assert wait_for(lambda: 'spinning' in spawn.output(proc) or proc.poll() is not None,
                    timeout=30), spawn.output(proc)
    assert spawn.stop(proc, signal.SIGINT, timeout=30) == 0, spawn.output(proc)
    out = spawn.output(proc)
    # The first spin was interrupted (True); the second ran its ten ticks (False).
    assert 'first True' in out and 'second False' in out, out


def test_ctrl_c_while_starting_lets_the_start_finish_and_runs_on_exit(spawn, tmp_path):
    # The recorder's node is in the graph before its start has finished; a Ctrl-C then used to
    # skip on_exit: exit 0 without finishing or reporting the recording.
    script = tmp_path / 'slow_start.py'
    script.write_text(LONG_CALLBACK)
    proc = spawn([sys.executable, script, 'slow-start'])
    assert wait_for(lambda: 'starting' in spawn.output(proc) or proc.poll() is not None,
                    timeout=30), spawn.output(proc)
    assert spawn.stop(proc, signal.SIGINT, timeout=30) == 0, spawn.output(proc)
    out = spawn.output(proc)
    assert 'started' in out and out.rstrip().endswith('on_exit interrupted=True'), out
    assert 'Traceback' not in out, out
