"""Ctrl-C and SIGTERM noted or raised (kin_ros.nodes.interrupts), with a real signal.

SIGUSR1 stands in for SIGINT so that pytest's own handler is untouched; the handler is the
one ``kin_ros.nodes.runtime.init_ros`` installs for SIGINT and SIGTERM.
"""

from contextlib import nullcontext
import os
import signal
import threading
import time

import pytest

from kin_ros.nodes import interrupts
from kin_ros.nodes.interrupts import InterruptibleStop


@pytest.fixture
def handler():
    old = signal.signal(signal.SIGUSR1, interrupts.handle_signal)
    interrupts.take_interrupt()
    interrupts.reset()
    try:
        yield lambda: os.kill(os.getpid(), signal.SIGUSR1)
    finally:
        signal.signal(signal.SIGUSR1, old)
        interrupts.take_interrupt()
        interrupts.reset()


def settle():
    """Give Python the bytecodes at which it runs the handler."""
    for _ in range(100):
        time.sleep(0.001)


def test_the_first_interrupt_raises_and_later_ones_are_only_noted(handler):
    with pytest.raises(KeyboardInterrupt):
        handler()
        settle()
    assert not interrupts.interrupt_pending()
    handler()   # the program is stopping now
    settle()
    assert interrupts.interrupt_pending()
    assert interrupts.take_interrupt() is True and interrupts.take_interrupt() is False
    interrupts.reset()
    with pytest.raises(KeyboardInterrupt):
        handler()
        settle()


def test_a_deferred_interrupt_is_noted_and_sets_every_interruptible_stop(handler):
    stop = InterruptibleStop()
    assert not stop.is_set()
    with interrupts.interrupts_deferred():
        with interrupts.interrupts_deferred():   # nested
            handler()
            settle()
        assert interrupts.interrupt_pending() and stop.is_set()
        began = time.monotonic()
        assert stop.wait(30.0) is True and time.monotonic() - began < 1.0
    assert interrupts.take_interrupt() is True
    assert not stop.is_set()   # taken: only the event itself remains, and it was never set


def test_an_interruptible_stop_waits_its_timeout_and_wakes_when_set(handler):
    stop = InterruptibleStop()
    began = time.monotonic()
    assert stop.wait(0.3) is False
    assert time.monotonic() - began >= 0.3
    threading.Timer(0.1, stop.set).start()
    assert stop.wait(30.0) is True and stop.is_set()


def test_an_interrupt_during_a_wait_for_ever_ends_it(handler):
    stop = InterruptibleStop()
    threading.Timer(0.1, handler).start()   # the signal still runs in the main thread
    with interrupts.interrupts_deferred():
        assert stop.wait() is True
    assert interrupts.take_interrupt() is True


def test_only_the_main_thread_defers():
    got = []
    thread = threading.Thread(target=lambda: got.append(interrupts.deferred_here()))
    thread.start()
    thread.join()
    assert isinstance(got[0], nullcontext)
    assert not isinstance(interrupts.deferred_here(), nullcontext)
