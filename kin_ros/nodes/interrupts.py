"""Ctrl-C and SIGTERM for the executables: raised at once, or only noted (no rclpy).

``kin_ros.nodes.runtime`` installs ``handle_signal`` for SIGINT and SIGTERM. Outside
``interrupts_deferred()`` the first interrupt raises ``KeyboardInterrupt``; inside it, and once
the program is stopping, an interrupt is only noted (``interrupt_pending()``), and the code that
can stop safely takes it (``take_interrupt()``) at a point of its choosing: between two executor
steps, after a foreground's step. ``InterruptibleStop`` is a stop event that reads as set as
soon as an interrupt is noted.
"""

from __future__ import annotations

from contextlib import AbstractContextManager, contextmanager, nullcontext
import threading
import time
from typing import Any, Iterator

__all__ = ['InterruptibleStop', 'deferred_here', 'handle_signal', 'interrupt_pending',
           'interrupts_deferred', 'mark_stopping', 'reset', 'take_interrupt']


class _State:
    deferred = 0
    pending = False
    #: The program is stopping: every later interrupt is only noted (until ``reset``).
    stopping = False


def handle_signal(signum: int, frame: Any) -> None:
    """Handle SIGINT or SIGTERM: note the interrupt, or raise ``KeyboardInterrupt``."""
    if _State.deferred or _State.stopping:
        _State.pending = True
        return
    _State.stopping = True
    raise KeyboardInterrupt


def reset() -> None:
    """Make the next interrupt outside a deferral raise again (a new ``init_ros``)."""
    _State.stopping = False


def mark_stopping() -> None:
    """From now on every interrupt is only noted: the program is stopping."""
    _State.stopping = True


@contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Note Ctrl-C and SIGTERM inside instead of raising them (``interrupt_pending()``).

    Leaving does not raise: the caller checks ``interrupt_pending()`` at a point where
    stopping is safe. Nested uses are fine.
    """
    _State.deferred += 1
    try:
        yield
    finally:
        _State.deferred -= 1


def deferred_here() -> AbstractContextManager[None]:
    """``interrupts_deferred()`` in the main thread (where Python raises them), else nothing.

    (Deferring from another thread would hold back the main thread's KeyboardInterrupt.)
    """
    main = threading.current_thread() is threading.main_thread()
    return interrupts_deferred() if main else nullcontext()


def interrupt_pending() -> bool:
    """Return True once Ctrl-C or SIGTERM was noted and not yet taken."""
    return _State.pending


def take_interrupt() -> bool:
    """Return ``interrupt_pending()`` and forget the interrupt: it is being acted on.

    From then on interrupts are only noted (the program is stopping).
    """
    pending, _State.pending = _State.pending, False
    if pending:
        _State.stopping = True
    return pending


class InterruptibleStop(threading.Event):
    """A stop event that also reads as set once Ctrl-C or SIGTERM is pending.

    The signal handler cannot set an event itself (it runs in the main thread, which may hold
    the event's lock), so ``is_set`` asks ``interrupt_pending()`` and ``wait`` looks again every
    ``POLL_S`` (s): an interrupt is seen within that, while a wait without one still lasts its
    whole timeout.
    """

    POLL_S = 0.05

    def is_set(self) -> bool:
        return super().is_set() or interrupt_pending()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait up to ``timeout`` s (None: for ever) for the stop; whether it came."""
        end = None if timeout is None else time.monotonic() + timeout
        while not self.is_set():
            left = self.POLL_S if end is None else end - time.monotonic()
            if left <= 0.0:
                return False
            super().wait(min(left, self.POLL_S))
        return True
