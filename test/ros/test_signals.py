"""Ctrl-C twice (at 0, 20, 50 and 100 ms) and SIGTERM end every executable with status 0.

A second SIGINT used to land in the destroy and shutdown steps (a KeyboardInterrupt traceback),
or after Python had given SIGINT its default action back while finalizing (status -2). Each
executable gets one double SIGINT, its spacing taken in turn from ``SPACINGS`` so that every
spacing reaches several executables, and one SIGTERM; the signals go to the process group, as a
terminal's Ctrl-C does. The recorders' files are complete afterwards.
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from kin_ros.bag.reader import summary

from conftest import wait_for
from procs import executable
from test_clean_shutdown import START

SPACINGS = (0.0, 0.02, 0.05, 0.1)

#: `kin_ros` itself: its `bag record` runs under kin_ros.nodes.runtime like the executables.
RUNS = dict(START, kin_ros=(
    lambda d: ['bag', 'record', '-o', str(d / 'cli_bag'), '/signals_unused'],
    lambda probe, out: 'mcap_record' in probe.node.get_node_names(), 0, 'mcap_record: wrote'))
NAMES = sorted(RUNS)
CASES = [pytest.param(name, 'double', SPACINGS[i % len(SPACINGS)],
                      id=f'{name}-sigint-twice-{SPACINGS[i % len(SPACINGS)] * 1000:.0f}ms')
         for i, name in enumerate(NAMES)]
CASES += [pytest.param(name, 'term', 0.0, id=f'{name}-sigterm') for name in NAMES]


def test_every_spacing_reaches_several_executables():
    spacings = [case.values[2] for case in CASES if case.values[1] == 'double']
    assert all(spacings.count(s) >= 3 for s in SPACINGS), spacings


#: Executable -> its recording (in the test's directory), complete after the signals.
RECORDINGS = {'mcap_record': 'rec', 'kin_ros': 'cli_bag', 'demo': 'demo'}


@pytest.mark.parametrize(('name', 'how', 'spacing'), CASES)
def test_signals_end_cleanly(spawn, probe, tmp_path, name, how, spacing):
    make_args, started, _status, farewell = RUNS[name]
    args = make_args(tmp_path)
    proc = spawn([executable(name), *args], stdin=subprocess.PIPE)
    assert wait_for(lambda: started(probe, spawn.output(proc)) or proc.poll() is not None,
                    timeout=60), spawn.output(proc)
    assert proc.poll() is None, spawn.output(proc)
    if how == 'double':
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(spacing)
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        status = proc.wait(timeout=45)
    except subprocess.TimeoutExpired:
        status = None
    out = spawn.output(proc)
    assert status == 0, out
    assert 'Traceback' not in out, out
    if farewell:
        assert farewell in out, out
    if name in RECORDINGS:
        info = summary(tmp_path / RECORDINGS[name])
        assert info.complete and not info.problems, (info.problems, out)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['sigint', 'sigterm'])
def test_a_command_started_with_sigint_ignored_still_ends_on_ctrl_c_and_sigterm(spawn, probe,
                                                                               sig):
    # A background job of a script inherits SIGINT ignored; ros2cli (rclpy's handlers) still
    # stops on Ctrl-C, and so must `kin_ros topic echo`, leaving the graph as it goes.
    proc = spawn([executable('kin_ros'), 'topic', 'echo', '/signals_echo',
                  'std_msgs/msg/String'],
                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert wait_for(lambda: probe.node.count_subscribers('/signals_echo') == 1
                    or proc.poll() is not None, timeout=60), spawn.output(proc)
    os.killpg(proc.pid, sig)
    assert proc.wait(timeout=30) == 2, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc)
    assert wait_for(lambda: probe.node.count_subscribers('/signals_echo') == 0, timeout=30)


STUCK_TEARDOWN = r"""
import sys, time
from rclpy.node import Node
from kin_ros.nodes import runtime
runtime.TEARDOWN_LIMIT_S = 1.0


class Stuck(Node):
    def destroy_node(self):
        print('destroying', flush=True)
        time.sleep(60)   # a teardown that never returns, as a thread stuck below Python


sys.exit(runtime.run('stuck', None, lambda _options: Stuck('stuck_teardown')))
"""


def test_a_teardown_that_never_ends_is_cut_with_every_threads_stack(spawn, probe):
    proc = spawn([sys.executable, '-c', STUCK_TEARDOWN], name='stuck')
    assert wait_for(lambda: 'stuck_teardown' in probe.node.get_node_names()
                    or proc.poll() is not None, timeout=60), spawn.output(proc)
    started = time.monotonic()
    os.kill(proc.pid, signal.SIGINT)
    assert wait_for(lambda: 'destroying' in spawn.output(proc), timeout=30), spawn.output(proc)
    os.kill(proc.pid, signal.SIGTERM)   # ignored from the teardown on, as a second Ctrl-C
    status = proc.wait(timeout=30)
    out = spawn.output(proc)
    assert status == 1, out
    assert 'Timeout (0:00:01)!' in out and 'in destroy_node' in out, out
    assert time.monotonic() - started < 20, out


FOREGROUND = """
import sys
import time

from rclpy.node import Node

from kin_ros.nodes import runtime

MODE = sys.argv.pop(1)   # the rest is the command line run() reads


def foreground(stop):
    if MODE == 'wait':
        print('foreground: waiting', flush=True)
        began = time.monotonic()
        woke = stop.wait(60.0)
        print(f'foreground: woke {woke} after {time.monotonic() - began:.3f} s', flush=True)
        return 0
    steps = counted = 0
    print('foreground: running', flush=True)
    while not stop.is_set():
        steps += 1
        sum(range(20000))   # the work between a publish and its count
        counted += 1
    print(f'foreground: ended, {steps} steps, {counted} counted', flush=True)
    return 0


# wake 5 s: the spin thread looks at a pending interrupt only that often, so a prompt end
# comes from the foreground's own stop.
sys.exit(runtime.run('fg', None, lambda _options: runtime.Spin(
    [Node('fg_' + MODE)], wake=5.0, foreground=foreground)))
"""


def start_foreground(spawn, mode: str, ready: str) -> subprocess.Popen:
    """Start FOREGROUND in ``mode``; return once it printed ``ready`` (and 0.3 s on)."""
    proc = spawn([sys.executable, '-c', FOREGROUND, mode], name=f'fg_{mode}')
    assert wait_for(lambda: ready in spawn.output(proc) or proc.poll() is not None,
                    timeout=60), spawn.output(proc)
    assert proc.poll() is None, spawn.output(proc)
    time.sleep(0.3)
    return proc


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_ends_a_foreground_after_its_step_never_inside_it(spawn, sig):
    proc = start_foreground(spawn, 'work', 'foreground: running')
    for _ in range(3):   # as often as a user presses it
        os.kill(proc.pid, sig)
        time.sleep(0.01)
    assert proc.wait(timeout=30) == 0, spawn.output(proc)
    out = spawn.output(proc)
    ended = [line.split() for line in out.splitlines() if line.startswith('foreground: ended')]
    assert len(ended) == 1 and ended[0][2] == ended[0][4] and int(ended[0][2]) > 0, out
    assert 'Traceback' not in out, out


def test_ctrl_c_wakes_a_foreground_waiting_on_its_stop(spawn):
    proc = start_foreground(spawn, 'wait', 'foreground: waiting')
    os.kill(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=30) == 0, spawn.output(proc)
    out = spawn.output(proc)
    woke = [line.split() for line in out.splitlines() if line.startswith('foreground: woke')]
    # Seen within InterruptibleStop.POLL_S (0.05 s); a plain event would wait for the spin
    # thread (5 s) and a KeyboardInterrupt would print nothing.
    assert len(woke) == 1 and woke[0][2] == 'True' and float(woke[0][4]) < 2.5, out


EXECUTOR_INTERRUPTED = """
import os
import signal
import sys

from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node

from kin_ros.nodes import runtime

MODE = sys.argv.pop(1)   # the rest is the command line run() reads
build = MultiThreadedExecutor.__init__


def interrupted_init(self, *args, **kwargs):
    # Ctrl-C the moment the executor is being built (Python runs the handler right here).
    os.kill(os.getpid(), signal.SIGINT)
    build(self, *args, **kwargs)


MultiThreadedExecutor.__init__ = interrupted_init


def start(_options):
    node = Node('interrupted_' + MODE)
    print('started', flush=True)
    if MODE == 'beside':
        return runtime.Spin([node], foreground=lambda stop: print('foreground', stop.wait(30.0),
                                                                  flush=True))
    return runtime.Spin([node], on_exit=lambda ending: print('on_exit', ending.interrupted,
                                                             flush=True))


sys.exit(runtime.run('interrupted', None, start))
"""


@pytest.mark.parametrize('mode', ['spin', 'beside'])
def test_ctrl_c_while_the_executor_is_built_ends_cleanly(spawn, mode):
    # One CI run: the second SIGINT of a double Ctrl-C landed in MultiThreadedExecutor's
    # __init__ (between start and the spin loop); the half-built executor's __del__ raised.
    proc = spawn([sys.executable, '-c', EXECUTOR_INTERRUPTED, mode], name=f'interrupted_{mode}')
    assert proc.wait(timeout=60) == 0, spawn.output(proc)
    out = spawn.output(proc)
    assert 'Traceback' not in out and 'Exception ignored' not in out, out
    assert ('foreground True' if mode == 'beside' else 'on_exit True') in out, out
