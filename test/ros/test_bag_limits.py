"""Bounded reading of ordinary files: message indexes checked, the ordering cap, --max-chunk-mb.

Files are written in the test (``BagWriter``, or byte by byte with ``bombs.py``).
"""

from __future__ import annotations

import struct
import warnings

import bombs
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from kin_ros.bag import BagWarning, BagWriter, read_messages, summary
from kin_ros.bag.mcapfile import McapFile, ReadLimits
from kin_ros.cli import format_info
from kin_ros.cli import main as cli_main

S = 1_000_000_000
MIB = 1 << 20


@pytest.fixture
def run(tmp_path):
    """3 s of /a at 20 Hz and /b at 10 Hz, one chunk per second."""
    path = tmp_path / 'run.mcap'
    with BagWriter(path, compression='zstd') as w:
        w.add_topic('/a', 'std_msgs/msg/String')
        w.add_topic('/b', 'std_msgs/msg/String')
        for i in range(60):
            t = S + i * 50_000_000
            w.write('/a', serialize_message(String(data=f'a{i}')), t, t)
            if i % 2:
                w.write('/b', serialize_message(String(data=f'b{i}')), t, t)
            if i % 20 == 19:
                w.flush()
    return path


def _index_offset(path, chunk: int, topic: str) -> int:
    with McapFile(path) as mf:
        layout = mf.layout()
        cid = next(c.id for c in layout.channels.values() if c.topic == topic)
        return layout.chunk_indexes[chunk].message_index_offsets[cid]


def test_damaged_message_index_is_reported_and_rates_stay_right(run):
    before = summary(run).topics
    assert before['/a'].rate_hz == pytest.approx(60 / 2.95, rel=1e-6)   # 60 over 2.95 s
    at = _index_offset(run, 2, '/a')   # the last chunk's: it sets /a's last time
    data = bytearray(run.read_bytes())
    data[at + 9 + 6:at + 9 + 6 + 64] = b'\xff' * 64    # entries (time, offset) of the index
    run.write_bytes(bytes(data))
    for verify in (False, True):
        s = summary(run, verify=verify)
        assert s.topics['/a'].count == 60 and s.topics['/b'].count == 30
        assert s.topics['/a'].rate_hz == pytest.approx(60 / 2.95, rel=1e-6), verify
        assert s.topics['/b'].rate_hz == pytest.approx(before['/b'].rate_hz, rel=1e-6)
        assert not s.complete
        assert any('message index of the chunk at byte' in p and 'damaged' in p
                   for p in s.problems), s.problems
        text = format_info(str(run), verify=verify)
        assert 'State:' in text and 'Rate: 20.34 Hz' in text, text


def test_a_plausible_but_wrong_message_index_is_found_by_verify(run):
    at = _index_offset(run, 1, '/b')
    data = bytearray(run.read_bytes())
    entry = at + 9 + 6      # first (time, offset) entry: a time still inside the chunk
    t, offset = struct.unpack_from('<QQ', data, entry)
    struct.pack_into('<QQ', data, entry, t + 1, offset)
    run.write_bytes(bytes(data))
    assert summary(run).complete     # nothing out of range: only reading the chunk can tell
    s = summary(run, verify=True)
    assert not s.complete and any('message index' in p for p in s.problems), s.problems


def test_overlapping_chunks_merge_by_time_until_the_cap(tmp_path):
    path = tmp_path / 'overlap.mcap'
    texts = [b'x' * 1000] * 50
    bombs.write_mcap(path, [bombs.good_chunk(0, texts), bombs.good_chunk(500_000, texts),
                            bombs.good_chunk(10 * S, texts[:2])])
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        times = [t for _, _, t in read_messages(path)]
    assert len(times) == 102 and times == sorted(times)
    small = ReadLimits(max_pending_bytes=60_000)   # less than one chunk's messages
    with pytest.warns(BagWarning, match='overlap in time would hold more than 60000 bytes'):
        times = [t for _, _, t in read_messages(path, limits=small)]
    assert len(times) == 102 and times != sorted(times)


def test_max_chunk_mb_raises_the_limit(tmp_path, capsys):
    path = tmp_path / 'big.mcap'
    bombs.write_mcap(path, [bombs.good_chunk(0, [b'a']),
                            bombs.many_messages_chunk(5, MIB, S, 2 * S)])
    with pytest.warns(BagWarning, match=r'over the limit of 3145728 \(3 MiB'):
        assert len(list(read_messages(path, limits=ReadLimits.with_chunk_mb(3)))) == 1
    assert len(list(read_messages(path))) == 6
    assert cli_main(['bag', 'info', '--max-chunk-mb', '3', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'State:' in out and 'over the limit of 3145728' in out, out
    assert cli_main(['bag', 'info', '--max-chunk-mb', '-1', str(path)]) == 1
    assert 'positive number of MiB' in capsys.readouterr().err
