"""The graph daemon (``kin_ros daemon``): start, status, stop, restart, warm answers, domains.

Each test runs its commands in ROS domains of its own (claimed as a test session claims one),
so its daemons never meet another session's; every daemon a test started is ended by its pid
when the test ends, even when it fails.
"""

import os
import signal
import statistics
import subprocess
import sys
import time

import pytest

from kin_ros.commands.daemon import NODE_NAME_PREFIX
from kin_ros.dds_env import TEST_DOMAIN_IDS, claim_domain_id
from kin_ros.process_group import process_alive as alive

from conftest import wait_for
from procs import executable

#: ros2cli's point: a warm daemon answers "at once"; the issue's bound for the median (s).
WARM_MEDIAN_S = 0.5


class Domain:
    """Commands and processes in one claimed ROS domain; ends its daemon by pid at close."""

    def __init__(self, spawn):
        self.id = claim_domain_id(*TEST_DOMAIN_IDS)
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.id))
        self.spawn = spawn
        self.pids: set[int] = set()

    def run(self, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        return subprocess.run([executable('kin_ros'), *args], capture_output=True, text=True,
                              env=self.env, timeout=timeout)

    def timed(self, *args: str) -> tuple[float, subprocess.CompletedProcess]:
        t0 = time.monotonic()
        out = self.run(*args)
        return time.monotonic() - t0, out

    def start(self, args: list[str], name: str):
        return self.spawn(args, name=f'{name}_{self.id}', env={'ROS_DOMAIN_ID': str(self.id)})

    def daemon_pid(self) -> int | None:
        out = self.run('daemon', 'status', '-v')
        if 'The daemon is running' not in out.stdout:
            return None
        pid = int(out.stdout.split('pid ')[1].split(',')[0])
        self.pids.add(pid)
        return pid

    def close(self) -> None:
        self.run('daemon', 'stop')
        for pid in self.pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.fixture
def domains(spawn):
    made: list[Domain] = []

    def make() -> Domain:
        d = Domain(spawn)
        made.append(d)
        return d
    yield make
    for d in made:
        d.close()


def start_graph(d: Domain, ns: str) -> None:
    d.start([executable('diff_drive_sim'), '--ros-args', '-r', f'__ns:=/{ns}',
             '-r', '__node:=sim'], 'sim')
    d.start([executable('static_transform_publisher'), '--frame-id', f'{ns}/map',
             '--child-frame-id', f'{ns}/odom', '--ros-args', '-r', f'__node:=static_{ns}'],
            'static')


def test_start_status_stop_restart(domains):
    d = domains()
    assert d.run('daemon', 'status').stdout == 'The daemon is not running\n'
    assert d.run('daemon', 'start').stdout == 'The daemon has been started\n'
    pid = d.daemon_pid()
    assert pid is not None and alive(pid)
    assert d.run('daemon', 'start').stdout == 'The daemon is already running\n'
    # Its node is hidden, listed with -a under a name that says it is ros2cli's kind.
    assert wait_for(lambda: f'/{NODE_NAME_PREFIX}{d.id}' in d.run('node', 'list', '-a').stdout,
                    30.0)
    assert d.run('node', 'list').stdout == ''
    assert d.run('daemon', 'stop').stdout == 'The daemon has been stopped\n'
    assert not alive(pid)
    assert d.run('daemon', 'stop').stdout == 'The daemon is not running\n'
    # First use starts it again (the command itself answers without it), --no-daemon never.
    assert d.run('node', 'list', '--no-daemon').returncode == 0
    assert d.daemon_pid() is None
    assert d.run('topic', 'list').returncode == 0
    assert wait_for(lambda: d.daemon_pid() is not None, 30.0)
    assert d.daemon_pid() != pid


def test_warm_answers_are_complete_and_fast(domains):
    d = domains()
    d.run('daemon', 'start')
    start_graph(d, 'warm')
    want_nodes = {'/warm/sim', '/static_warm'}
    assert wait_for(lambda: want_nodes <= set(d.run('node', 'list').stdout.split()), 60.0)
    times = {'topic': [], 'node': [], 'param': []}
    for _ in range(5):
        for verb in times:
            took, out = d.timed(verb, 'list')
            times[verb].append(took)
            assert out.returncode == 0, out.stderr
            if verb == 'topic':
                assert {'/warm/odom', '/tf_static', '/warm/cmd_vel'} <= set(out.stdout.split())
            elif verb == 'node':
                assert want_nodes <= set(out.stdout.split()), out.stdout
            else:
                assert '/warm/sim:' in out.stdout and '  cmd_vel_timeout' in out.stdout, \
                    out.stdout
    medians = {verb: statistics.median(t) for verb, t in times.items()}
    assert all(m < WARM_MEDIAN_S for m in medians.values()), times


def run_here(*args: str) -> subprocess.CompletedProcess:
    """Run ``kin_ros`` in this session's domain (its daemon serves the whole session)."""
    return subprocess.run([executable('kin_ros'), *args], capture_output=True, text=True,
                          timeout=60)


def test_lists_right_after_nodes_appear_are_complete(spawn, probe):
    """Lists asked as soon as a new simulator's and static publisher's messages arrive are whole.

    Issue 27's benchmark in a few rounds: the moment this test's node has the simulator's
    odometry and the static transform, the daemon's topic, node and param lists hold both.
    """
    from nav_msgs.msg import Odometry
    assert run_here('daemon', 'start').returncode == 0
    assert wait_for(lambda: run_here('node', 'list', '-a').returncode == 0, 30.0)
    statics = probe.collect_transforms('/tf_static', latched=True)
    for r in range(3):
        ns = f'appear_{r}'
        odoms = probe.collect(Odometry, f'/{ns}/odom', depth=10)
        procs = [spawn([executable('diff_drive_sim'), '--ros-args', '-r', f'__ns:=/{ns}',
                        '-r', '__node:=sim'], name=f'sim_{r}'),
                 spawn([executable('static_transform_publisher'), '--frame-id', f'{ns}/map',
                        '--child-frame-id', f'{ns}/odom', '--ros-args', '-r',
                        f'__node:=static_{ns}'], name=f'static_{r}')]
        child = f'{ns}/odom'
        assert wait_for(lambda o=odoms, c=child: bool(o) and any(t.child_frame_id == c
                                                                 for t in statics), 60.0)
        outs = {verb: run_here(verb, 'list') for verb in ('topic', 'node', 'param')}
        for out in outs.values():
            assert out.returncode == 0 and out.stderr == '', out.stderr
        topics, nodes, params = (set(outs[v].stdout.split()) for v in ('topic', 'node', 'param'))
        assert {f'/{ns}/odom', f'/{ns}/cmd_vel', '/tf', '/tf_static'} <= topics, \
            f'round {r}: {sorted(topics)}'
        assert {f'/{ns}/sim', f'/static_{ns}'} <= nodes, f'round {r}: {sorted(nodes)}'
        assert {f'/{ns}/sim:', f'/static_{ns}:', 'cmd_vel_timeout'} <= params, \
            f'round {r}: {outs["param"].stdout}'
        for proc in procs:
            spawn.stop(proc)


def test_two_domains_have_a_daemon_each(domains):
    a, b = domains(), domains()
    for d in (a, b):
        assert d.run('daemon', 'start').returncode == 0
    start_graph(a, 'dom_a')
    start_graph(b, 'dom_b')
    assert wait_for(lambda: '/dom_a/sim' in a.run('node', 'list').stdout, 60.0)
    assert wait_for(lambda: '/dom_b/sim' in b.run('node', 'list').stdout, 60.0)
    assert '/dom_b/sim' not in a.run('node', 'list').stdout
    assert '/dom_a/sim' not in b.run('node', 'list').stdout
    assert a.daemon_pid() != b.daemon_pid()
    # Stopping one leaves the other.
    a.run('daemon', 'stop')
    assert a.daemon_pid() is None and b.daemon_pid() is not None


def test_a_daemon_ends_with_the_run_that_claimed_its_domain(tmp_path):
    """A daemon started in a claimed domain exits once the claiming process has ended."""
    script = ('import subprocess, sys, time\n'
              'from kin_ros.dds_env import claim_domain_id, TEST_DOMAIN_IDS\n'
              'import os\n'
              'os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id(*TEST_DOMAIN_IDS))\n'
              f'out = subprocess.run([{executable("kin_ros")!r}, "daemon", "start"])\n'
              f'st = subprocess.run([{executable("kin_ros")!r}, "daemon", "status", "-v"],\n'
              '                    capture_output=True, text=True).stdout\n'
              'print(st.split("pid ")[1].split(",")[0])\n')
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=60)
    pid = int(out.stdout.strip().splitlines()[-1])
    try:
        assert wait_for(lambda: not alive(pid), 20.0), 'the daemon outlived its claim'
    finally:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
