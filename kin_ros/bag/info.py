"""Summaries of recordings (what ``kin_ros bag info`` prints), from their summary sections.

A topic's rate is ``kin_ros.units.rate_hz`` over the span of its log times (tf2's rule, the one
rate rule of kin_ros).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path

from kin_ros.bag.bagfile import BagFile, _per_channel
from kin_ros.bag.errors import BagError
from kin_ros.bag.files import _bag_topic_types, bag_files
from kin_ros.bag.mcapfile import ChunkDamaged, ReadLimits
from kin_ros.bag.qos_yaml import parse_qos_profiles
from kin_ros.units import rate_hz

__all__ = ['BagSummary', 'TopicSummary', 'summary', 'topic_rate_hz']


@dataclass
class TopicSummary:
    """One topic of a recording: type, count, mean rate (Hz) and recorded QoS offers."""

    name: str
    type: str
    count: int
    rate_hz: float
    qos_profiles: list[dict]
    type_hash: str = ''
    first_ns: int | None = None
    last_ns: int | None = None
    serialization_format: str = 'cdr'
    schema_encoding: str = ''


def topic_rate_hz(topic: TopicSummary) -> float:
    """Mean rate of a topic (Hz): ``kin_ros.units.rate_hz`` over the span of its log times."""
    if topic.first_ns is None or topic.last_ns is None:
        return 0.0
    return rate_hz(topic.count, topic.last_ns - topic.first_ns)


@dataclass
class BagSummary:
    """What ``kin_ros bag info`` prints: times (ns), size, compression, topics."""

    path: Path
    files: list[Path]
    start_ns: int
    end_ns: int
    message_count: int
    size_bytes: int
    compression: list[str]
    topics: dict[str, TopicSummary]
    complete: bool = True
    chunk_count: int = 0
    metadata: dict | None = None
    problems: list[str] = field(default_factory=list)
    ros_distro: str | None = None

    @property
    def duration_ns(self) -> int:
        """Return the time between the first and the last message, nanoseconds."""
        return max(0, self.end_ns - self.start_ns)


def summary(path: str | os.PathLike, *, verify: bool = False,
            limits: ReadLimits | None = None) -> BagSummary:
    """Summarize a recording from its summary sections (reading the chunks of files without).

    Each message index is checked against its chunk index; a chunk whose index is damaged is
    read. ``verify=True`` reads every chunk of every file (CRCs, decompression, records) and
    compares it with its message indexes, so the counts are what can be read and ``problems``
    names every damaged chunk and index. Chunks over ``limits`` are not read and are named in
    ``problems``; a file of which no chunk can be read raises ``BagError``.
    """
    path = Path(path)
    files = bag_files(path)
    bag_types = _bag_topic_types(path)
    topics: dict[str, TopicSummary] = {}
    start, end, total, size, chunks = None, None, 0, 0, 0
    compression: set[str] = set()
    complete = True
    problems: list[str] = []
    metadata = None
    distro = None
    for file in files:
        size += file.stat().st_size
        per_topic: dict[str, list] = {}   # topic -> [channel, count, first, last]
        with BagFile(file, bag_types, limits) as f:
            layout = f.layout
            metadata = f.metadata or metadata
            distro = f.ros_distro or (f.metadata or {}).get('ros_distro') or distro
            chunks += len(layout.chunks)
            compression.update(ref.compression or 'none' for ref in layout.chunks)
            stats = layout.statistics
            if layout.indexed and stats is not None and not verify:
                times: dict[int, tuple[int, int]] = {}
                lost: dict[int, int] = {}    # channel id -> messages in chunks not readable
                spent = 0   # what reading the chunks would decompress (the budget)
                for index, ref in zip(layout.chunk_indexes, layout.chunks):
                    per = f.mf.message_index_times(index)
                    over = f.mf.refusal(ref, spent)
                    if not over and ref.compression:
                        spent += ref.uncompressed_size
                    if over:
                        f.lost_chunks.append((ref.offset, over, sum(
                            n for n, _, _ in per.values()) if per else -1))
                        for cid, (n, _, _) in (per or {}).items():
                            lost[cid] = lost.get(cid, 0) + n
                        continue
                    if per is None:   # no CRC covers message indexes: the chunk says
                        f.index_damage.append(ref.offset)
                        try:
                            per = _per_channel(f.mf.chunk_records(ref))
                        except ChunkDamaged as err:
                            f.lost_chunks.append((ref.offset, str(err), -1))
                            continue
                    for cid, (_, lo, hi) in per.items():
                        first, last = times.get(cid, (lo, hi))
                        times[cid] = (min(first, lo), max(last, hi))
                if f.lost_chunks and len(f.lost_chunks) == len(layout.chunks) and not (
                        layout.loose_messages):
                    raise BagError(f'no chunk can be read: {f.problems()}', file)
                for cid, channel in layout.channels.items():
                    first, last = times.get(cid, (None, None))
                    entry = per_topic.setdefault(channel.topic, [channel, 0, None, None])
                    entry[1] += stats.channel_message_counts.get(cid, 0) - lost.get(cid, 0)
                    _widen(entry, first, last)
                if stats.message_count:
                    start = _min(start, stats.start_ns)
                    end = _max(end, stats.end_ns)
                    total += stats.message_count - sum(lost.values())
            else:
                f.chunk_stats = {} if layout.indexed else None
                before = total
                for message, channel in f.messages(None):
                    entry = per_topic.setdefault(channel.topic, [channel, 0, None, None])
                    entry[1] += 1
                    t = message.log_time
                    _widen(entry, t, t)
                    start, end = _min(start, t), _max(end, t)
                    total += 1
                for channel in f.channels.values():
                    per_topic.setdefault(channel.topic, [channel, 0, None, None])
                if total == before and f.nothing_readable(0):
                    raise BagError(f.nothing_readable(0), file)
                _check_indexes(f)
            problem = f.problems()
            if problem:
                problems.append(f'{file.name}: {problem}')
                if not layout.complete or layout.damage or f.lost_chunks or f.index_damage:
                    complete = False
            for name, (channel, n, first, last) in per_topic.items():
                entry = topics.get(name)
                if entry is None:
                    try:
                        profiles = parse_qos_profiles(
                            channel.metadata.get('offered_qos_profiles'))
                    except Exception:  # noqa: BLE001 - shown as unknown
                        profiles = []
                    schema = f.schemas.get(channel.schema_id)
                    entry = topics[name] = TopicSummary(
                        name=name, type=f.type_name(channel) or '?', count=0, rate_hz=0.0,
                        qos_profiles=profiles,
                        type_hash=channel.metadata.get('topic_type_hash', ''),
                        serialization_format=channel.message_encoding,
                        schema_encoding=schema.encoding if schema is not None else '')
                entry.count += n
                if first is not None:
                    entry.first_ns = _min(entry.first_ns, first)
                    entry.last_ns = _max(entry.last_ns, last)
    for entry in topics.values():
        entry.rate_hz = topic_rate_hz(entry)
    return BagSummary(path=path, files=files, start_ns=start or 0, end_ns=end or 0,
                      message_count=total, size_bytes=size,
                      compression=sorted(compression) or ['none'], topics=topics,
                      complete=complete, chunk_count=chunks, metadata=metadata,
                      problems=problems, ros_distro=distro)


def _check_indexes(f: BagFile) -> None:
    """Note each chunk whose message indexes do not describe what the chunk holds (verify)."""
    if f.chunk_stats is None:
        return
    for index in f.layout.chunk_indexes:
        got = f.chunk_stats.get(index.offset)
        if got is not None and f.mf.message_index_times(index) != got:
            f.index_damage.append(index.offset)


def _widen(entry: list, first: int | None, last: int | None) -> None:
    if first is not None:
        entry[2] = _min(entry[2], first)
        entry[3] = _max(entry[3], last)


def _min(a: int | None, b: int) -> int:
    return b if a is None else min(a, b)


def _max(a: int | None, b: int) -> int:
    return b if a is None else max(a, b)
