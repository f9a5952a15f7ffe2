"""Read recordings: messages as real ROS message objects, summaries, damaged files.

``read_messages(path, topics=None)`` yields ``(topic, message, log_time_ns)`` in log-time order
per file (files of a split bag in order). ``path`` is a ``.mcap`` file or a rosbag2 bag
directory (its ``metadata.yaml`` lists the files; without one, every ``*.mcap`` in it, sorted).

Files are parsed by ``kin_ros.bag.mcapfile``, which checks every record: a complete file is
read through its summary (chunk indexes); a file without a usable summary (the recorder was
killed, the disk filled, bytes were damaged) is scanned, and past damage the scan finds the
next intact chunk. A chunk whose CRC (when written) or content does not check out is skipped
whole. Whatever was lost is said once per file in a ``BagWarning``;
``kin_ros bag recover`` rewrites such a file as a valid one with every intact chunk.

Channels decode lazily, each on its own (``kin_ros.bag.decode``): installed message classes
first, then the definition in the file. A channel that cannot be decoded is skipped with one
``BagWarning`` naming it; the others are read. Anything wrong with a file as a whole (not
MCAP, no ``ros2`` profile, a sqlite3 bag, a damaged header) is one ``BagError``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from kin_ros.bag.bagfile import BagFile
from kin_ros.bag.errors import BagError, BagWarning
from kin_ros.bag.files import _bag_topic_types, bag_files
from kin_ros.bag.info import BagSummary, TopicSummary, summary
from kin_ros.bag.mcapfile import Channel, ReadLimits, Schema

__all__ = ['BagSummary', 'BagWarning', 'ReadLimits', 'TopicSummary', 'bag_files',
           'iter_records', 'read_messages', 'summary']


# -- reading --
def read_messages(path: str | os.PathLike, topics: Iterable[str] | str | None = None,
                  *, raw: bool = False, limits: ReadLimits | None = None,
                  start_ns: int | None = None, end_ns: int | None = None
                  ) -> Iterator[tuple[str, Any, int]]:
    """Yield ``(topic, message, log_time_ns)`` of every message on ``topics`` (None: all).

    Only messages with ``start_ns <= log_time_ns < end_ns`` (a bound left None is open), as
    mcap's ``iter_messages(start_time=, end_time=)``: chunks outside the range, or without
    the topics, are not decompressed (``ValueError`` when ``start_ns > end_ns``). With
    ``raw=True`` the message is the CDR ``bytes`` instead. Damaged or truncated files are
    read as far as they are intact, with one ``BagWarning`` per file saying what was lost; a
    recording of which nothing can be read (every chunk lost, every topic undecodable) raises
    ``BagError``. ``limits`` bounds memory (``ReadLimits``, default 256 MiB chunks).
    """
    for item in iter_records(path, topics, raw=raw, limits=limits, start_ns=start_ns,
                             end_ns=end_ns):
        yield item[0], item[1], item[2]


def iter_records(path: str | os.PathLike, topics: Iterable[str] | str | None = None,
                 *, raw: bool = False, limits: ReadLimits | None = None,
                 start_ns: int | None = None, end_ns: int | None = None
                 ) -> Iterator[tuple[str, Any, int, int, Channel, Schema]]:
    """Yield ``(topic, message, log_time_ns, publish_time_ns, channel, schema)``.

    The time range and the rest as ``read_messages``; with ``raw=True`` every channel is
    yielded (as bytes), decodable or not.
    """
    if start_ns is not None and end_ns is not None and start_ns > end_ns:
        raise ValueError(f'start_ns {start_ns} is after end_ns {end_ns}')
    span = (start_ns, end_ns)
    wanted = {topics} if isinstance(topics, str) else (set(topics) if topics else None)
    path = Path(path)
    bag_types = _bag_topic_types(path)
    total = 0
    unreadable: list[tuple[BagFile, str]] = []
    for file in bag_files(path):
        count, f, why = yield from _iter_file(file, wanted, span, raw, bag_types, limits)
        total += count
        if why:
            unreadable.append((f, why))
    if unreadable and not total:
        raise BagError(unreadable[0][1], unreadable[0][0].path)
    for f, _ in unreadable:
        f.warn(0)


def _iter_file(path: Path, wanted: set[str] | None, span: tuple[int | None, int | None],
               raw: bool, bag_types: dict[str, str], limits: ReadLimits | None):
    """Yield one file's records; return (messages yielded, the file, why nothing was read)."""
    with BagFile(path, bag_types, limits) as f:
        count = seen = 0
        finished = False
        try:
            decoders: dict[int, Callable | None] = {}
            for message, channel in f.messages(wanted, *span):
                seen += 1
                data, log_time, publish_time = message.data, message.log_time, (
                    message.publish_time)
                del message   # a view of its chunk: the next chunk is read without it
                if type(data) is not bytes:
                    data = bytes(data)
                schema = f.schemas.get(channel.schema_id)
                if raw:
                    count += 1
                    yield channel.topic, data, log_time, publish_time, channel, schema
                    continue
                cid = channel.id
                decode = decoders.get(cid, False)
                if decode is False:
                    decode = decoders[cid] = f.decoder(channel)
                if decode is None:
                    continue
                try:
                    value = decode(data)
                except Exception:  # noqa: BLE001 - rclpy raises RMWError, mcap_ros2 others
                    f.bad_messages[channel.topic] = f.bad_messages.get(channel.topic, 0) + 1
                    continue
                data = None
                count += 1
                yield channel.topic, value, log_time, publish_time, channel, schema
            finished = True
        finally:
            if not finished:
                f.warn(count)
        why = '' if count else f.nothing_readable(seen)
        if not why:
            f.warn(count)
        return count, f, why
