"""The pacing loop of a replay: each message handed to its publish callable when it is due.

``Player.run`` reads ahead (``ReadAhead``), waits on a ``PlaybackClock`` (rate, pause, start
offset) and calls ``publish[topic](cdr_bytes)`` per message in log-time order; latched topics'
messages before the start point go out at once, before timing starts. With ``loop`` it starts
over at the start point after the last message. It knows nothing of ROS: the caller's
callables publish.
"""

from __future__ import annotations

import queue
import threading
from typing import Callable, Collection, Iterable, Mapping

from kin_ros.bag.info import TopicSummary
from kin_ros.bag.mcapfile import ReadLimits
from kin_ros.bag.progress import StatusLine, replay_line
from kin_ros.bag.replay.clock import PlaybackClock
from kin_ros.bag.replay.readahead import END, LOOP, ReadAhead

__all__ = ['Player', 'ReplayProgress', 'topics_that_publish']


class ReplayProgress:
    """The player's ``StatusLine``: ``replay_line`` of the clock, drawn at once on pause/resume.

    ``start_ns`` and ``duration_ns`` are the recording's (the bar spans all of it).
    """

    def __init__(self, clock: PlaybackClock, start_ns: int, duration_ns: int,
                 line: StatusLine | None = None):
        """Draw on ``line`` (default: a ``StatusLine`` on stderr)."""
        self.clock = clock
        self.start_ns, self.duration_ns = start_ns, duration_ns
        self.line = line if line is not None else StatusLine()
        self._paused = False

    def update(self, count: int, force: bool = False) -> None:
        """Draw the line (at most every ``line.period_s``, or when paused/resumed, or forced)."""
        clock = self.clock
        paused = clock.paused
        changed = paused != self._paused
        self._paused = paused
        self.line.show(replay_line(clock.played_ns - self.start_ns, self.duration_ns,
                                   clock.rate, count, paused), force=force or changed)

    def end(self) -> None:
        """End the line (a newline on a terminal)."""
        self.line.end()


def topics_that_publish(topics: Mapping[str, TopicSummary], names: Iterable[str],
                        latched: Collection[str], start_ns: int) -> list[str]:
    """Return those of ``names`` that publish at least one message from ``start_ns`` on.

    A latched topic publishes its messages before the start point too.
    """
    out = []
    for name in names:
        topic = topics[name]
        if topic.count == 0 or topic.last_ns is None:
            continue
        if topic.last_ns >= start_ns or name in latched:
            out.append(name)
    return out


class Player:
    """Publish the recording at ``path`` through ``publish`` (topic -> callable of CDR bytes).

    ``clock`` paces it (its rate, pause and start point; ``restart`` begins each pass);
    ``latched`` topics also publish what lies before the start point; ``progress`` draws the
    line. ``count`` is the number of messages published.
    """

    def __init__(self, path: str, publish: Mapping[str, Callable[[bytes], object]],
                 clock: PlaybackClock, *, latched: Collection[str] = (), loop: bool = False,
                 progress: ReplayProgress | None = None, limits: ReadLimits | None = None):
        """Prepare a player; ``run`` plays."""
        self.path = path
        self.publish = dict(publish)
        self.clock = clock
        self.latched = frozenset(latched)
        self.loop = loop
        self.progress = progress
        self.limits = limits
        self.count = 0

    def _update(self, force: bool = False) -> None:
        if self.progress is not None:
            self.progress.update(self.count, force)

    def run(self, stop: threading.Event) -> int:
        """Play until the end (never, when looping) or ``stop``; return the messages published.

        What ended reading early (a damaged file, ``BagError``) is raised after the last
        message that could be read went out.
        """
        if not self.publish:
            return 0
        clock, publish, latched = self.clock, self.publish, self.latched
        start = clock.start_ns if clock.start_ns > clock.recording_start_ns else None
        reader = ReadAhead(self.path, list(publish), start_ns=start, latched=latched,
                           loop=self.loop, limits=self.limits)
        reader.start()
        clock.restart()
        update = self._update
        try:
            while not stop.is_set():
                try:
                    item = reader.queue.get(timeout=0.2)
                except queue.Empty:
                    continue
                if item is END:
                    break
                if item is LOOP:
                    clock.restart()
                    continue
                for topic, data, log_time in item:
                    if clock.is_before_start(log_time):
                        if topic in latched:
                            publish[topic](data)  # what a late joiner would have latched
                        continue
                    if clock.unthrottled:
                        clock.played(log_time)
                    elif not clock.wait_until(log_time, stop, update):
                        break
                    publish[topic](data)
                    self.count += 1
                    update()
                reader.taken(item)
            update(force=True)
            if reader.error is not None:
                raise reader.error
        finally:
            reader.stop.set()
            if self.progress is not None:
                self.progress.end()
        return self.count
