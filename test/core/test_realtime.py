"""kin_ros.realtime: SCHED_FIFO for the calling thread only, read back from /proc."""

import os
import subprocess
import sys
import threading

import pytest

from kin_ros.realtime import RealtimeStepper, thread_scheduling, use_fifo_scheduling

from procs import fifo_allowed, without_fifo

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def in_thread(work):
    """Run ``work()`` in a new thread (it ends, and its scheduling with it); return its result."""
    out = {}

    def target():
        try:
            out['value'] = work()
        except BaseException as err:  # noqa: BLE001 - handed to the test
            out['error'] = err

    t = threading.Thread(target=target)
    t.start()
    t.join(10)
    if 'error' in out:
        raise out['error']
    return out['value']


def test_normal_thread_reads_other_priority_zero():
    assert thread_scheduling() == (os.SCHED_OTHER, 0)
    assert thread_scheduling(os.getpid()) == (os.SCHED_OTHER, 0)


def test_fifo_applies_to_the_calling_thread_only():
    def work():
        try:
            use_fifo_scheduling(7)
        except PermissionError:
            return 'refused', thread_scheduling()
        return 'fifo', thread_scheduling(), thread_scheduling(os.getpid())

    result = in_thread(work)
    if fifo_allowed(7):
        # This thread FIFO at 7; the main thread (read by pid) still normal.
        assert result == ('fifo', (os.SCHED_FIFO, 7), (os.SCHED_OTHER, 0))
    else:
        assert result == ('refused', (os.SCHED_OTHER, 0))
    assert thread_scheduling() == (os.SCHED_OTHER, 0)


@pytest.mark.parametrize('priority', [0, 100, -1])
def test_priority_out_of_range_is_refused_before_the_kernel(priority):
    with pytest.raises(ValueError, match=r'\[1, 99\]'):
        use_fifo_scheduling(priority)
    if priority:
        with pytest.raises(ValueError, match=r'0 or in \[1, 99\]'):
            RealtimeStepper(priority)


def test_without_the_right_the_kernel_refuses_and_nothing_changes():
    code = ('import os, sys\n'
            'sys.path.insert(0, sys.argv[1])\n'
            'from kin_ros.realtime import thread_scheduling, use_fifo_scheduling\n'
            'try:\n'
            '    use_fifo_scheduling(5)\n'
            'except PermissionError:\n'
            '    print("refused", *thread_scheduling())\n')
    out = subprocess.run(without_fifo([sys.executable, '-c', code, REPO]),
                         capture_output=True, text=True, timeout=30)
    assert out.stdout.split() == ['refused', str(os.SCHED_OTHER), '0'], out.stderr


def test_stepper_enters_once_per_thread():
    stepper = RealtimeStepper(3)
    if not fifo_allowed(3):
        pytest.skip('this process may not use SCHED_FIFO (see the refusal test below)')

    def work():
        first = stepper.enter()
        return first, stepper.enter(), thread_scheduling()

    first, second, sched = in_thread(work)
    assert first is not None and first[0] and 'priority 3' in first[1]
    assert second is None
    assert sched == (os.SCHED_FIFO, 3)
    # Another thread is entered too (a multi-threaded executor may run the step anywhere).
    again = in_thread(lambda: (stepper.enter(), thread_scheduling()))
    assert again[0][0] and again[1] == (os.SCHED_FIFO, 3)


def test_stepper_reports_a_refusal_once(monkeypatch):
    calls = []

    def refuse(pid, policy, param):
        calls.append((pid, policy, param.sched_priority))
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    stepper = RealtimeStepper(40)
    ok, text = in_thread(stepper.enter)
    assert not ok
    assert 'Operation not permitted' in text and 'ulimit -r' in text and '>= 40' in text
    assert in_thread(stepper.enter) is None          # another thread: tried, not reported
    assert calls == [(0, os.SCHED_FIFO, 40)] * 2


def test_priority_zero_does_nothing(monkeypatch):
    monkeypatch.setattr(os, 'sched_setscheduler', lambda *a: pytest.fail('called'))
    assert RealtimeStepper(0).enter() is None
