"""MCAP records (https://mcap.dev/spec): opcodes, the checked cursor, record types, parsers.

Every parser reads through ``_Cursor``, which raises ``Damaged`` (never ``struct.error`` or
``UnicodeDecodeError``) on a record that overruns its bounds or holds bad UTF-8. Times are the
records' nanoseconds; offsets are byte offsets.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import struct

MAGIC = b'\x89MCAP0\r\n'
SQLITE_MAGIC = b'SQLite format 3\x00'

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 7, 8, 9, 10
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 11, 12, 13, 14, 15
_NAMES = {1: 'header', 2: 'footer', 3: 'schema', 4: 'channel', 5: 'message', 6: 'chunk',
          7: 'message index', 8: 'chunk index', 9: 'attachment', 10: 'attachment index',
          11: 'statistics', 12: 'metadata', 13: 'metadata index', 14: 'summary offset',
          15: 'data end'}

_HEAD = struct.Struct('<BQ')
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_MESSAGE = struct.Struct('<HIQQ')
_CHUNK = struct.Struct('<QQQI')
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4


class Damaged(Exception):
    """A record does not parse (internal: turned into a skipped region or a BagError)."""



def op_name(opcode: int) -> str:
    """Return the record name of an opcode (``opcode 0x42`` when unknown)."""
    return _NAMES.get(opcode, f'opcode {opcode:#x}')


# -- record parsers --
class _Cursor:
    """Read MCAP primitives from ``buf[pos:end]``; ``Damaged`` on any overrun or bad UTF-8."""

    __slots__ = ('buf', 'pos', 'end')

    def __init__(self, buf, pos: int, end: int):
        self.buf, self.pos, self.end = buf, pos, end

    def _need(self, n: int) -> int:
        pos = self.pos
        if n < 0 or pos + n > self.end:
            raise Damaged('record ends early')
        self.pos = pos + n
        return pos

    def u8(self) -> int:
        return self.buf[self._need(1)]

    def u16(self) -> int:
        return _U16.unpack_from(self.buf, self._need(2))[0]

    def u32(self) -> int:
        return _U32.unpack_from(self.buf, self._need(4))[0]

    def u64(self) -> int:
        return _U64.unpack_from(self.buf, self._need(8))[0]

    def raw(self, n: int) -> bytes:
        pos = self._need(n)
        return bytes(self.buf[pos:pos + n])

    def string(self) -> str:
        n = self.u32()
        pos = self._need(n)
        try:
            return bytes(self.buf[pos:pos + n]).decode('utf-8')
        except UnicodeDecodeError:
            raise Damaged('a string is not UTF-8') from None

    def bytes32(self) -> bytes:
        return self.raw(self.u32())

    def string_map(self) -> dict[str, str]:
        n = self.u32()
        end = self._need(n) + n
        out = {}
        inner = _Cursor(self.buf, end - n, end)
        while inner.pos < end:
            key = inner.string()
            out[key] = inner.string()
        return out

    def u16_u64_map(self) -> dict[int, int]:
        n = self.u32()
        if n % 10:
            raise Damaged('a map has a bad length')
        start = self._need(n)
        return {_U16.unpack_from(self.buf, p)[0]: _U64.unpack_from(self.buf, p + 2)[0]
                for p in range(start, start + n, 10)}


@dataclass
class Header:
    """The header record: profile (``ros2`` for ROS 2) and writing library."""

    profile: str
    library: str


@dataclass
class Schema:
    """A schema record: id, type name, encoding (``ros2msg`` ...), definition bytes."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class Channel:
    """A channel record: id, schema id (0: none), topic, message encoding, metadata."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class Message:
    """A message record: channel id, sequence, log and publish times (ns), CDR bytes.

    ``data`` is ``bytes`` or a read-only ``memoryview`` of its chunk (``bytes(data)`` copies).
    """

    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class ChunkIndex:
    """A chunk index record (summary): times (ns), offset and length of the chunk."""

    start_ns: int
    end_ns: int
    offset: int
    length: int
    message_index_offsets: dict[int, int]
    message_index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


@dataclass
class Statistics:
    """The statistics record (summary): counts and the message time range (ns)."""

    message_count: int
    chunk_count: int
    start_ns: int
    end_ns: int
    channel_message_counts: dict[int, int]


@dataclass
class Metadata:
    """A metadata record: name (``rosbag2``) and string key-value pairs."""

    name: str
    metadata: dict[str, str]


def _parse_header(c: _Cursor) -> Header:
    return Header(c.string(), c.string())


def _parse_schema(c: _Cursor) -> Schema:
    return Schema(c.u16(), c.string(), c.string(), c.bytes32())


def _parse_channel(c: _Cursor) -> Channel:
    return Channel(c.u16(), c.u16(), c.string(), c.string(), c.string_map())


def _parse_chunk_index(c: _Cursor) -> ChunkIndex:
    start, end, offset, length = c.u64(), c.u64(), c.u64(), c.u64()
    offsets = c.u16_u64_map()
    return ChunkIndex(start, end, offset, length, offsets, c.u64(), c.string(), c.u64(), c.u64())


def _parse_statistics(c: _Cursor) -> Statistics:
    count = c.u64()
    c.u16()
    c.u32()
    c.u32()
    c.u32()
    chunks = c.u32()
    start, end = c.u64(), c.u64()
    return Statistics(count, chunks, start, end, c.u16_u64_map())


def _parse_metadata(c: _Cursor) -> Metadata:
    return Metadata(c.string(), c.string_map())


def _parse_message(buf, pos: int, end: int) -> Message:
    if end - pos < _MESSAGE.size:
        raise Damaged('message record too short')
    cid, seq, log, pub = _MESSAGE.unpack_from(buf, pos)
    return Message(cid, seq, log, pub, bytes(buf[pos + _MESSAGE.size:end]))


@dataclass
class ChunkRef:
    """Where one chunk record is and what its header says."""

    offset: int              # of the record (its opcode byte)
    length: int              # of the whole record, opcode and length field included
    start_ns: int
    end_ns: int
    compression: str
    uncompressed_size: int
    crc: int
    data_start: int          # offset of the (compressed) records
    data_len: int


@dataclass
class Layout:
    """What one file holds, from its summary or from a scan of its data section."""

    header: Header
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkRef] = field(default_factory=list)
    loose_messages: list[Message] = field(default_factory=list)   # outside chunks, file order
    metadata: list[Metadata] = field(default_factory=list)
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    indexed: bool = False      # from a valid summary section
    complete: bool = False     # the footer and the closing magic are there
    why_not_indexed: str = ''
    damage: list[tuple[int, int, str]] = field(default_factory=list)  # (start, end, what)
    end_offset: int = 0        # end of the last record read in order (scan)
    size: int = 0
