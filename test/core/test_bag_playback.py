"""The playback clock (kin_ros.bag.replay.clock): analytic timing on a hand-driven wall clock."""

import threading

import pytest

from kin_ros.bag.replay.clock import PlaybackClock

S = 1_000_000_000  # ns per s
T0 = 1_700_000_000 * S  # a recording's first log time


class Wall:
    """A wall clock (s) that moves only when told."""

    def __init__(self, t: float = 100.0):
        self.t = t

    def __call__(self) -> float:
        return self.t


def clock(wall: Wall, **kwargs) -> PlaybackClock:
    return PlaybackClock(T0, now=wall, sleep=lambda s: pytest.fail('no sleep expected'),
                         **kwargs)


def schedule(c: PlaybackClock, wall: Wall, log_times: list[int]) -> list[float]:
    """Play ``log_times`` on time; return the wall time at which each went out."""
    out = []
    for log_ns in log_times:
        left = c.due_in(log_ns)
        assert left is not None
        wall.t += max(0.0, left)
        assert c.due_in(log_ns) == pytest.approx(0.0, abs=1e-9)
        c.played(log_ns)
        out.append(wall.t)
    return out


def gaps(times: list[float]) -> list[float]:
    return [b - a for a, b in zip(times, times[1:])]


LOG = [T0, T0 + S // 2, T0 + 2 * S, T0 + 2 * S + S // 10, T0 + 5 * S]


@pytest.mark.parametrize('rate', [0.5, 1.0, 2.0, 4.0])
def test_rate_divides_every_gap(rate):
    wall = Wall()
    c = clock(wall, rate=rate)
    times = schedule(c, wall, LOG)
    recorded = [(b - a) / S for a, b in zip(LOG, LOG[1:])]
    assert gaps(times) == pytest.approx([g / rate for g in recorded], abs=1e-9)
    # The first message is due when it first asks: the anchor's wall time is taken then.
    assert times[0] == pytest.approx(100.0)


def test_rate_two_halves_the_gaps_and_maps_recorded_to_wall_time():
    wall = Wall(10.0)
    c = clock(wall, rate=2.0)
    assert c.due_in(T0 + 3 * S) == pytest.approx(1.5)
    assert c.wall_time(T0 + 3 * S) == pytest.approx(11.5)
    wall.t = 11.0  # one wall second: two recorded seconds
    assert c.now_ns() == T0 + 2 * S
    assert c.due_in(T0 + 3 * S) == pytest.approx(0.5)


def test_pause_holds_the_recording_time_and_resume_continues_the_gap():
    wall = Wall()
    c = clock(wall)
    assert c.due_in(T0 + 4 * S) == pytest.approx(4.0)   # anchored at wall 100 s
    wall.t += 1.0
    c.set_paused(True)
    assert c.paused and c.due_in(T0 + 4 * S) is None and c.wall_time(T0 + 4 * S) is None
    held = c.now_ns()
    assert held == T0 + 1 * S
    wall.t += 60.0                                        # a minute paused
    assert c.now_ns() == held
    c.set_paused(False)
    assert c.now_ns() == held
    assert c.due_in(T0 + 4 * S) == pytest.approx(3.0)    # the rest of the gap, not all of it
    wall.t += 3.0
    assert c.due_in(T0 + 4 * S) == pytest.approx(0.0)
    c.toggle_pause()
    assert c.paused
    c.toggle_pause()
    assert not c.paused


def test_rate_change_mid_gap_keeps_the_clock_continuous():
    wall = Wall()
    c = clock(wall)
    assert c.due_in(T0 + 4 * S) == pytest.approx(4.0)
    wall.t += 2.0                                         # 2 recorded s at rate 1
    c.set_rate(4.0)
    assert c.now_ns() == T0 + 2 * S
    assert c.due_in(T0 + 4 * S) == pytest.approx(0.5)    # the last 2 recorded s at rate 4
    wall.t += 0.25
    assert c.now_ns() == T0 + 3 * S


def test_rate_zero_plays_at_once_and_the_clock_follows_the_messages():
    wall = Wall()
    c = clock(wall, rate=0.0)
    assert c.unthrottled
    for log_ns in LOG:
        assert c.due_in(log_ns) == 0.0
        c.played(log_ns)
    assert c.now_ns() == LOG[-1] and c.played_ns == LOG[-1]
    c.set_rate(1.0)                                       # timing resumes from there
    assert c.due_in(LOG[-1] + S) == pytest.approx(1.0)


def test_start_offset_skips_the_first_seconds_and_times_from_the_offset():
    wall = Wall()
    c = clock(wall, start_offset_s=2.0)
    assert c.start_ns == T0 + 2 * S
    assert [c.is_before_start(t) for t in LOG] == [True, True, False, False, False]
    played = [t for t in LOG if not c.is_before_start(t)]
    times = schedule(c, wall, played)
    # The first message after the offset is due at once (it lies at the offset), the next
    # 0.1 s and then 2.9 s later.
    assert times[0] == pytest.approx(100.0)
    assert gaps(times) == pytest.approx([0.1, 2.9], abs=1e-9)
    late = PlaybackClock(T0, start_offset_s=1.5, now=Wall(0.0))
    assert late.due_in(T0 + 2 * S) == pytest.approx(0.5)


def test_loop_wraps_to_the_offset_with_the_same_timing_each_pass():
    wall = Wall()
    c = clock(wall, rate=2.0, start_offset_s=0.5)
    played = [t for t in LOG if not c.is_before_start(t)]
    first = schedule(c, wall, played)
    wall.t += 7.0                                         # the player reads the file again
    c.restart()
    assert c.now_ns() == c.start_ns == T0 + S // 2
    second = schedule(c, wall, played)
    assert gaps(second) == pytest.approx(gaps(first), abs=1e-9)
    assert second[0] == pytest.approx(first[-1] + 7.0)   # anchored when it first asks


def test_wait_until_returns_at_once_when_due_and_false_when_stopped():
    wall = Wall()
    c = clock(wall)
    stop = threading.Event()
    assert c.wait_until(T0, stop) is True and c.played_ns == T0
    stop.set()
    assert c.wait_until(T0 + 10 * S, stop) is False and c.played_ns == T0


def test_a_wait_across_a_long_gap_ends_soon_after_a_stop_from_another_thread():
    # A stop event (another thread's, or replay's Ctrl-C) wakes no condition: a wait for a
    # message 60 s ahead must look at it again within 0.1 s, not sleep out the gap.
    wall = Wall()
    stop = threading.Event()
    sleeps = []

    def wait(condition, seconds):
        sleeps.append(seconds)
        wall.t += seconds
        if wall.t >= 100.5:
            stop.set()
    c = PlaybackClock(T0, now=wall, sleep=lambda s: pytest.fail('no sleep expected'), wait=wait)
    assert c.wait_until(T0, stop) is True
    assert c.wait_until(T0 + 60 * S, stop) is False and c.played_ns == T0
    assert max(sleeps) <= 0.1 and 100.5 <= wall.t <= 100.6, (max(sleeps), wall.t)


def test_a_paused_wait_runs_the_idle_hook_until_stopped():
    wall = Wall()
    c = clock(wall, paused=True)
    stop = threading.Event()
    calls = []

    def idle():
        calls.append(wall.t)
        if len(calls) == 3:
            stop.set()
    assert c.wait_until(T0, stop, idle) is False
    assert len(calls) == 3 and c.played_ns == T0


def test_a_paused_wait_plays_once_resumed_from_another_thread():
    wall = Wall()
    c = clock(wall, paused=True)
    stop = threading.Event()
    assert c.wait_until(T0, stop, idle=lambda: c.set_paused(False)) is True


@pytest.mark.parametrize('bad', [-1.0, float('nan'), float('inf')])
def test_bad_rates_and_offsets_are_refused(bad):
    with pytest.raises(ValueError, match='rate'):
        PlaybackClock(T0, rate=bad)
    with pytest.raises(ValueError, match='rate'):
        PlaybackClock(T0).set_rate(bad)
    with pytest.raises(ValueError, match='offset'):
        PlaybackClock(T0, start_offset_s=bad if bad != float('inf') else -bad)
