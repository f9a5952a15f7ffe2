"""Waiters of a :class:`~kin_ros.tree.TransformBuffer`: checks woken by inserts, with deadlines.

A :class:`Waiter` holds a ``check`` the buffer calls after every accepted insert (and clear),
in the inserting thread, until it returns True; if a deadline passes first, ``on_timeout`` is
called once instead, by the one deadline thread of the process (started on first use, sleeping
until the earliest deadline). Exactly one of the two ends a waiter, whatever the threads.
"""

from collections.abc import Callable
import heapq
import itertools
import logging
import threading
import time

_log = logging.getLogger('kin_ros.tree')


class Waiter:
    """One pending wait: ``check()`` until it says True, or ``on_timeout()`` at ``deadline``.

    ``deadline`` is on the monotonic clock (seconds), None for no deadline.
    """

    __slots__ = ('check', 'on_timeout', 'deadline', 'done', '_lock', '_owner')

    def __init__(self, check: Callable[[], bool], deadline: float | None,
                 on_timeout: Callable[[], None] | None, owner: object) -> None:
        """Create a waiter of ``owner`` (a buffer with ``_discard(waiter)``); not yet armed."""
        self.check = check
        self.on_timeout = on_timeout
        self.deadline = deadline
        self.done = False
        # Re-entrant: ``check``/``on_timeout`` may end their own waiter (a future's done
        # callback cancelling it) while it runs.
        self._lock = threading.RLock()
        self._owner = owner

    def poll(self) -> bool:
        """Run ``check`` unless already ended; return True once the waiter is over."""
        with self._lock:
            if self.done:
                return True
            try:
                finished = bool(self.check())
            except Exception:  # noqa: BLE001 - a waiter must not break inserts
                _log.exception('kin_ros.tree waiter %r raised', self.check)
                finished = True
            if finished:
                self.done = True
            return finished

    def expire(self) -> None:
        """End the waiter with ``on_timeout`` unless ``check`` ended it first."""
        with self._lock:
            if self.done:
                return
            self.done = True
            if self.on_timeout is not None:
                try:
                    self.on_timeout()
                except Exception:  # noqa: BLE001 - the deadline thread must survive
                    _log.exception('kin_ros.tree waiter timeout %r raised', self.on_timeout)
        self._owner._discard(self)

    def cancel(self) -> None:
        """End the waiter without calling anything more."""
        with self._lock:
            self.done = True
        self._owner._discard(self)


class _Deadlines:
    """The process's one thread that expires waiters at their deadlines."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, Waiter]] = []
        self._count = itertools.count()
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None

    def add(self, waiter: Waiter) -> None:
        with self._cond:
            heapq.heappush(self._heap, (waiter.deadline, next(self._count), waiter))
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name='kin_ros_tf_deadlines',
                                                daemon=True)
                self._thread.start()
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while True:
                    while self._heap and self._heap[0][2].done:
                        heapq.heappop(self._heap)  # ended by its check: forget it
                    if not self._heap:
                        self._cond.wait()
                        continue
                    delay = self._heap[0][0] - time.monotonic()
                    if delay <= 0.0:
                        waiter = heapq.heappop(self._heap)[2]
                        break
                    self._cond.wait(delay)
            waiter.expire()


DEADLINES = _Deadlines()
