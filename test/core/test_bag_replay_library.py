"""Replay as a library (kin_ros.bag.replay) and the reader's time range, without rclpy.

A recording with known log times is written by ``BagWriter`` (raw bytes, the schema given, so
no message package is needed) and played by ``Player`` on a virtual wall clock: each publish
is stamped with the virtual time, so the schedule is exact. The reader's range is checked
message for message, and the chunks it decompresses are counted.
"""

import math
from pathlib import Path
import threading
import warnings

import pytest

from kin_ros.bag.mcapfile import McapFile
from kin_ros.bag.progress import StatusLine, record_line, replay_line
from kin_ros.bag.reader import iter_records, summary
from kin_ros.bag.replay import (
    PlaybackClock,
    Player,
    ReplayProgress,
    SelectionError,
    TopicSelection,
    select_topics,
    topics_that_publish,
)
from kin_ros.bag.writer import BagWriter

S = 1_000_000_000
MS = 1_000_000
T0 = 1_700_000_000 * S
#: /a every 100 ms for 2 s; /b every 250 ms; /c only in the last 0.5 s; /latched once at T0.
A = [T0 + i * 100 * MS for i in range(20)]
B = [T0 + i * 250 * MS for i in range(8)]
C = [T0 + 1500 * MS + i * 100 * MS for i in range(5)]
LATCHED = [T0]


def _write(path: Path) -> Path:
    """Write the recording: one chunk per 500 ms of messages (4 chunks, zstd)."""
    stream = sorted([(t, '/a') for t in A] + [(t, '/b') for t in B] + [(t, '/c') for t in C]
                    + [(t, '/latched') for t in LATCHED])
    with BagWriter(path, compression='zstd') as w:
        for topic in ('/a', '/b', '/c', '/latched'):
            w.add_topic(topic, 'std_msgs/msg/String', schema_name='std_msgs/msg/String',
                        schema_encoding='ros2msg', schema_data=b'string data\n')
        chunk = 0
        for t, topic in stream:
            if (t - T0) // (500 * MS) > chunk:
                w.flush()
                chunk = (t - T0) // (500 * MS)
            w.write(topic, f'{topic}@{t - T0}'.encode(), t, t)
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    return _write(tmp_path_factory.mktemp('replay') / 'known.mcap')


def _chunks(path: Path):
    with McapFile(path) as mf:
        layout = mf.layout()
        return [(ref.offset, ref.start_ns, ref.end_ns) for ref in layout.chunks]


@pytest.fixture
def chunk_reads(monkeypatch):
    """Collect the offsets of the chunks decompressed (``McapFile.chunk_records`` calls)."""
    seen = []
    original = McapFile.chunk_records

    def counting(self, ref):
        seen.append(ref.offset)
        return original(self, ref)
    monkeypatch.setattr(McapFile, 'chunk_records', counting)
    return seen


def _times(path, topics=None, **kwargs):
    return [(topic, t) for topic, _, t, *_ in iter_records(path, topics, raw=True, **kwargs)]


# -- the reader's range ------------------------------------------------------------------------
def test_the_file_has_four_chunks_of_half_a_second(bag):
    chunks = _chunks(bag)
    assert [(start - T0, end - T0) for _, start, end in chunks] == [
        (0, 400 * MS), (500 * MS, 900 * MS), (1000 * MS, 1400 * MS), (1500 * MS, 1900 * MS)]


def test_range_is_start_inclusive_end_exclusive_and_skips_chunks_outside(bag, chunk_reads):
    everything = _times(bag)
    assert len(everything) == 20 + 8 + 5 + 1
    chunk_reads.clear()
    lo, hi = T0 + 1000 * MS, T0 + 1500 * MS    # both exactly on messages of /a, /b, /c
    got = _times(bag, start_ns=lo, end_ns=hi)
    assert got == [(topic, t) for topic, t in everything if lo <= t < hi]
    assert ('/a', lo) in got and ('/c', hi) not in got and ('/a', hi) not in got
    # Only the third chunk ([1.0, 1.4] s) holds messages of [1.0, 1.5) s: the others,
    # entirely outside, are not decompressed.
    assert chunk_reads == [_chunks(bag)[2][0]]


def test_range_cutting_through_chunks_reads_only_those_it_touches(bag, chunk_reads):
    lo, hi = T0 + 350 * MS, T0 + 1050 * MS
    got = _times(bag, ['/a', '/b'], start_ns=lo, end_ns=hi)
    assert got == sorted([('/a', t) for t in A if lo <= t < hi]
                         + [('/b', t) for t in B if lo <= t < hi], key=lambda x: (x[1], x[0]))
    assert chunk_reads == [offset for offset, *_ in _chunks(bag)[:3]]
    chunk_reads.clear()
    assert _times(bag, start_ns=T0 + 5 * S) == [] and chunk_reads == []
    assert _times(bag, start_ns=T0 + S, end_ns=T0 + S) == [] and chunk_reads == []
    assert _times(bag, end_ns=T0 + 1) == [('/a', T0), ('/b', T0), ('/latched', T0)]
    with pytest.raises(ValueError, match='after end_ns'):
        _times(bag, start_ns=T0 + 2, end_ns=T0 + 1)


def test_a_topic_set_skips_chunks_that_hold_none_of_its_topics(bag, chunk_reads):
    assert _times(bag, ['/c']) == [('/c', t) for t in C]
    assert chunk_reads == [_chunks(bag)[3][0]]   # /c is only in the last chunk
    chunk_reads.clear()
    assert _times(bag, ['/latched', '/c'], end_ns=T0 + 1600 * MS) == [
        ('/latched', T0), ('/c', C[0])]
    assert chunk_reads == [_chunks(bag)[0][0], _chunks(bag)[3][0]]


def test_a_file_without_its_summary_reads_every_chunk_and_still_cuts_the_range(
        bag, tmp_path, chunk_reads):
    cut = tmp_path / 'cut.mcap'
    with McapFile(bag) as mf:
        summary_start = mf._footer()[0]
    cut.write_bytes(bag.read_bytes()[:summary_start + 10])   # the recorder died there
    lo, hi = T0 + 1000 * MS, T0 + 1500 * MS
    expected = [(topic, t) for topic, t in _times(bag) if lo <= t < hi]
    chunk_reads.clear()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        got = _times(cut, start_ns=lo, end_ns=hi)
    assert got == expected
    # Scanned, every chunk is read (a chunk left out could hold the only channel record).
    assert len(chunk_reads) == 4


# -- the player --------------------------------------------------------------------------------
class VirtualWall:
    """A wall clock (s) that moves only when the player sleeps or waits."""

    def __init__(self):
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        if s > 0:   # time passes, if only by one step of the float (as it does for real)
            self.t = max(self.t + s, math.nextafter(self.t, math.inf))

    def wait(self, _condition, s: float) -> None:
        self.sleep(s)


def _play(bag, topics, *, rate=1.0, start_offset_s=0.0, loop=False, latched=(),
          until=None, paused=False):
    """Play ``topics`` of ``bag``; return [(topic, log time - T0 in ms, wall time s)]."""
    wall = VirtualWall()
    clock = PlaybackClock(T0, start_offset_s=start_offset_s, rate=rate, paused=paused,
                          now=wall.now, sleep=wall.sleep, wait=wall.wait)
    stop = threading.Event()
    out = []

    def publisher(topic):
        def publish(data: bytes):
            name, _, at = data.decode().partition('@')
            assert name == topic
            out.append((topic, int(at) // MS, wall.t))
            if until is not None and len(out) >= until:
                stop.set()
        return publish
    player = Player(str(bag), {t: publisher(t) for t in topics}, clock, latched=latched,
                    loop=loop)
    count = player.run(stop)
    assert count == len([o for o in out if o[1] * MS + T0 >= clock.start_ns])
    return out


def test_rate_two_publishes_at_half_the_recorded_spacing(bag):
    out = _play(bag, ['/a', '/b'], rate=2.0)
    expected = sorted([('/a', (t - T0) // MS) for t in A] + [('/b', (t - T0) // MS) for t in B],
                      key=lambda x: (x[1], x[0]))
    assert [(topic, ms) for topic, ms, _ in out] == expected
    # The first message anchors the clock (wall 0); each goes out at its log time / 2.
    assert [wall for *_, wall in out] == pytest.approx([ms / 1000 / 2 for _, ms in expected],
                                                       abs=1e-9)


def test_start_offset_plays_latched_topics_first_then_times_from_the_offset(bag, chunk_reads):
    out = _play(bag, ['/a', '/latched'], start_offset_s=1.2, latched={'/latched'})
    # The latched message before the offset goes out at once, before timing starts; /a
    # messages before 1.2 s are never published.
    assert out[0] == ('/latched', 0, 0.0)
    assert [(topic, ms) for topic, ms, _ in out[1:]] == [('/a', ms) for ms in range(1200, 2000,
                                                                                   100)]
    assert [wall for *_, wall in out[1:]] == pytest.approx(
        [(ms - 1200) / 1000 for ms in range(1200, 2000, 100)], abs=1e-9)
    # Chunks: the first (the latched message), then those from 1.2 s on, not [0.5, 0.9] s.
    offsets = [offset for offset, *_ in _chunks(bag)]
    assert chunk_reads == [offsets[0], offsets[2], offsets[3]]


def test_loop_starts_over_at_the_offset_with_the_same_timing(bag):
    one_pass = list(range(1500, 2000, 100))
    out = _play(bag, ['/c'], start_offset_s=1.5, loop=True, until=3 * len(one_pass))
    assert [ms for _, ms, _ in out] == one_pass * 3
    walls = [wall for *_, wall in out]
    for k in range(3):
        pass_walls = walls[k * 5:(k + 1) * 5]
        assert [w - pass_walls[0] for w in pass_walls] == pytest.approx(
            [(ms - 1500) / 1000 for ms in one_pass], abs=1e-9)


def test_rate_zero_publishes_everything_in_order_at_once(bag):
    out = _play(bag, ['/a', '/b', '/c', '/latched'], rate=0.0)
    assert [ms for _, ms, _ in out] == sorted(ms for _, ms, _ in out) and len(out) == 34
    assert {wall for *_, wall in out} == {0.0}


def test_a_topic_the_player_is_not_given_is_never_read(bag, chunk_reads):
    assert [(t, ms) for t, ms, _ in _play(bag, ['/c'])] == [('/c', (t - T0) // MS) for t in C]
    assert chunk_reads == [_chunks(bag)[3][0]]


def test_topics_that_publish_after_the_offset(bag):
    info = summary(bag)
    names = ['/a', '/b', '/c', '/latched']
    assert topics_that_publish(info.topics, names, set(), T0 + 1800 * MS) == ['/a', '/c']
    assert topics_that_publish(info.topics, names, {'/latched'}, T0 + 1800 * MS) == [
        '/a', '/c', '/latched']
    assert topics_that_publish(info.topics, names, set(), T0) == names


# -- topic selection ---------------------------------------------------------------------------
RECORDED = ['/a', '/b', '/c', '/latched', 'relative']


@pytest.mark.parametrize('selection, wanted, remap', [
    (TopicSelection(), None, {}),
    (TopicSelection(topics=('a', '/relative')), {'/a', 'relative'}, {}),
    (TopicSelection(regex='^/[ab]$'), {'/a', '/b'}, {}),
    (TopicSelection(topics=('/c',), regex='^/a$'), {'/a', '/c'}, {}),
    (TopicSelection(exclude_regex='^/[abc]$'), {'/latched', 'relative'}, {}),
    (TopicSelection(topics=('/a', '/b'), exclude_topics=('b', '/nope')), {'/a'}, {}),
    (TopicSelection(remap={'a': '/x', 'relative': '/y'}), None, {'/a': '/x', 'relative': '/y'}),
])
def test_topic_selection_follows_ros2_bag_play(selection, wanted, remap):
    assert select_topics(selection, RECORDED) == (wanted, remap)


def test_names_that_match_nothing_are_one_error_listing_the_topics():
    with pytest.raises(SelectionError) as err:
        select_topics(TopicSelection(topics=('/a', '/zz'), remap={'/q': '/r'}), RECORDED,
                      'run.mcap')
    assert str(err.value) == ('--topics /zz, --remap /q:=/r: no such topic in run.mcap (its '
                              'topics: /a, /b, /c, /latched, relative)')


# -- the one status line -----------------------------------------------------------------------
class Stream:
    def __init__(self, tty: bool):
        self.text = ''
        self._tty = tty

    def isatty(self) -> bool:
        return self._tty

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


def test_status_line_rewrites_in_place_on_a_terminal_and_appends_in_a_log():
    now = [0.0]
    tty = StatusLine(Stream(True), now=lambda: now[0])
    assert tty.period_s == 0.2
    assert tty.show('one') and not tty.show('two')      # within 0.2 s: not drawn
    now[0] = 0.25
    assert tty.show('three') and tty.show('four', force=True)
    tty.end()
    tty.end()
    assert tty.stream.text == '\r\x1b[2Kone\r\x1b[2Kthree\r\x1b[2Kfour\n'
    log = StatusLine(Stream(False), now=lambda: now[0])
    assert log.period_s == 1.0
    assert log.show('one') and not log.show('two')
    now[0] = 1.25
    assert log.show('three')
    log.end()
    assert log.stream.text == 'one\nthree\n'


def test_replay_and_record_lines():
    assert replay_line(S, 2 * S, 2.0, 42, False) == (
        f'[{"#" * 15}{"-" * 15}]    1.00 / 2.00 s  x2.00  42 msgs  playing')
    assert replay_line(-5, 0, 1.0, 0, True) == (
        f'[{"-" * 30}]    0.00 / 0.00 s  x1.00  0 msgs  paused')
    assert replay_line(9 * S, 2 * S, 0.5, 1, False).startswith(f'[{"#" * 30}]    2.00 / 2.00 s')
    assert record_line(2.04, {'/odom': (40, 3200), '/a': (1, 100)}) == (
        '    2.0 s | /a 1 msgs 100 B | /odom 40 msgs 3.1 KiB | total 3.2 KiB')


def test_replay_progress_draws_at_once_when_paused_or_resumed():
    now = [0.0]
    stream = Stream(False)
    clock = PlaybackClock(T0, now=lambda: now[0])
    progress = ReplayProgress(clock, T0, 2 * S, StatusLine(stream, now=lambda: now[0]))
    progress.update(0)
    progress.update(1)                 # throttled
    clock.set_paused(True)
    progress.update(1)                 # paused: drawn at once
    assert stream.text.splitlines() == [
        f'[{"-" * 30}]    0.00 / 2.00 s  x1.00  0 msgs  playing',
        f'[{"-" * 30}]    0.00 / 2.00 s  x1.00  1 msgs  paused']
