"""MCAP chunk records: the header of one, its decompression and its records, under limits.

A chunk whose stated decompressed size is over ``ReadLimits.max_chunk_bytes`` is refused
before anything is decompressed; a zstd frame without a content size is read into one buffer
of the stated size and no further. A chunk that fails a check (size, CRC when not 0, a record
inside) is lost whole (``ChunkDamaged``), never returned in part.
"""

from __future__ import annotations

from dataclasses import dataclass
import zlib

from kin_ros.bag.errors import BagError
from kin_ros.bag.records import (
    _HEAD,
    _MESSAGE,
    OP_CHANNEL,
    OP_CHUNK,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_SCHEMA,
    ChunkRef,
    Damaged,
    Message,
    _Cursor,
    _parse_channel,
    _parse_schema,
    op_name,
)

_MAX_CHUNK = 1 << 40  # a chunk header stating more than 1 TiB is damage, not a big chunk
MIB = 1 << 20


@dataclass(frozen=True)
class ReadLimits:
    """Memory bounds of reading one recording (bytes), whatever its files claim.

    ``max_chunk_bytes``: the largest decompressed chunk read (256 MiB; ``--max-chunk-mb``);
    ``max_ratio``: a file's chunks decompress to at most ``max_chunk_bytes`` + ``max_ratio`` x
    its size in all; ``max_pending_bytes``: messages held back to merge chunks that overlap in
    time (past it the rest of the file is read in file order, with one warning).
    """

    max_chunk_bytes: int = 256 * MIB
    max_ratio: int = 1000
    max_pending_bytes: int = 64 * MIB

    @classmethod
    def with_chunk_mb(cls, max_chunk_mb: float | None) -> ReadLimits:
        """Return the default limits with ``max_chunk_mb`` MiB chunks (None: 256)."""
        if max_chunk_mb is None:
            return cls()
        if not (max_chunk_mb > 0 and max_chunk_mb * MIB < _MAX_CHUNK):
            raise BagError(f'max chunk size {max_chunk_mb} MiB: give a positive number of MiB')
        return cls(max_chunk_bytes=int(max_chunk_mb * MIB))

    def over(self, ref: ChunkRef) -> str:
        """Return why ``ref`` is over the chunk limit, '' when it is not."""
        if ref.uncompressed_size <= self.max_chunk_bytes:
            return ''
        return (f'it claims {ref.uncompressed_size} bytes decompressed, over the limit of '
                f'{self.max_chunk_bytes} ({self.max_chunk_bytes // MIB} MiB; kin_ros bag '
                f'info/recover --max-chunk-mb read larger ones)')


DEFAULT_LIMITS = ReadLimits()


class ChunkDamaged(Exception):
    """One chunk cannot be read: ``reason`` says why (CRC, decompression, a record)."""



# -- chunks --
def _chunk_ref(buf, offset: int, size: int) -> ChunkRef:
    """Parse the chunk record header at ``offset``; ``Damaged`` unless it is plausible."""
    if offset + _HEAD.size > size:
        raise Damaged('chunk record cut off')
    opcode, length = _HEAD.unpack_from(buf, offset)
    if opcode != OP_CHUNK:
        raise Damaged('not a chunk record')
    end = offset + _HEAD.size + length
    if end > size:
        raise Damaged('chunk record cut off')
    c = _Cursor(buf, offset + _HEAD.size, end)
    start_ns, end_ns, usize, crc = (c.u64(), c.u64(), c.u64(), c.u32())
    compression = c.string()
    if compression not in ('', 'zstd', 'lz4'):
        raise Damaged(f'unknown chunk compression {compression[:20]!r}')
    data_len = c.u64()
    if c.pos + data_len != end or start_ns > end_ns or usize > _MAX_CHUNK:
        raise Damaged('chunk header is inconsistent')
    if compression == '' and data_len != usize:
        raise Damaged('chunk sizes disagree')
    return ChunkRef(offset, end - offset, start_ns, end_ns, compression, usize, crc, c.pos,
                    data_len)


def _decompress(ref: ChunkRef, data) -> bytes | bytearray:
    if ref.compression == '':
        return data
    # The output is never larger than the chunk's stated size (checked against the limits
    # before): a frame that holds more is damage, found after one byte past that size.
    limit = ref.uncompressed_size + 1
    try:
        if ref.compression == 'zstd':
            import zstandard
            size = zstandard.frame_content_size(data)
            if size == ref.uncompressed_size:  # the frame and the chunk agree: one allocation
                return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
            if size >= 0:
                raise ChunkDamaged(f'the zstd frame holds {size} bytes, the chunk says '
                                   f'{ref.uncompressed_size}')
            # No content size in the frame: stream into one buffer of the stated size.
            out = bytearray(limit)
            view = memoryview(out)
            reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True)
            got = 0
            while got < limit:
                n = reader.readinto(view[got:])
                if not n:
                    break
                got += n
            view.release()
            del out[got:]
        else:
            import lz4.frame
            out = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=limit)
    except ChunkDamaged:
        raise
    except Exception as err:  # noqa: BLE001 - zstandard and lz4 raise their own types
        raise ChunkDamaged(f'{ref.compression} data do not decompress '
                           f'({str(err).splitlines()[0] if str(err) else type(err).__name__})'
                           ) from None
    return out


def parse_chunk_content(ref: ChunkRef, raw, limits: ReadLimits = DEFAULT_LIMITS) -> list:
    """Return the records (Schema, Channel, Message) of a chunk's compressed bytes.

    ``raw`` is any buffer (a memoryview of the map); the messages' data are views of the
    decompressed chunk (copies when the chunk is not compressed: ``raw`` is then released).
    ``ChunkDamaged`` when the chunk is over ``limits``, the data do not decompress to the
    stated size, the CRC (when not 0) does not match, or a record inside does not parse.
    """
    over = limits.over(ref)
    if over:
        raise ChunkDamaged(over)
    data = memoryview(_decompress(ref, raw))
    # Messages are views of the decompressed chunk (no copy); of the map (no compression)
    # they are copied, so the map can be closed.
    copy = ref.compression == ''
    if len(data) != ref.uncompressed_size:
        raise ChunkDamaged(f'decompresses to {len(data)} bytes, not {ref.uncompressed_size}')
    if ref.crc and zlib.crc32(data) != ref.crc:
        raise ChunkDamaged('CRC mismatch')
    out = []
    pos, end = 0, len(data)
    head = _HEAD
    mstruct = _MESSAGE
    try:
        while pos < end:
            if pos + 9 > end:
                raise Damaged('record header cut off')
            opcode, length = head.unpack_from(data, pos)
            body = pos + 9
            stop = body + length
            if stop > end:
                raise Damaged(f'{op_name(opcode)} record overruns the chunk')
            if opcode == OP_MESSAGE:
                if length < mstruct.size:
                    raise Damaged('message record too short')
                cid, seq, log, pub = mstruct.unpack_from(data, body)
                payload = data[body + mstruct.size:stop]
                out.append(Message(cid, seq, log, pub, bytes(payload) if copy else payload))
            elif opcode == OP_SCHEMA:
                out.append(_parse_schema(_Cursor(data, body, stop)))
            elif opcode == OP_CHANNEL:
                out.append(_parse_channel(_Cursor(data, body, stop)))
            elif opcode in (OP_HEADER, OP_FOOTER, OP_CHUNK) or opcode == 0 or opcode > 0x0F:
                if opcode < 0x80:  # 0x80 and up are reserved for user records: skip them
                    raise Damaged(f'{op_name(opcode)} record inside a chunk')
            pos = stop
    except Damaged as err:
        raise ChunkDamaged(str(err)) from None
    finally:
        if copy:
            data.release()
    return out
