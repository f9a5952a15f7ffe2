"""Children in sessions of their own: lowering one's CPU share, ending one with its group."""

import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

from kin_ros.process_group import stop_process_group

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
