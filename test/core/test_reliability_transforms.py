"""Reliability of the transform core: bad input, 10,000 frames, threads, a long stamped run.

Every refused insert must leave the buffer exactly as a buffer that never saw it; extreme but
finite numbers must give valid rotations or a clear refusal, never a zero quaternion or an
exception; lookups under concurrent inserts must equal the analytic motion. The figures of each
run (what was tried, how much, what was lost) are appended as JSON lines to the file named by
``KIN_ROS_RELIABILITY_LOG`` when it is set (``bench/reliability.py`` prints them as a table).
"""

import math
import os
import random
import threading
import time
import tracemalloc

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kin_ros.geometry import GeometryError, Quaternion, Transform
from kin_ros.tree import ExtrapolationException, TransformBuffer

from reliability_log import SCALE, S, record

#: Soak durations are multiplied by this (``bench/reliability.py`` runs them shortened).


# ---------------------------------------------------------------------------- geometry edges
@pytest.mark.parametrize('wxyz', [
    (1e308, 1e308, 0.0, 0.0), (-1e200, 0.0, 0.0, 1e200), (1e-300, 0.0, 0.0, 0.0),
    (5e-324, 0.0, 5e-324, 0.0), (1e-200, 1e-200, 1e-200, 1e-200),
])
def test_quaternions_whose_norm_cannot_be_squared_are_refused(wxyz):
    # Squaring these over- or underflows: before, Transform normalised (1e308, 1e308, 0, 0)
    # to the zero quaternion, to_matrix() of it gave the identity, and (1e-300, 0, 0, 0)
    # raised ZeroDivisionError. Now the constructor says why.
    with pytest.raises(GeometryError, match='norm out of range'):
        Quaternion(*wxyz)
    with pytest.raises(GeometryError, match='norm out of range'):
        Quaternion.from_xyzw(*wxyz[1:], wxyz[0])


@pytest.mark.parametrize('scale', [1e-140, 1e-9, 1e9, 1e140])
def test_quaternions_at_the_edges_of_the_range_are_the_same_rotation(scale):
    q = Rotation.from_euler('xyz', [0.3, -0.2, 1.1]).as_quat()  # x y z w
    big = Quaternion(q[3] * scale, q[0] * scale, q[1] * scale, q[2] * scale)
    R = Rotation.from_quat(q).as_matrix()
    np.testing.assert_allclose(big.to_matrix(), R, atol=1e-14)
    np.testing.assert_allclose(Transform(big).matrix()[:3, :3], R, atol=1e-14)
    np.testing.assert_allclose(big.rotate([1.0, 2.0, 3.0]), R @ [1.0, 2.0, 3.0], atol=1e-13)
    u = big.normalized()
    assert abs(u.norm() - 1.0) < 1e-15


def test_extreme_quaternions_through_the_buffer_paths():
    buf = TransformBuffer()
    # The tuple path (what a message listener takes) refuses them with the tf2 code.
    for q in ((1e308, 1e308, 0, 0), (1e-300, 0, 0, 0), (1e200, 0, 0, 0)):
        assert not buf.set_transform_tuple((*q, 0.0, 0.0, 0.0), 'a', 'c', S)
        assert buf.last_rejection.startswith(('TF_DENORMALIZED_QUATERNION', 'TF_NAN_INPUT'))
    assert not buf.has_frame('c')
    # Huge but finite translations are data, not errors: kept and composed exactly.
    assert buf.set_transform_tuple((1.0, 0, 0, 0, 1e300, -1e300, 0.0), 'b', 'd', S)
    assert buf.lookup_transform('b', 'd').translation_xyz == (1e300, -1e300, 0.0)


# ---------------------------------------------------------------------------- stamps
NOW_NS = time.time_ns()


@pytest.mark.parametrize('future_ns', [
    2**63 - 1,                                  # the largest stamp an int64 can hold
    (2**31 - 1) * S + 999_999_999,              # builtin_interfaces/Time's largest (2038)
    NOW_NS + 2 * 365 * 24 * 3600 * S,           # two years ahead of this machine's clock
])
def test_a_stamp_far_in_the_future_is_refused_and_does_not_poison_the_frame(future_ns):
    buf = TransformBuffer(cache_time_ns=10 * S)
    t0 = NOW_NS
    for k in range(5):
        assert buf.set_transform_tuple((1, 0, 0, 0, 0.1 * k, 0, 0), 'odom', 'base_link',
                                       t0 + k * S // 10)
    # One garbage stamp (a corrupted header) ...
    assert not buf.set_transform_tuple((1, 0, 0, 0, 99.0, 0, 0), 'odom', 'base_link',
                                       future_ns)
    assert buf.last_rejection.startswith('TF_FUTURE_DATA')
    # ... must not make every following good sample "old data", nor answer time 0 with it.
    assert buf.set_transform_tuple((1, 0, 0, 0, 0.5, 0, 0), 'odom', 'base_link',
                                   t0 + 5 * S // 10)
    st = buf.lookup_transform('odom', 'base_link')
    assert st.stamp_ns == t0 + 5 * S // 10 and st.translation_xyz == (0.5, 0.0, 0.0)
    # A new frame whose first sample is garbage is not created at all.
    assert not buf.set_transform_tuple((1, 0, 0, 0, 0, 0, 0), 'odom', 'ghost', future_ns)
    assert not buf.has_frame('ghost')


def test_sim_time_far_ahead_of_the_wall_clock_within_the_margin_is_kept():
    # A simulator at speed_factor 1000 runs ahead of the wall clock by 1000x its run time:
    # 10 hours of it (41 days ahead) are still accepted.
    buf = TransformBuffer()
    ahead = NOW_NS + 41 * 24 * 3600 * S
    assert buf.set_transform_tuple((1, 0, 0, 0, 1.0, 0, 0), 'odom', 'base_link', ahead)
    assert buf.lookup_transform('odom', 'base_link').stamp_ns == ahead


def test_stamps_in_the_distant_past_and_zero_are_ordinary_data():
    buf = TransformBuffer(cache_time_ns=10 * S)
    assert buf.set_transform_tuple((1, 0, 0, 0, 1.0, 0, 0), 'odom', 'base_link', 0)
    assert buf.set_transform_tuple((1, 0, 0, 0, 2.0, 0, 0), 'odom', 'base_link', 1)
    assert buf.lookup_transform('odom', 'base_link', 1).translation_xyz == (2.0, 0.0, 0.0)
    # Jumping from 1970 to now prunes the old samples; 1970 is then refused as old data.
    assert buf.set_transform_tuple((1, 0, 0, 0, 3.0, 0, 0), 'odom', 'base_link', NOW_NS)
    assert not buf.set_transform_tuple((1, 0, 0, 0, 4.0, 0, 0), 'odom', 'base_link', 2)
    assert buf.last_rejection.startswith('TF_OLD_DATA')
    assert buf.frame_info('base_link').samples == 1


# ---------------------------------------------------------------------------- bad streams
FRAMES = ('map', 'odom', 'base_link', 'laser', 'cam')
PARENT = {'odom': 'map', 'base_link': 'odom', 'laser': 'base_link', 'cam': 'base_link'}
STATIC = {'laser', 'odom'}


def _good(child: str, k: int, rng: random.Random) -> tuple:
    q = Rotation.random(random_state=rng.randrange(2**32)).as_quat()  # x y z w
    pose = (q[3], q[0], q[1], q[2], rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-1, 1))
    stamp = 0 if child in STATIC else k * S // 20 + rng.choice((0, 0, 0, -S // 7, S // 3))
    return pose, PARENT[child], child, max(stamp, 0), child in STATIC


CORRUPTIONS = (
    'nan', 'inf', '-inf', 'zero_quaternion', 'norm_2', 'norm_0.5', 'empty_child',
    'empty_parent', 'self', 'cycle', 'kind_switch', 'future', 'too_old', 'negative_stamp',
    'float_stamp', 'not_a_string', 'short_pose',
)


def _corrupt(good: tuple, how: str, newest: int) -> tuple:
    pose, parent, child, stamp, static = good
    pose = list(pose)
    if how in ('nan', 'inf', '-inf'):
        pose[hash(child) % 7] = float(how)
    elif how == 'zero_quaternion':
        pose[:4] = [0.0, 0.0, 0.0, 0.0]
    elif how == 'norm_2':
        pose[:4] = [2 * v for v in pose[:4]]
    elif how == 'norm_0.5':
        pose[:4] = [0.5 * v for v in pose[:4]]
    elif how == 'empty_child':
        child = '/' if hash(parent) % 2 else ''
    elif how == 'empty_parent':
        parent = ''
    elif how == 'self':
        parent = '/' + child
    elif how == 'cycle':            # the reverse of an edge the buffer holds
        parent, child = child, parent
    elif how == 'kind_switch':
        static = not static
    elif how == 'future':
        stamp = 2**62
    elif how == 'too_old':
        stamp, static = max(newest - 11 * S, 0) if newest > 11 * S else -5, False
    elif how == 'negative_stamp':
        stamp = -1
    elif how == 'float_stamp':
        stamp = float(stamp) + 0.5
    elif how == 'not_a_string':
        child = 42
    elif how == 'short_pose':
        pose = pose[:6]
    return tuple(pose), parent, child, stamp, static


def _observe(buf: TransformBuffer, times: list[int]) -> list:
    """Everything a user can see: frames, per-frame info, and lookups between all frames."""
    seen = [buf.frames(), {f: buf.frame_info(f) for f in buf.frames()}]
    for target in FRAMES:
        for source in FRAMES:
            for t in times:
                try:
                    seen.append(buf.lookup_transform(target, source, t).as_tuple())
                except Exception as exc:  # noqa: BLE001 - the error text is observed too
                    seen.append(f'{type(exc).__name__}: {exc}')
    return seen


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1),
       bad=st.lists(st.sampled_from(CORRUPTIONS), min_size=1, max_size=40))
def test_bad_inserts_leave_the_buffer_as_if_they_never_happened(seed, bad):
    """Feed good and corrupted transforms to one buffer and only the good ones to another."""
    rng = random.Random(seed)
    seen_by_all, reference = TransformBuffer(10 * S), TransformBuffer(10 * S)
    newest, k = 0, 0
    for how in bad:
        for _ in range(rng.randrange(1, 4)):
            k += 1
            good = _good(rng.choice(list(PARENT)), k, rng)
            assert seen_by_all.set_transform_tuple(*good) == reference.set_transform_tuple(*good)
            newest = max(newest, good[3])
        assert not seen_by_all.set_transform_tuple(*_corrupt(good, how, newest)), how
    times = [0, newest, max(newest - S // 3, 0), newest + 1]
    assert _observe(seen_by_all, times) == _observe(reference, times)
    assert sum(seen_by_all.rejection_counts.values()) >= len(bad)


def test_out_of_order_and_duplicate_stamps_keep_one_sorted_sample_per_stamp():
    buf = TransformBuffer(10 * S)
    stamps = [5, 1, 3, 3, 2, 5, 4, 1, 3]
    for i, s in enumerate(stamps):
        assert buf.set_transform_tuple((1, 0, 0, 0, float(i), 0, 0), 'odom', 'base', s * S)
    info = buf.frame_info('base')
    assert info.samples == 5 and info.oldest_stamp_ns == S and info.latest_stamp_ns == 5 * S
    # The last write per stamp wins (tf2 keeps duplicates; here the same stamp replaces).
    last = {s: float(i) for i, s in enumerate(stamps)}
    for s, x in last.items():
        assert buf.lookup_transform('odom', 'base', s * S).translation_xyz[0] == x
    # Between stamps the interpolation uses the neighbours' final values.
    mid = buf.lookup_transform('odom', 'base', 3 * S + S // 2).translation_xyz[0]
    assert mid == pytest.approx(0.5 * (last[3] + last[4]))


# ---------------------------------------------------------------------------- 10,000 frames
def test_ten_thousand_distinct_frames_static_tree_and_dynamic_star():
    n = 10_000
    rng = np.random.default_rng(9)
    rots = Rotation.random(n, random_state=rng)
    trans = rng.uniform(-1, 1, (n, 3))
    buf = TransformBuffer(10 * S)
    parent = {i: (i - 1) // 8 for i in range(1, n)}          # depth 5 below f0
    for i in range(1, n):
        x, y, z, w = rots[i].as_quat()
        assert buf.set_transform_tuple((w, x, y, z, *trans[i]), f'f{parent[i]}', f'f{i}', 0,
                                       static=True)
    for i in range(n):                                        # 10,000 dynamic frames too
        assert buf.set_transform_tuple((1, 0, 0, 0, float(i), 0, 0), 'world', f'd{i}', S + i)
    assert len(buf.frames()) == 2 * n + 1

    def to_root(i: int) -> np.ndarray:
        M = np.eye(4)
        while i:
            E = np.eye(4)
            E[:3, :3], E[:3, 3] = rots[i].as_matrix(), trans[i]
            M = E @ M
            i = parent[i]
        return M

    pairs = [(int(a), int(b)) for a, b in rng.integers(0, n, (300, 2))]
    for a, b in pairs:
        want = np.linalg.inv(to_root(a)) @ to_root(b)
        got = buf.lookup_transform(f'f{a}', f'f{b}').transform.matrix()
        np.testing.assert_allclose(got, want, atol=1e-9)
    for i in (0, 4999, 9999):
        assert buf.lookup_transform('world', f'd{i}', S + i).translation_xyz == (
            float(i), 0.0, 0.0)
    assert buf.all_frames_as_yaml().count('parent:') == 2 * n - 1  # f0 is a root
    record('transforms', '10,000 distinct frames (static tree + dynamic star)',
           f'{2 * n} frames, {len(pairs)} random lookups vs numpy', 'none')


# ---------------------------------------------------------------------------- threads
def analytic(t_ns: int) -> tuple:
    """Return ``T_odom_base`` at ``t_ns``: translation linear in t, yaw at a constant rate.

    Lerp and slerp between any two samples are exact for this motion, so every lookup inside
    the data must equal it to rounding.
    """
    t = t_ns * 1e-9
    half = 0.5 * (0.7 * t)
    return (math.cos(half), 0.0, 0.0, math.sin(half), 0.5 * t, -0.25 * t, 0.01 * t)


def run_threads(duration_s: float, lookers: int = 8) -> dict:
    """One thread inserts the analytic motion at 1 kHz of stamps while ``lookers`` look up."""
    buf = TransformBuffer(cache_time_ns=2 * S)
    assert buf.set_transform_tuple((1, 0, 0, 0, 0.1, 0, 0), 'base', 'laser', 0, static=True)
    stop = threading.Event()
    newest = [0]
    wrong: list = []
    counts = [0] * lookers
    errors = [0] * lookers

    def insert() -> None:
        k = 1
        while not stop.is_set():
            t = k * S // 1000
            buf.set_transform_tuple(analytic(t), 'odom', 'base', t)
            newest[0] = t
            k += 1

    def look(i: int) -> None:
        rng = random.Random(i)
        while not stop.is_set():
            hi = newest[0]
            if hi < S:
                continue
            t = rng.choice((0, hi - rng.randrange(0, S)))
            try:
                st = buf.lookup_transform('odom', 'laser', t)
            except ExtrapolationException:
                errors[i] += 1      # only if the window moved past t meanwhile
                continue
            qw, qx, qy, qz, tx, ty, tz = analytic(st.stamp_ns)
            c, s = 1 - 2 * qz * qz, 2 * qw * qz
            want = (qw, qx, qy, qz, tx + 0.1 * c, ty + 0.1 * s, tz)
            if sum(a * b for a, b in zip(st.as_tuple()[:4], want[:4])) < 0.0:
                want = (-qw, -qx, -qy, -qz) + want[4:]  # tf2's sign of the same rotation
            if max(abs(a - b) for a, b in zip(st.as_tuple(), want)) > 1e-9:
                wrong.append((t, st.as_tuple(), want))
            counts[i] += 1

    threads = [threading.Thread(target=insert)] + [
        threading.Thread(target=look, args=(i,)) for i in range(lookers)]
    for th in threads:
        th.start()
    time.sleep(duration_s)  # the run's length, not a wait for a condition
    stop.set()
    for th in threads:
        th.join(timeout=30)
    alive = [th.name for th in threads if th.is_alive()]
    return {'lookups': sum(counts), 'inserts': newest[0] * 1000 // S, 'wrong': wrong,
            'deadlocked': alive, 'extrapolations': sum(errors),
            'samples': buf.frame_info('base').samples}


def _check_threads(duration_s: float) -> None:
    r = run_threads(duration_s)
    assert not r['deadlocked'], r['deadlocked']
    assert r['wrong'] == []
    assert r['lookups'] > 100 and r['inserts'] > 100
    assert r['samples'] <= 2002   # the 2 s window at 1 kHz of stamps, pruned before inserting
    record('transforms', f'8 threads looking up while 1 inserts, {duration_s:g} s',
           f'{r["lookups"]} lookups, {r["inserts"]} inserts', 'none',
           wrong=len(r['wrong']), extrapolations=r['extrapolations'])


def test_eight_lookup_threads_and_one_inserter_agree_with_the_motion():
    _check_threads(1.5)


@pytest.mark.soak
@pytest.mark.timeout(600)
def test_soak_eight_lookup_threads_and_one_inserter_for_60_s():
    _check_threads(60.0 * SCALE)


# ---------------------------------------------------------------------------- long stamped run
def _rss_bytes() -> int:
    """Resident memory of this process (Linux ``/proc/self/statm``)."""
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * os.sysconf('SC_PAGE_SIZE')


def run_stamped(sim_s: float, frames: int = 100, rate_hz: int = 100,
                traced: bool = True) -> dict:
    """Insert ``frames`` frames at ``rate_hz`` for ``sim_s`` simulated seconds, by stamping.

    Look up every frame at time 0 after each simulated second and measure the memory: the
    bytes the buffer allocated (``traced``, exact but 3x slower) or the process's RSS.
    """
    buf = TransformBuffer(cache_time_ns=10 * S)
    if traced:
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
    else:
        base = _rss_bytes()
    per_s = []
    lookup_errors = 0
    step = S // rate_hz
    steps = int(sim_s * rate_hz)
    for k in range(1, steps + 1):
        t = k * step
        for i in range(frames):
            buf.set_transform_tuple((1.0, 0.0, 0.0, 0.0, t * 1e-9, float(i), 0.0), 'world',
                                    f'f{i}', t)
        if k % rate_hz == 0:
            for i in range(frames):
                try:
                    buf.lookup_transform('world', f'f{i}', 0)
                except Exception:  # noqa: BLE001 - counted, must stay 0
                    lookup_errors += 1
            used = tracemalloc.get_traced_memory()[0] if traced else _rss_bytes()
            per_s.append(used - base)
    if traced:
        tracemalloc.stop()
    return {'inserts': steps * frames, 'lookup_errors': lookup_errors,
            'bytes': per_s, 'samples': buf.frame_info('f0').samples,
            'rejected': sum(buf.rejection_counts.values()), 'peak_rss': _rss_bytes()}


def _check_stamped(sim_s: float, frames: int = 100, traced: bool = True) -> dict:
    started = time.monotonic()
    r = run_stamped(sim_s, frames, traced=traced)
    took = time.monotonic() - started
    assert r['lookup_errors'] == 0 and r['rejected'] == 0
    assert r['samples'] == 1002    # 10 s window at 100 Hz, pruned before the newest insert
    b = r['bytes']
    # Bounded by the window: once it is full (after 10 s) memory stops growing (traced: to
    # 15 %; RSS: within 16 MiB, the allocator's slack).
    full = b[10:]
    assert full
    if traced:
        assert max(full) <= 1.15 * full[0]
    else:
        assert max(full) <= full[0] + 16 * 2**20, b
    record('transforms', f'{frames} frames at 100 Hz, {sim_s:g} s of stamped time (core, '
           f'{took:.0f} s)', f'{r["inserts"]} inserts, lookups at time 0 each second', 'none',
           lookup_errors=r['lookup_errors'], memory_mib=round(max(b) / 2**20, 1),
           peak_rss_mib=round(r['peak_rss'] / 2**20, 1))
    return r


def test_stamped_run_of_50_frames_is_bounded_by_the_window():
    _check_stamped(12.0, frames=50)


@pytest.mark.soak
@pytest.mark.timeout(1200)
def test_soak_stamped_run_of_100_frames_for_10_minutes():
    _check_stamped(max(600.0 * SCALE, 20.0), traced=False)
