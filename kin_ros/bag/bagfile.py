"""One open MCAP file of a recording: its layout, the damage found, decoders, its messages.

``BagFile.messages`` yields every intact message in log-time order: chunks that overlap in time
are merged (up to ``ReadLimits.max_pending_bytes`` held back), a chunk that does not check out
is lost whole and counted, and a time range and a topic set skip whole chunks by their headers
and chunk indexes before anything is decompressed. ``problems`` and ``warn`` say what was lost.
"""

from __future__ import annotations

from bisect import bisect_left
import heapq
from pathlib import Path
from typing import Callable, Iterable, Iterator
import warnings

from kin_ros.bag.decode import Undecodable, decoder_for, type_of
from kin_ros.bag.errors import BagWarning
from kin_ros.bag.files import _parse_serialized, _topic_types
from kin_ros.bag.mcapfile import (
    DEFAULT_LIMITS,
    Channel,
    ChunkDamaged,
    ChunkRef,
    Layout,
    McapFile,
    Message,
    ReadLimits,
    Schema,
)
from kin_ros.interfaces.definitions import PROFILE

__all__ = ['BagFile']

_NO_END = 1 << 64   # past every uint64 log time


class BagFile:
    """One open file: its layout, the damage found, and per-channel decoders."""

    def __init__(self, path: Path, bag_types: dict[str, str] | None = None,
                 limits: ReadLimits | None = None):
        self.path = path
        self.limits = limits or DEFAULT_LIMITS
        self.mf = McapFile(path, self.limits)
        try:
            if self.mf.header.profile != PROFILE:
                raise self.mf.error(8, f'MCAP profile is {self.mf.header.profile!r}, not '
                                    f'{PROFILE!r}: not a ROS 2 recording (record it with '
                                    f'mcap_record or ros2 bag record -s mcap)', False)
            self.layout: Layout = self.mf.layout()
        except BaseException:
            self.mf.close()
            raise
        self.schemas: dict[int, Schema] = dict(self.layout.schemas)
        self.channels: dict[int, Channel] = dict(self.layout.channels)
        self.lost_chunks: list[tuple[int, str, int]] = []   # (offset, why, messages if known)
        self.chunks_read = 0
        self.chunks_skipped = 0   # chunks outside a time range or topic set, not read
        self.index_damage: list[int] = []   # offsets of chunks whose message index is damaged
        #: chunk offset -> channel id -> (count, first, last log time), when asked for (verify)
        self.chunk_stats: dict[int, dict[int, tuple[int, int, int]]] | None = None
        self.undecodable: dict[str, str] = {}
        self.bad_messages: dict[str, int] = {}
        self._bag_types = bag_types or {}
        self._metadata: dict | None | bool = False   # parsed on first use (YAML is slow)
        self._types: dict[str, str] | None = None
        self._decoders: dict[int, Callable | None] = {}
        self._index_counts: dict[int, int] | None = None

    @property
    def metadata(self) -> dict | None:
        """The bag metadata of the file's last valid ``rosbag2`` record, or None."""
        if self._metadata is False:
            self._metadata = None
            for meta in reversed(self.layout.metadata):
                if meta.name == 'rosbag2' and 'serialized_metadata' in meta.metadata:
                    self._metadata = _parse_serialized(meta.metadata['serialized_metadata'],
                                                       self.path)
                    if self._metadata is not None:
                        break
        return self._metadata

    @property
    def ros_distro(self) -> str | None:
        """The ``ROS_DISTRO`` of a ``rosbag2`` record (older rosbag2 writes only that)."""
        for meta in reversed(self.layout.metadata):
            if meta.name == 'rosbag2' and 'ROS_DISTRO' in meta.metadata:
                return meta.metadata['ROS_DISTRO']
        return None

    @property
    def types(self) -> dict[str, str]:
        """Topic -> type from the bag's metadata.yaml and the file's metadata record."""
        if self._types is None:
            self._types = dict(self._bag_types)
            self._types.update(_topic_types(self.metadata))
        return self._types

    def close(self) -> None:
        self.mf.close()

    def __enter__(self) -> BagFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def type_name(self, channel: Channel) -> str:
        schema = self.schemas.get(channel.schema_id)
        if schema is not None and schema.name:
            return schema.name
        return type_of(None, self.types.get(channel.topic, ''))

    def decoder(self, channel: Channel) -> Callable | None:
        """Return the channel's decoder, or None (warned once) when it cannot be decoded."""
        cid = channel.id
        if cid in self._decoders:
            return self._decoders[cid]
        try:
            decode = decoder_for(self.schemas.get(channel.schema_id), channel,
                                 self.type_name(channel))
        except Undecodable as err:
            decode = None
            self.undecodable[channel.topic] = str(err)
            warnings.warn(f'{self.path}: topic {channel.topic} is skipped: {err}', BagWarning,
                          stacklevel=4)
        self._decoders[cid] = decode
        return decode

    def _chunk_count(self, offset: int) -> int:
        """Messages in the indexed chunk at ``offset`` (from its message indexes), or -1."""
        if not self.layout.indexed:
            return -1
        for index in self.layout.chunk_indexes:
            if index.offset == offset:
                times = self.mf.message_index_times(index)
                return sum(n for n, _, _ in times.values()) if times else -1
        return -1

    def messages(self, wanted: set[str] | None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[tuple[Message, Channel]]:
        """Yield every intact message of ``wanted`` topics (None: all) in log-time order.

        Only messages with ``start_ns <= log_time < end_ns`` (either bound None: open), as
        mcap's ``iter_messages(start_time=, end_time=)``. In a file read through its summary,
        chunks whose time range lies outside, or whose chunk index names none of the wanted
        topics, are not decompressed; in a scanned file every chunk is read (a chunk left out
        could hold the only record of a channel).
        """
        lo = 0 if start_ns is None else start_ns
        hi = _NO_END if end_ns is None else end_ns
        chunks = sorted(self._chunks_needed(wanted, lo, hi),
                        key=lambda r: (r.start_ns, r.offset))
        stream = self._chunked(chunks, wanted, lo, hi)
        loose = [m for m in self.layout.loose_messages if lo <= m.log_time < hi]
        if loose:
            ordered = sorted(loose, key=lambda m: m.log_time)
            stream = heapq.merge(stream, self._known(ordered, wanted),
                                 key=lambda item: item[0].log_time)
        yield from stream

    def _chunks_needed(self, wanted: set[str] | None, lo: int, hi: int) -> list[ChunkRef]:
        """Return the chunks that can hold a wanted message in ``[lo, hi)`` (see ``messages``)."""
        chunks = self.layout.chunks
        layout = self.layout
        if (wanted is None and lo == 0 and hi == _NO_END) or not layout.indexed:
            return list(chunks)
        channels = self.channels
        # Skipping is safe when the summary defines every channel the chunks hold.
        if any(cid not in channels for index in layout.chunk_indexes
               for cid in index.message_index_offsets):
            return list(chunks)
        ids = None if wanted is None else {cid for cid, ch in channels.items()
                                           if ch.topic in wanted}
        out = []
        for index, ref in zip(layout.chunk_indexes, chunks):
            if ref.end_ns < lo or ref.start_ns >= hi:
                self.chunks_skipped += 1
                continue
            held = index.message_index_offsets
            if ids is not None and held and not ids.intersection(held):
                self.chunks_skipped += 1
                continue
            out.append(ref)
        return out

    def _known(self, messages: Iterable[Message], wanted: set[str] | None):
        channels = self.channels
        for m in messages:
            channel = channels.get(m.channel_id)
            if channel is not None and (wanted is None or channel.topic in wanted):
                yield m, channel

    def _chunked(self, chunks, wanted: set[str] | None, lo: int, hi: int):
        pending: list[tuple[Message, Channel]] = []
        held = 0                       # bytes of the messages in pending (about)
        cap = self.limits.max_pending_bytes
        merge = True                   # False past the cap: the rest in chunk order
        channels, schemas = self.channels, self.schemas
        n = len(chunks)
        # Damage that copies bytes can duplicate a whole chunk elsewhere; a recorder never
        # writes the same chunk (times, size, CRC) twice, so a second one is read once only.
        done: set[tuple[int, int, int, int]] = set()
        for i, ref in enumerate(chunks):
            key = (ref.start_ns, ref.end_ns, ref.uncompressed_size, ref.crc)
            if ref.crc and key in done:
                continue
            try:
                records = self.mf.chunk_records(ref)
            except ChunkDamaged as err:
                self.lost_chunks.append((ref.offset, str(err), self._chunk_count(ref.offset)))
                continue
            done.add(key)
            self.chunks_read += 1
            clip = ref.start_ns < lo or ref.end_ns >= hi   # some messages may lie outside
            if self.chunk_stats is not None:
                self.chunk_stats[ref.offset] = _per_channel(records)
            fresh = []
            last = -1
            ordered = True
            for rec in records:
                if type(rec) is Message:
                    channel = channels.get(rec.channel_id)
                    if channel is None or (wanted is not None and channel.topic not in wanted):
                        continue
                    if clip and not lo <= rec.log_time < hi:
                        continue
                    if rec.log_time < last:
                        ordered = False
                    last = rec.log_time
                    fresh.append((rec, channel))
                elif type(rec) is Channel:
                    channels.setdefault(rec.id, rec)
                elif type(rec) is Schema:
                    schemas.setdefault(rec.id, rec)
            # Messages are views of the chunk: nothing here may keep one past its turn.
            rec = records = None
            next_start = chunks[i + 1].start_ns if i + 1 < n else None
            if not merge or (not pending and ordered and (next_start is None
                                                          or last < next_start)):
                yield from fresh
                fresh = None
                continue
            size = _held(fresh)
            if held + size > cap:
                merge = False
                warnings.warn(f'{self.path}: chunks that overlap in time would hold more than '
                              f'{cap} bytes of messages back for time order: the rest of the '
                              f'file is read chunk by chunk, not merged by time', BagWarning,
                              stacklevel=4)
                yield from pending
                pending, held = [], 0
                yield from fresh
                fresh = None
                continue
            for m, _ in fresh:   # held back: copied, so the chunk can go
                m.data = bytes(m.data)
            pending.extend(fresh)
            fresh = None
            held += size
            pending.sort(key=lambda item: item[0].log_time)
            if next_start is None:
                cut = len(pending)
            else:
                cut = bisect_left(pending, next_start, key=lambda item: item[0].log_time)
            out = pending[:cut]
            del pending[:cut]
            held -= _held(out)
            yield from out
        yield from pending

    def nothing_readable(self, seen: int) -> str:
        """Why nothing of this file can be read ('' when something can, or nothing is there).

        ``seen``: messages met (decodable or not) on the topics asked for.
        """
        if self.lost_chunks and not self.chunks_read and not self.layout.loose_messages:
            return f'no chunk can be read: {self.problems()}'
        if seen and self.undecodable:
            return 'no topic can be decoded: ' + '; '.join(
                f'{topic}: {why}' for topic, why in sorted(self.undecodable.items()))
        return ''

    def problems(self, read: int | None = None) -> str:
        """Return what was lost or wrong in this file, '' when nothing."""
        layout = self.layout
        parts = []
        if not layout.complete:
            lost = sum(end - start for start, end, _ in layout.damage)
            parts.append(f'truncated ({layout.damage[-1][2] if layout.damage else "no footer"}'
                         f'): {lost} of {layout.size} bytes lost')
        elif not layout.indexed:
            parts.append(layout.why_not_indexed)
        for start, end, what in layout.damage if layout.complete else layout.damage[:-1]:
            parts.append(f'{what} at bytes {start}-{end}')
        for offset, why, count in self.lost_chunks:
            known = f', {count} messages' if count >= 0 else ''
            parts.append(f'chunk at byte {offset} lost ({why}{known})')
        for offset in self.index_damage:
            parts.append(f'the message index of the chunk at byte {offset} is damaged (no CRC '
                         f'covers it; the chunk was read instead)')
        for topic, count in self.bad_messages.items():
            parts.append(f'{count} messages on {topic} do not decode')
        return '; '.join(parts)

    def warn(self, read: int) -> None:
        problems = self.problems()
        if not problems:
            return
        stats = self.layout.statistics if self.layout.indexed else None
        of = f' of {stats.message_count}' if stats is not None else ''
        recoverable = bool(self.layout.damage or self.lost_chunks or not self.layout.indexed)
        hint = ('; `kin_ros bag recover` rewrites it as a valid file with every intact chunk'
                if recoverable else '')
        if not self.layout.complete:
            text = (f'{self.path}: {problems}: read {read}{of} messages up to the last complete '
                    f'chunk{hint}')
        elif not self.layout.indexed and not self.layout.damage and not self.lost_chunks:
            text = f'{self.path}: {problems}: read {read} messages linearly{hint}'
        else:
            text = f'{self.path}: damaged: {problems}: read {read}{of} messages{hint}'
        warnings.warn(text, BagWarning, stacklevel=4)


def _per_channel(records: list) -> dict[int, tuple[int, int, int]]:
    out: dict[int, tuple[int, int, int]] = {}
    for rec in records:
        if type(rec) is Message:
            n, lo, hi = out.get(rec.channel_id, (0, rec.log_time, rec.log_time))
            out[rec.channel_id] = (n + 1, min(lo, rec.log_time), max(hi, rec.log_time))
    return out


def _held(items: list) -> int:
    """About the bytes ``(message, channel)`` items keep in memory (data plus objects)."""
    return sum(len(m.data) for m, _ in items) + 200 * len(items)
