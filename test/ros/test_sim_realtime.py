"""realtime_priority: the simulator's stepping thread under SCHED_FIFO, or a warning and not.

The kernel is asked from /proc which policy and priority each thread of the simulator has.
"""

import os

from nav_msgs.msg import Odometry

from kin_ros.realtime import thread_scheduling

from conftest import wait_for
from procs import executable, fifo_allowed, without_fifo

REFUSED = 'cannot step under SCHED_FIFO priority 10'


def threads_of(pid: int) -> dict[int, tuple[int, int]]:
    """Return {tid: (policy, rt priority)} of every thread of process ``pid``."""
    return {int(t): thread_scheduling(pid, int(t)) for t in os.listdir(f'/proc/{pid}/task')}


def test_realtime_priority_puts_the_step_under_fifo_or_warns(spawn, probe):
    fifo_odoms = probe.collect(Odometry, '/rt_fifo/odom')
    plain_odoms = probe.collect(Odometry, '/rt_plain/odom')
    refused_odoms = probe.collect(Odometry, '/rt_refused/odom')
    args = [executable('ackermann_sim'), '--ros-args', '-p', 'publish_rate:=100.0']
    fifo = spawn(args + ['-r', '__ns:=/rt_fifo', '-p', 'realtime_priority:=10'])
    plain = spawn(args + ['-r', '__ns:=/rt_plain'])
    refused = spawn(without_fifo(args + ['-r', '__ns:=/rt_refused',
                                         '-p', 'realtime_priority:=10']))
    assert wait_for(lambda: len(fifo_odoms) > 50 and len(plain_odoms) > 50
                    and len(refused_odoms) > 50, timeout=30), \
        spawn.output(fifo) + spawn.output(refused)

    # The step runs in the main thread (a SingleThreadedExecutor): only it is real-time,
    # the DDS threads stay normal.
    threads = threads_of(fifo.pid)
    if fifo_allowed(10):
        assert threads.pop(fifo.pid) == (os.SCHED_FIFO, 10)
        assert f'stepping thread {fifo.pid} runs SCHED_FIFO at priority 10' \
            in spawn.output(fifo)
    else:
        assert threads.pop(fifo.pid) == (os.SCHED_OTHER, 0)
        assert REFUSED in spawn.output(fifo)
    assert len(threads) > 2 and set(threads.values()) == {(os.SCHED_OTHER, 0)}
    assert set(threads_of(plain.pid).values()) == {(os.SCHED_OTHER, 0)}
    assert 'SCHED_FIFO' not in spawn.output(plain)

    # Refused: one warning, and the simulator steps on at normal priority.
    assert set(threads_of(refused.pid).values()) == {(os.SCHED_OTHER, 0)}
    log = spawn.output(refused)
    assert log.count(REFUSED) == 1 and '[WARN]' in log and 'ulimit -r' in log, log
    count = len(refused_odoms)
    assert wait_for(lambda: len(refused_odoms) > count + 50, timeout=30)
    for proc in (fifo, plain, refused):
        assert spawn.stop(proc) == 0, spawn.output(proc)
