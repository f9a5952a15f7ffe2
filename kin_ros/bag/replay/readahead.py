"""Read a recording ahead of its playback: batches of raw messages in a bounded queue.

One thread reads ``(topic, cdr, log_time_ns)`` in log-time order into batches of ``BATCH``
messages (a queue hand-off costs more than a publish), at most ``READ_AHEAD`` messages and
``READ_AHEAD_BYTES`` bytes ahead (one larger message still passes), so playback does not
starve and memory stays bounded. With a start point, each pass first reads the latched topics'
messages before it (what a late joiner would have received), then every topic from it on, by
the reader's time range: earlier chunks are not decompressed.
"""

from __future__ import annotations

import queue
import threading
from typing import Collection, Union

from kin_ros.bag.mcapfile import ReadLimits
from kin_ros.bag.reader import iter_records

__all__ = ['BATCH', 'END', 'LOOP', 'READ_AHEAD', 'READ_AHEAD_BYTES', 'ReadAhead']

READ_AHEAD = 20_000  # messages
READ_AHEAD_BYTES = 64 << 20  # bytes of messages read ahead
BATCH = 256  # messages per queue item

#: Queue items after the batches: a pass is over and the next one starts; reading ended.
LOOP = object()
END = object()

Batch = list[tuple[str, bytes, int]]
Item = Union[Batch, object]


class ReadAhead(threading.Thread):
    """Read ``topics`` of ``path`` into ``queue``: batches, ``LOOP`` between passes, ``END``.

    ``start_ns``: messages before it are read only for ``latched`` topics; None reads all.
    ``error`` is what ended reading early (raised again by the player).
    """

    def __init__(self, path: str, topics: Collection[str], *, start_ns: int | None = None,
                 latched: Collection[str] = (), loop: bool = False,
                 limits: ReadLimits | None = None):
        """Prepare the thread (``start`` begins reading)."""
        super().__init__(daemon=True, name='replay_read_ahead')
        self.path, self.topics, self.loop = path, list(topics), loop
        self.start_ns = start_ns
        self.latched = [t for t in self.topics if t in set(latched)]
        self.limits = limits
        self.queue: queue.Queue = queue.Queue(maxsize=max(2, READ_AHEAD // BATCH))
        self.stop = threading.Event()
        self.error: BaseException | None = None
        self._room = threading.Condition()
        self._held = 0   # bytes in the queue

    def taken(self, batch: Batch) -> None:
        """Give back the read-ahead room of a batch the player has published."""
        with self._room:
            self._held -= sum(len(data) for _, data, _ in batch)
            self._room.notify()

    def _pass(self):
        """Yield one pass's records: the latched topics before the start point, then the rest."""
        if self.start_ns is not None and self.latched:
            yield from iter_records(self.path, self.latched, raw=True, limits=self.limits,
                                    end_ns=self.start_ns)
        yield from iter_records(self.path, self.topics, raw=True, limits=self.limits,
                                start_ns=self.start_ns)

    def run(self) -> None:
        """Read until the end (every pass when looping) or ``stop``."""
        batch: Batch = []
        size = 0
        try:
            while not self.stop.is_set():
                for topic, data, log_time, *_ in self._pass():
                    batch.append((topic, data, log_time))
                    size += len(data)
                    if len(batch) >= BATCH or size >= READ_AHEAD_BYTES // 64:
                        self._put(batch)
                        batch, size = [], 0
                        if self.stop.is_set():
                            return
                if batch:
                    self._put(batch)
                    batch, size = [], 0
                if not self.loop:
                    break
                self._put(LOOP)
        except BaseException as err:  # noqa: BLE001 - reported by the player
            self.error = err
        finally:
            if batch:
                self._put(batch)
            self._put(END)

    def _put(self, item: Item) -> None:
        if isinstance(item, list):
            size = sum(len(data) for _, data, _ in item)
            with self._room:
                while self._held and self._held + size > READ_AHEAD_BYTES and not (
                        self.stop.is_set()):
                    self._room.wait(0.1)
                self._held += size
        while not self.stop.is_set():
            try:
                self.queue.put(item, timeout=0.1)
                return
            except queue.Full:
                continue
