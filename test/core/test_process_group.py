"""Children in sessions of their own: lowering one's CPU share, ending one with its group."""

import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

from kin_ros.process_group import process_alive, stop_process_group, stop_process_groups

REPORT_PRIORITY = """
import os
from kin_ros.process_group import lower_session_priority
lower_session_priority(7)
print(os.nice(0))
print(open('/proc/self/autogroup').read().split()[-1])
"""

AUTOGROUP = Path('/proc/self/autogroup')


@pytest.mark.skipif(not AUTOGROUP.exists(), reason='no autogroup scheduling on this kernel')
def test_lower_session_priority_lowers_the_process_and_its_session():
    before = AUTOGROUP.read_text()
    out = subprocess.run([sys.executable, '-c', REPORT_PRIORITY], capture_output=True,
                         text=True, timeout=60, start_new_session=True, check=True).stdout
    assert out.split() == [str(max(7, os.nice(0))), str(max(7, os.nice(0)))]
    assert AUTOGROUP.read_text() == before   # this session is not the child's


def ended(pid: int) -> bool:
    """Return True when ``pid`` has exited (gone, or a zombie nobody has reaped yet)."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0] == 'Z'
    except FileNotFoundError:
        return True


def test_stop_process_group_ends_the_child_and_what_it_started():
    child = subprocess.Popen(
        [sys.executable, '-c', 'import subprocess, time\n'
         "p = subprocess.Popen(['sleep', '60'])\nprint(p.pid, flush=True)\ntime.sleep(60)"],
        stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        grandchild = int(child.stdout.readline())
        assert stop_process_group(child, timeout=5.0) != 0
        deadline = time.monotonic() + 5.0
        while not ended(grandchild) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert ended(grandchild)
    finally:
        if child.poll() is None:
            os.killpg(child.pid, 9)
            child.wait()


def test_stop_process_groups_signals_all_first_and_process_alive_sees_them_end():
    # Child k notes when its first SIGINT came (CLOCK_MONOTONIC, shared by all processes) and
    # exits 0.6 (k + 1) s later with 2 + the SIGINTs it got. Signalled together and once each,
    # all three note about the same time and exit 3; a second signal while the later ones are
    # still waiting would read 4, or kill one that is already finalizing (-2).
    code = ('import signal, sys, time\n'
            'got = []\n'
            'signal.signal(signal.SIGINT, lambda *a: got.append(time.monotonic()))\n'
            'print("ready", flush=True)\n'
            'while not got:\n    time.sleep(0.01)\n'
            'print(got[0], flush=True)\n'
            'time.sleep(0.6 * (int(sys.argv[1]) + 1))\nsys.exit(2 + len(got))')
    children = [subprocess.Popen([sys.executable, '-c', code, str(k)], stdout=subprocess.PIPE,
                                 text=True, start_new_session=True) for k in range(3)]
    try:
        assert [c.stdout.readline().strip() for c in children] == ['ready'] * 3
        assert all(process_alive(c.pid) for c in children)
        assert stop_process_groups(children, timeout=10.0) == [3, 3, 3]
        noted = [float(c.stdout.readline()) for c in children]
        assert max(noted) - min(noted) < 0.5, noted   # one round of signals, not one by one
        assert not any(process_alive(c.pid) for c in children)
        assert process_alive(os.getpid())
    finally:
        for c in children:
            if c.poll() is None:
                os.killpg(c.pid, 9)
                c.wait()
