"""The linear scan of an MCAP data section, resynchronising on chunks past damage.

Used when a file has no usable summary: records are walked in order; where one does not parse,
the search for the next chunk record whose header and content check out starts just after the
start of the record before (the damage may have begun in its length field).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kin_ros.bag.chunks import ChunkDamaged, _chunk_ref, parse_chunk_content
from kin_ros.bag.records import (
    _HEAD,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_METADATA,
    OP_SCHEMA,
    Damaged,
    Layout,
    _Cursor,
    _parse_channel,
    _parse_message,
    _parse_metadata,
    _parse_schema,
    op_name,
)

if TYPE_CHECKING:
    from kin_ros.bag.mcapfile import McapFile


def _ends_data(mf: McapFile, opcode: int, length: int, stop: int, data_end: int | None) -> bool:
    """Whether a data end (or footer) record here really ends the data section.

    Damage can make any two bytes look like one: it must have its fixed length and be where
    the footer says the data section ends (a footer: just before the closing magic).
    """
    if opcode == OP_FOOTER:
        return length == 20 and stop == mf.size - len(MAGIC)
    return length == 4 and (data_end is None or stop == data_end)

def scan(mf: McapFile, layout: Layout, data_end: int | None = None) -> None:
    """Walk the data section record by record, resynchronising on chunks past damage.

    When a record does not parse, the damage may have begun in the length field of the
    record before it (a length that now points into the middle of later records), so the
    search for the next intact chunk starts just after the start of that record.
    """
    buf, size = mf.buf, mf.size
    pos = mf.header_end
    last = pos - 1          # start of the last record taken (the search restarts after it)
    layout.end_offset = pos
    while pos < size:
        if pos + 9 > size:
            nxt = resync(mf, last + 1)
            if nxt is None:
                layout.damage.append((pos, size, 'the file ends inside a record header'))
                break
            layout.damage.append((pos, nxt, 'unreadable bytes'))
            pos = last = nxt
            continue
        opcode, length = _HEAD.unpack_from(buf, pos)
        stop = pos + 9 + length
        known = 1 <= opcode <= 0x0F or opcode >= 0x80
        problem = ''
        if not known:
            problem = 'unreadable bytes'
        elif stop > size:
            problem = f'the last record ({op_name(opcode)}) is cut off'
        elif opcode in (OP_DATA_END, OP_FOOTER) and _ends_data(mf, opcode, length, stop,
                                                                     data_end):
            layout.end_offset = stop
            break  # the summary section follows: its records repeat what we have
        elif opcode in (OP_DATA_END, OP_FOOTER):
            problem = f'a misplaced {op_name(opcode)} record'
        else:
            try:
                c = _Cursor(buf, pos + 9, stop)
                if opcode == OP_CHUNK:
                    layout.chunks.append(_chunk_ref(buf, pos, size))
                elif opcode == OP_MESSAGE:
                    layout.loose_messages.append(_parse_message(buf, pos + 9, stop))
                elif opcode == OP_SCHEMA:
                    s = _parse_schema(c)
                    layout.schemas.setdefault(s.id, s)
                elif opcode == OP_CHANNEL:
                    ch = _parse_channel(c)
                    layout.channels.setdefault(ch.id, ch)
                elif opcode == OP_METADATA:
                    layout.metadata.append(_parse_metadata(c))
                elif opcode == OP_HEADER:
                    raise Damaged('a second header')
            except Damaged as err:
                problem = f'damaged {op_name(opcode)} record ({err})'
        if problem:
            nxt = resync(mf, last + 1)
            if nxt is not None and nxt <= pos and layout.chunks and (
                    layout.chunks[-1].offset >= nxt):
                nxt = resync(mf, pos + 1)
            layout.damage.append((pos, nxt if nxt is not None else size, problem))
            if nxt is None:
                break
            pos = last = nxt
            continue
        last = pos
        pos = stop
        layout.end_offset = pos

def resync(mf: McapFile, pos: int) -> int | None:
    """Return the offset of the next chunk record at or after ``pos`` that checks out."""
    buf, size = mf.buf, mf.size
    find = buf.find
    while True:
        pos = find(b'\x06', pos)
        if pos < 0 or pos + 9 > size:
            return None
        try:
            ref = _chunk_ref(buf, pos, size)
            with memoryview(buf) as view:
                parse_chunk_content(ref, view[ref.data_start:ref.data_start + ref.data_len],
                                    mf.limits)
            return pos
        except (Damaged, ChunkDamaged):
            pass
        pos += 1
