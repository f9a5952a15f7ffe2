"""Real-time scheduling of the calling thread (Linux ``SCHED_FIFO``), as ros2_control does it.

A thread that sleeps between periodic steps is woken by the kernel when its timer expires;
on a busy machine a normal (``SCHED_OTHER``) thread then waits behind whatever runs, and the
step comes late. Under ``SCHED_FIFO`` the woken thread preempts every normal one. Linux
allows it with ``CAP_SYS_NICE`` or an rtprio limit (``ulimit -r``, ``rtprio`` in
``/etc/security/limits.conf``) at least the priority asked for; the kernel's real-time
throttling (``/proc/sys/kernel/sched_rt_runtime_us``) keeps such threads from taking all CPU.
"""

from __future__ import annotations

import os
import threading

__all__ = ['FIFO_PRIORITY_RANGE', 'use_fifo_scheduling', 'thread_scheduling',
           'RealtimeStepper']

#: The priorities ``SCHED_FIFO`` takes on Linux.
FIFO_PRIORITY_RANGE = (1, 99)


def _check_priority(priority: int, what: str, off: str = '') -> None:
    """Raise ValueError unless ``priority`` is in ``FIFO_PRIORITY_RANGE``."""
    low, high = FIFO_PRIORITY_RANGE
    if not low <= priority <= high:
        raise ValueError(f'{what} must be {off}in [{low}, {high}], not {priority}')


def use_fifo_scheduling(priority: int) -> None:
    """Run the calling thread under ``SCHED_FIFO`` at ``priority`` (1..99).

    Raises ValueError for a priority out of range and OSError (``PermissionError`` without
    ``CAP_SYS_NICE`` or a high enough rtprio limit) when the kernel refuses; the thread's
    scheduling is then unchanged.
    """
    _check_priority(priority, 'SCHED_FIFO priority')
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))


def thread_scheduling(pid: int | str = 'self', tid: int | None = None) -> tuple[int, int]:
    """Return (policy, real-time priority) of thread ``tid`` of process ``pid`` from /proc.

    ``policy`` is ``os.SCHED_OTHER``, ``os.SCHED_FIFO``...; ``tid`` None is the calling thread
    (with ``pid`` 'self') or the process's main thread.
    """
    if tid is None:
        tid = threading.get_native_id() if pid == 'self' else int(pid)
    with open(f'/proc/{pid}/task/{tid}/stat', encoding='ascii') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    # After the command name: field 3 (state) is fields[0]; rt_priority is 40, policy 41.
    return int(fields[38]), int(fields[37])


class RealtimeStepper:
    """Puts each thread that runs a periodic step under ``SCHED_FIFO``, once per thread.

    ``enter()`` at the start of every step costs one thread-local lookup after the first
    call in a thread. Returns None when nothing was to be done, else the outcome to log: ``(True,
    text)`` when the thread now runs real-time, ``(False, text)`` when the kernel refused
    (the thread keeps normal scheduling; the refusal is reported once per stepper).
    """

    def __init__(self, priority: int) -> None:
        """``priority``: 0 for normal scheduling (``enter`` does nothing), else 1..99."""
        if priority:
            _check_priority(priority, 'realtime priority', off='0 or ')
        self.priority = priority
        self._thread = threading.local()   # .entered: this thread was handled
        self._refused = False

    def enter(self) -> tuple[bool, str] | None:
        """Put the calling thread under ``SCHED_FIFO`` if not done yet; see the class text."""
        if not self.priority:
            return None
        if getattr(self._thread, 'entered', False):
            return None
        self._thread.entered = True
        try:
            use_fifo_scheduling(self.priority)
        except OSError as err:
            if self._refused:
                return None
            self._refused = True
            return False, (f'cannot step under SCHED_FIFO priority {self.priority} '
                           f'({err.strerror or err}): it needs CAP_SYS_NICE or an rtprio '
                           f'limit >= {self.priority} (ulimit -r); stepping at normal priority')
        return True, (f'stepping thread {threading.get_native_id()} runs SCHED_FIFO at '
                      f'priority {self.priority}')
