"""The playback clock of a replay: recording time against wall time (pure Python, no rclpy).

Recording time ``t_rec`` (integer ns: the messages' ``log_time``) maps to wall time ``t_wall``
(float s of ``time.monotonic``) through an anchor ``(t_wall0, t_rec0)``::

    t_wall = t_wall0 + (t_rec - t_rec0) / rate / 1e9
    t_rec(now) = t_rec0 + (now - t_wall0) * rate * 1e9

so a rate of 2 halves every gap between messages. Pausing freezes the recording time;
resuming or changing the rate re-anchors at the recording time reached, so the clock never
jumps. Rate 0 plays as fast as possible: the recording time is then that of the last message
played. A start offset moves the start point ``start_ns`` into the recording (earlier messages
are skipped); a loop restarts the clock there. After a (re)start the anchor's wall time is
taken when the first message asks (``due_in``), so reading the file does not count as
playing time. ``now_ns`` is the recording time now, what ``/clock`` publishes.

The wall clock (``now``), short sleeps (``sleep``) and the waits on the clock's condition
(``wait``) are injectable: a virtual wall clock plays a recording in no time, with the exact
schedule a real one would follow.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable

__all__ = ['PlaybackClock']

#: Waits longer than this (s) sleep on the condition (woken early by pause, rate, restart);
#: shorter ones sleep exactly, for timing precision.
_COARSE_S = 0.05
#: How often (s) a paused wait calls its idle hook (the progress bar).
_IDLE_S = 0.1
#: The longest sleep (s) of a wait between two looks at its ``stop`` (set from another thread,
#: or read from a pending Ctrl-C, it wakes no condition): a gap of a minute in a recording
#: still ends this soon after a stop.
_STOP_POLL_S = 0.1


def _check_rate(rate: float) -> float:
    rate = float(rate)
    if not (math.isfinite(rate) and rate >= 0.0):
        raise ValueError(f'rate must be a finite number >= 0, not {rate}')
    return rate


class PlaybackClock:
    """Recording time against wall time under rate, pause, start offset and loop (thread-safe).

    ``recording_start_ns`` is the recording's first log time; ``start_offset_s`` (>= 0 s) moves
    the start point into the recording. ``now`` (s, monotonic), ``sleep(s)`` and
    ``wait(condition, s)`` (default ``Condition.wait``) are injectable.
    """

    def __init__(self, recording_start_ns: int, *, start_offset_s: float = 0.0,
                 rate: float = 1.0, paused: bool = False,
                 now: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 wait: Callable[[threading.Condition, float], object] = threading.Condition.wait):
        """Create the clock stopped at the start point (anchored by the first ``due_in``)."""
        if not (math.isfinite(start_offset_s) and start_offset_s >= 0.0):
            raise ValueError(f'start offset must be >= 0 s, not {start_offset_s}')
        self.recording_start_ns = int(recording_start_ns)
        self.start_ns = self.recording_start_ns + round(start_offset_s * 1e9)
        self._rate = _check_rate(rate)
        self._paused = bool(paused)
        self._now = now
        self._sleep = sleep
        self._wait = wait
        self._cond = threading.Condition()  # an RLock: methods call each other
        self._rec0 = self.start_ns
        self._wall0: float | None = None    # None: not anchored (restarted, paused, rate 0)
        self._started = False               # a message has asked since the (re)start
        self._played_ns = self.start_ns

    # -- state ------------------------------------------------------------------------------
    @property
    def rate(self) -> float:
        """Speed factor (0: as fast as possible)."""
        return self._rate

    @property
    def paused(self) -> bool:
        """Whether playback is paused."""
        return self._paused

    @property
    def unthrottled(self) -> bool:
        """Whether messages go out as fast as possible now (rate 0 and not paused)."""
        return self._rate == 0 and not self._paused

    @property
    def played_ns(self) -> int:
        """Log time of the last message played (the start point before any)."""
        return self._played_ns

    def is_before_start(self, log_ns: int) -> bool:
        """Whether a message at ``log_ns`` lies before the start point (skipped by timing)."""
        return log_ns < self.start_ns

    def now_ns(self) -> int:
        """Return the recording time now (ns): advancing at ``rate``, frozen while paused."""
        with self._cond:
            return self._now_ns(self._now())

    def _now_ns(self, wall: float) -> int:
        if self._wall0 is None:
            return max(self._rec0, self._played_ns)
        return max(self._played_ns,
                   self._rec0 + int((wall - self._wall0) * 1e9 * self._rate))

    def wall_time(self, log_ns: int) -> float | None:
        """Return the wall time (s) ``log_ns`` is due at; None if paused, at rate 0, unanchored."""
        with self._cond:
            if self._wall0 is None or self._paused or self._rate == 0:
                return None
            return self._wall0 + (log_ns - self._rec0) / 1e9 / self._rate

    # -- controls -----------------------------------------------------------------------------
    def _reanchor(self, rec_ns: int, wall: float) -> None:
        """Anchor at ``(wall, rec_ns)``, the recording time reached (after a change)."""
        self._rec0 = rec_ns
        running = self._started and not self._paused and self._rate > 0
        self._wall0 = wall if running else None

    def set_rate(self, rate: float) -> None:
        """Change the speed factor from the recording time reached on (ValueError if < 0)."""
        rate = _check_rate(rate)
        with self._cond:
            wall = self._now()
            reached = self._now_ns(wall)
            self._rate = rate
            self._reanchor(reached, wall)
            self._cond.notify_all()

    def set_paused(self, paused: bool) -> None:
        """Pause (freeze the recording time) or resume from where it stopped."""
        with self._cond:
            wall = self._now()
            reached = self._now_ns(wall)
            self._paused = bool(paused)
            self._reanchor(reached, wall)
            self._cond.notify_all()

    def toggle_pause(self) -> None:
        """Flip between paused and playing."""
        with self._cond:
            self.set_paused(not self._paused)

    def restart(self) -> None:
        """Start over at the start point (a loop); anchored again by the next ``due_in``."""
        with self._cond:
            self._rec0 = self._played_ns = self.start_ns
            self._wall0 = None
            self._started = False
            self._cond.notify_all()

    # -- timing -------------------------------------------------------------------------------
    def due_in(self, log_ns: int) -> float | None:
        """Return the wall seconds until ``log_ns`` is due (<= 0: due now); None while paused.

        The first call after a (re)start anchors the clock: that message's wait starts now.
        """
        with self._cond:
            if self._paused:
                return None
            self._started = True
            if self._rate == 0:
                return 0.0
            wall = self._now()
            if self._wall0 is None:
                self._rec0 = max(self._rec0, self._played_ns)
                self._wall0 = wall
            return (log_ns - self._rec0) / 1e9 / self._rate - (wall - self._wall0)

    def played(self, log_ns: int) -> None:
        """Record that the message at ``log_ns`` went out (the clock follows it at rate 0)."""
        with self._cond:
            if log_ns > self._played_ns:
                self._played_ns = log_ns

    def wait_until(self, log_ns: int, stop: threading.Event,
                   idle: Callable[[], object] | None = None) -> bool:
        """Block until ``log_ns`` is due, then mark it played; False when ``stop`` is set first.

        Pausing, resuming and rate changes take effect during the wait. While paused,
        ``idle()`` runs about every 0.1 s (outside the lock).
        """
        while not stop.is_set():
            with self._cond:
                left = self.due_in(log_ns)
                if left is None:
                    self._wait(self._cond, _IDLE_S)
                elif left <= 0:
                    self.played(log_ns)
                    return True
                elif left > _COARSE_S:
                    self._wait(self._cond, min(left - _COARSE_S / 2, _STOP_POLL_S))
                    continue
            if left is None:
                if idle is not None:
                    idle()
            else:
                self._sleep(left)
        return False
