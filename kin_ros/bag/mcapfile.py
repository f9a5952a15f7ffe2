"""A damage-tolerant MCAP file parser: every record checked, nothing but ``BagError`` raised.

The ``mcap`` package trusts the bytes it reads (a flipped bit gives ``struct.error``,
``UnicodeDecodeError`` or a zstd error, or garbage as data). This module parses MCAP's records
(https://mcap.dev/spec) itself, from a read-only memory map, and checks them (the records
are parsed in ``kin_ros.bag.records``, chunks in ``kin_ros.bag.chunks``):

- ``open_file`` checks the magic (and names sqlite3 bags) and the header record;
- ``McapFile.layout()`` finds the chunks and the records outside them. It trusts the summary
  section only when the footer parses, the summary CRC (when not 0) matches, every record in it
  parses and every chunk index points at a chunk record of the indexed length; otherwise it
  scans the data section record by record, and past damage it searches for the next chunk
  record whose header and content check out (resynchronising), so chunks after the damage are
  found too;
- ``McapFile.chunk_records(ref)`` decompresses one chunk, checks its size and its CRC (when
  not 0: rosbag2 writes 0 by default, ``noChunkCRC``) and parses every record in it; a chunk that
  fails any check is lost as a whole (``ChunkDamaged``), never returned in part.

Memory does not depend on what a file claims (``ReadLimits``): a chunk whose stated
decompressed size is over ``max_chunk_bytes`` (default 256 MiB) is refused before anything is
decompressed, a zstd frame without a content size is read into one buffer of the stated size
and no further, and the chunks of one file decompress to at most ``max_chunk_bytes`` plus
``max_ratio`` times the file's size in all (a per-file budget). Message indexes carry no CRC:
``message_index_times`` checks each against the chunk index it belongs to (place, times, entry
offsets) and returns None for one that does not check out.

Offsets are byte offsets in the file. Times are the records' nanoseconds.
"""

from __future__ import annotations

import mmap
import os
from pathlib import Path
import struct
from typing import Iterator
import zlib

from kin_ros.bag.chunks import (
    DEFAULT_LIMITS,
    MIB,
    ChunkDamaged,
    ChunkRef,
    ReadLimits,
    _chunk_ref,
    parse_chunk_content,
)
from kin_ros.bag.errors import BagError
from kin_ros.bag.records import (
    _FOOTER_LEN,
    _HEAD,
    _U32,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    SQLITE_MAGIC,
    Channel,
    ChunkIndex,
    Damaged,
    Header,
    Layout,
    Message,
    Metadata,
    Schema,
    Statistics,
    _Cursor,
    _parse_channel,
    _parse_chunk_index,
    _parse_header,
    _parse_metadata,
    _parse_schema,
    _parse_statistics,
    op_name,
)
from kin_ros.bag.scan import scan

__all__ = ['DEFAULT_LIMITS', 'MIB', 'Channel', 'ChunkDamaged', 'ChunkIndex', 'ChunkRef',
           'Header', 'Layout', 'McapFile', 'Message', 'Metadata', 'ReadLimits', 'Schema',
           'Statistics', 'iter_chunk_messages', 'op_name', 'parse_chunk_content']


# What a parsing step this module does not foresee could raise on damaged bytes; caught at the
# three entry points (layout, chunk_records, message_index_times) and reported as damage.
_UNEXPECTED = (struct.error, IndexError, ValueError, OverflowError, MemoryError)


# -- the file --

def _sqlite(head: bytes) -> bool:
    return head.startswith(SQLITE_MAGIC)


class McapFile:
    """One MCAP file, memory-mapped read-only. Use as a context manager."""

    def __init__(self, path: str | os.PathLike, limits: ReadLimits = DEFAULT_LIMITS):
        self.path = Path(path)
        self.limits = limits
        self.decompressed = 0    # bytes the chunks read so far decompressed to (the budget)
        try:
            self._fh = open(self.path, 'rb')
        except OSError as err:
            raise BagError(f'cannot open ({err.strerror or err})', self.path) from None
        try:
            self.size = os.fstat(self._fh.fileno()).st_size
            if self.size == 0:
                raise BagError('file is empty: nothing was recorded (or the recorder died '
                               'before its first write); `kin_ros bag recover` cannot help',
                               self.path)
            self.buf = mmap.mmap(self._fh.fileno(), 0, access=mmap.ACCESS_READ)
        except BaseException:
            self._fh.close()
            raise
        try:
            self.header, self.header_end = self._check_start()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Release the map and the file."""
        buf = getattr(self, 'buf', None)
        if buf is not None:
            self.buf = None
            try:
                buf.close()
            except BufferError:   # a view still refers to it: unmapped when that one goes
                pass
        self._fh.close()

    def __enter__(self) -> McapFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def error(self, offset: int | None, what: str, recover_helps: bool) -> BagError:
        """Return the one-line BagError for damage at ``offset``."""
        where = f'at byte {offset}: ' if offset is not None else ''
        hint = ('`kin_ros bag recover` salvages the intact part' if recover_helps else
                '`kin_ros bag recover` cannot help')
        return BagError(f'{where}{what}; {hint}', self.path)

    def _check_start(self) -> tuple[Header, int]:
        buf, size = self.buf, self.size
        head = bytes(buf[:16])
        if _sqlite(head):
            raise BagError('this is a sqlite3 (.db3) rosbag2 bag, not MCAP: kin_ros reads MCAP '
                           'only; convert it on a full ROS 2 install with `ros2 bag convert -i '
                           'BAG -o out.yaml` (out.yaml: `output_bags: [{uri: BAG_mcap, '
                           'storage_id: mcap}]`)', self.path)
        if head[:len(MAGIC)] != MAGIC:
            if MAGIC.startswith(head[:len(MAGIC)]) and size < len(MAGIC):
                raise self.error(0, 'file ends inside the MCAP magic: nothing was recorded',
                                 False)
            raise self.error(0, 'not an MCAP file (bad magic bytes): pass a .mcap file or a '
                             'rosbag2 directory recorded with storage mcap', False)
        pos = len(MAGIC)
        if pos + _HEAD.size > size:
            raise self.error(pos, 'file ends inside its header: nothing was recorded (the '
                             'recorder died at once?)', False)
        opcode, length = _HEAD.unpack_from(buf, pos)
        if opcode != OP_HEADER:
            raise self.error(pos, 'the MCAP header record is missing or damaged', False)
        end = pos + _HEAD.size + length
        if end > size:
            if length > 1 << 20:
                raise self.error(pos, 'the MCAP header record is damaged (bad length)', False)
            raise self.error(pos, 'file ends inside its header: nothing was recorded (the '
                             'recorder died at once?)', False)
        try:
            header = _parse_header(_Cursor(buf, pos + _HEAD.size, end))
        except Damaged as err:
            raise self.error(pos, f'the MCAP header record is damaged ({err})', False) from None
        return header, end

    # -- layout ------------------------------------------------------------------------------
    def layout(self) -> Layout:
        """Return the file's chunks and records outside chunks (see the module docstring)."""
        try:
            return self._layout()
        except _UNEXPECTED as err:  # a check this parser lacks: still one line, never a crash
            raise self.error(None, f'unreadable ({type(err).__name__}: {err})', True) from None

    def _layout(self) -> Layout:
        layout = Layout(header=self.header, size=self.size)
        footer = self._footer()
        if footer is not None:
            layout.complete = True
            why = self._read_summary(layout, *footer)
            if not why:
                layout.indexed = True
                return layout
            layout.why_not_indexed = why
            summary_schemas, summary_channels = layout.schemas, layout.channels
            fresh = Layout(header=self.header, size=self.size, complete=True,
                           why_not_indexed=why)
            summary_start, _, footer_start = footer
            scan(self, fresh, summary_start if self.header_end < summary_start <= footer_start
                       else footer_start)
            # Channels defined only in a lost chunk are still known from a readable summary.
            for sid, s in summary_schemas.items():
                fresh.schemas.setdefault(sid, s)
            for cid, ch in summary_channels.items():
                fresh.channels.setdefault(cid, ch)
            return fresh
        layout.why_not_indexed = 'no footer'
        scan(self, layout)
        return layout

    def _footer(self) -> tuple[int, int, int] | None:
        buf, size = self.buf, self.size
        start = size - len(MAGIC) - _FOOTER_LEN
        if start < self.header_end or bytes(buf[size - len(MAGIC):]) != MAGIC:
            return None
        opcode, length = _HEAD.unpack_from(buf, start)
        if opcode != OP_FOOTER or length != 20:
            return None
        summary_start, offsets_start = struct.unpack_from('<QQ', buf, start + 9)
        crc = _U32.unpack_from(buf, start + 25)[0]
        return summary_start, crc, start

    def _read_summary(self, layout: Layout, summary_start: int, crc: int, footer: int) -> str:
        """Fill ``layout`` from the summary section; return '' or why it cannot be used."""
        buf = self.buf
        if summary_start == 0:
            return 'no summary section'
        if not self.header_end <= summary_start <= footer:
            return 'the footer points outside the file'
        if crc and zlib.crc32(buf[summary_start:footer + 25]) != crc:
            return 'the summary section is damaged (CRC mismatch)'
        pos = summary_start
        try:
            while pos < footer:
                if pos + 9 > footer:
                    raise Damaged('record header cut off')
                opcode, length = _HEAD.unpack_from(buf, pos)
                body, stop = pos + 9, pos + 9 + length
                if stop > footer:
                    raise Damaged(f'{op_name(opcode)} record overruns the summary')
                c = _Cursor(buf, body, stop)
                if opcode == OP_SCHEMA:
                    s = _parse_schema(c)
                    layout.schemas[s.id] = s
                elif opcode == OP_CHANNEL:
                    ch = _parse_channel(c)
                    layout.channels[ch.id] = ch
                elif opcode == OP_CHUNK_INDEX:
                    layout.chunk_indexes.append(_parse_chunk_index(c))
                elif opcode == OP_STATISTICS:
                    layout.statistics = _parse_statistics(c)
                elif opcode == OP_METADATA_INDEX:
                    offset, mlen = c.u64(), c.u64()
                    layout.metadata.append(self._metadata_at(offset, mlen))
                elif opcode in (OP_HEADER, OP_FOOTER, OP_CHUNK, OP_MESSAGE):
                    raise Damaged(f'{op_name(opcode)} record in the summary')
                pos = stop
        except Damaged as err:
            return f'the summary section is damaged at byte {pos} ({err})'
        stats = layout.statistics
        if not layout.chunk_indexes and (stats is None or stats.message_count):
            return 'no chunk index'
        for index in layout.chunk_indexes:
            try:
                ref = _chunk_ref(buf, index.offset, summary_start)
            except Damaged:
                return f'the chunk index points at byte {index.offset}, where no chunk is'
            if ref.length != index.length:
                return f'the chunk at byte {index.offset} is not the indexed length'
            layout.chunks.append(ref)
        return ''

    def _metadata_at(self, offset: int, length: int) -> Metadata:
        if offset + length > self.size or length < 9:
            raise Damaged('metadata index points outside the file')
        opcode, rlen = _HEAD.unpack_from(self.buf, offset)
        if opcode != OP_METADATA or 9 + rlen != length:
            raise Damaged('metadata index points at no metadata record')
        return _parse_metadata(_Cursor(self.buf, offset + 9, offset + length))

    # -- chunk content ---------------------------------------------------------------------------
    def budget(self) -> int:
        """Bytes all chunks of this file may decompress to (see ``ReadLimits``)."""
        return self.limits.max_chunk_bytes + self.limits.max_ratio * self.size

    def refusal(self, ref: ChunkRef, spent: int | None = None) -> str:
        """Why ``ref`` is not decompressed ('' when it is): over the limits or the budget.

        ``spent``: bytes decompressed before it (default: what this file read so far).
        """
        over = self.limits.over(ref)
        if over or not ref.compression:
            return over
        spent = self.decompressed if spent is None else spent
        if spent + ref.uncompressed_size > self.budget():
            return (f'the chunks before it decompress to {spent} bytes; with its '
                    f'{ref.uncompressed_size} the file would pass its budget of {self.budget()} '
                    f'(max chunk + {self.limits.max_ratio} x the file size: a decompression '
                    f'bomb?)')
        return ''

    def chunk_records(self, ref: ChunkRef) -> list:
        """Return the records of one chunk; ``ChunkDamaged`` when it fails a check."""
        refused = self.refusal(ref)
        if refused:
            raise ChunkDamaged(refused)
        try:
            with memoryview(self.buf) as view:
                records = parse_chunk_content(
                    ref, view[ref.data_start:ref.data_start + ref.data_len], self.limits)
        except _UNEXPECTED as err:
            raise ChunkDamaged(f'{type(err).__name__}: {err}') from None
        if ref.compression:
            self.decompressed += ref.uncompressed_size
        return records

    def message_index_times(self, index: ChunkIndex) -> dict[int, tuple[int, int, int]] | None:
        """Per channel of one indexed chunk: (count, first, last log time); None if damaged.

        Message indexes carry no CRC: each must lie in the span after its chunk that the chunk
        index gives, name its channel, and hold entries whose times are within the chunk's
        and whose offsets are inside its decompressed size.
        """
        out = {}
        buf = self.buf
        lo_pos = index.offset + index.length
        hi_pos = lo_pos + index.message_index_length
        if hi_pos > self.size:
            return None
        lo_t, hi_t, usize = index.start_ns, index.end_ns, index.uncompressed_size
        try:
            for cid, offset in index.message_index_offsets.items():
                if not lo_pos <= offset <= hi_pos - 9:
                    return None
                opcode, length = _HEAD.unpack_from(buf, offset)
                if opcode != OP_MESSAGE_INDEX or offset + 9 + length > hi_pos:
                    return None
                c = _Cursor(buf, offset + 9, offset + 9 + length)
                if c.u16() != cid:
                    return None
                n = c.u32()
                if n % 16:
                    return None
                start = c._need(n)   # Damaged when the records overrun the index record
                entries = list(struct.iter_unpack('<QQ', buf[start:start + n]))
                if not entries:
                    continue
                times = [t for t, _ in entries]
                first, last = min(times), max(times)
                if first < lo_t or last > hi_t or max(o for _, o in entries) >= usize:
                    return None
                out[cid] = (len(times), first, last)
        except (Damaged, *_UNEXPECTED):
            return None
        return out


def iter_chunk_messages(mf: McapFile, ref: ChunkRef) -> Iterator:
    """Yield the records of one chunk (see ``McapFile.chunk_records``)."""
    yield from mf.chunk_records(ref)
