"""Ctrl-C and SIGTERM end the executables cleanly: exit 0 and no traceback."""

from pathlib import Path
import signal

from nav_msgs.msg import Odometry
import pytest

from conftest import wait_for
from procs import executable

GOLDEN = Path(__file__).resolve().parents[1] / 'data' / 'golden_drive'


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_replay_interrupted_while_publishing(spawn, probe, sig):
    odoms = probe.collect(Odometry, '/odom')
    proc = spawn([executable('mcap_replay'), GOLDEN, '--loop', '--rate', '2', '--no-progress'])
    assert wait_for(lambda: len(odoms) > 5, timeout=30), spawn.output(proc)
    assert spawn.stop(proc, sig) == 0, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc), spawn.output(proc)


def test_static_transform_publisher_interrupted(spawn, probe):
    got = probe.collect_transforms('/tf_static', latched=True)
    proc = spawn([executable('static_transform_publisher'), '--x', '1', '--frame-id', 'a',
                  '--child-frame-id', 'b'])
    assert wait_for(lambda: got, timeout=20), spawn.output(proc)
    assert spawn.stop(proc, signal.SIGINT) == 0, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc), spawn.output(proc)
