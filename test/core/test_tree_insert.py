"""TransformBuffer inserts: what is refused (logged, state unchanged), pruning, statics, cycles."""

import logging
import math

import numpy as np
import pytest

from kin_ros.geometry import Quaternion, Transform
from kin_ros.tree import (
    BackwardExtrapolationException,
    ConnectivityException,
    InvalidArgumentException,
    Rejection,
    RejectionCode,
    TransformBuffer,
)

S = 10**9
R = RejectionCode


def tf(x=0.0, y=0.0, yaw=0.0):
    return Transform.from_pose2d(x, y, yaw)


def state(buf):
    """Everything observable about a buffer, to check a refused insert changed nothing."""
    return (buf.frames(), buf.all_frames_as_yaml(), buf.change_count,
            {f: buf.frame_info(f) for f in buf.frames()})


@pytest.fixture
def buf():
    b = TransformBuffer(cache_time_ns=10 * S)
    assert b.set_transform(tf(1.0), 'map', 'odom', 0, static=True, authority='static_pub')
    assert b.set_transform(tf(0.5), 'odom', 'base_link', 1 * S, authority='sim')
    assert b.set_transform(tf(1.5), 'odom', 'base_link', 2 * S, authority='sim')
    return b


@pytest.mark.parametrize('pose, parent, child, stamp, code, text', [
    ((1, 0, 0, 0, 0, 0, 0), 'a', 'a', 5 * S, R.SELF_TRANSFORM, ''),
    ((1, 0, 0, 0, 0, 0, 0), '/odom', 'odom', 5 * S, R.SELF_TRANSFORM, ''),
    ((1, 0, 0, 0, 0, 0, 0), 'odom', '', 5 * S, R.NO_CHILD_FRAME_ID, ''),
    ((1, 0, 0, 0, 0, 0, 0), '', 'x', 5 * S, R.NO_FRAME_ID, ''),
    ((1, 0, 0, 0, 0, 0, 0), '/', 'x', 5 * S, R.NO_FRAME_ID, ''),
    ((1, 0, 0, 0, math.nan, 0, 0), 'odom', 'x', 5 * S, R.NAN_INPUT, ''),
    ((1, 0, 0, 0, 0, math.inf, 0), 'odom', 'x', 5 * S, R.NAN_INPUT, ''),
    ((math.nan, 0, 0, 0, 0, 0, 0), 'odom', 'x', 5 * S, R.NAN_INPUT, ''),
    ((1, 0, -math.inf, 0, 0, 0, 0), 'odom', 'x', 5 * S, R.NAN_INPUT, ''),
    ((0, 0, 0, 0, 1, 2, 3), 'odom', 'x', 5 * S, R.DENORMALIZED_QUATERNION, 'zero quaternion'),
    # tf2's tolerance: |‖q‖² − 1| < 1e-2 (a norm of 1.005 is just outside).
    ((1.0051, 0, 0, 0, 0, 0, 0), 'odom', 'x', 5 * S, R.DENORMALIZED_QUATERNION, ''),
    ((0.0, 0.0, 0.0, 0.9949, 0, 0, 0), 'odom', 'x', 5 * S, R.DENORMALIZED_QUATERNION,
     'norm 0.9949'),
    ((1, 0, 0, 0, 0, 0, 0), 'odom', 'x', -1, R.BAD_STAMP, ''),
    ((1, 0, 0, 0, 0, 0, 0), 'odom', 'x', 1.5e9, R.BAD_INPUT, ''),
    ((1, 0, 0, 0, 0, 0), 'odom', 'x', 5 * S, R.BAD_INPUT, ''),
    ((1, 0, 0, 0, 0, 0, 0), 'odom', None, 5 * S, R.BAD_INPUT, ''),
    # map is an ancestor of base_link: map <- base_link would close a loop.
    ((1, 0, 0, 0, 0, 0, 0), 'base_link', 'map', 5 * S, R.CYCLE, ''),
    ((1, 0, 0, 0, 0, 0, 0), '/base_link', '/map', 5 * S, R.CYCLE, ''),
    # odom is static: a dynamic insert for it is refused.
    ((1, 0, 0, 0, 0, 0, 0), 'map', 'odom', 5 * S, R.KIND_SWITCH, ''),
])
def test_refused_inserts_are_rejections_logged_and_change_nothing(buf, caplog, pose, parent,
                                                                   child, stamp, code, text):
    before = state(buf)
    heard = []
    buf.add_rejection_listener(heard.append)
    with caplog.at_level(logging.WARNING, logger='kin_ros.tree'):
        assert buf.set_transform_tuple(pose, parent, child, stamp) is False
        rejection = buf.insert_tuple(pose, parent, child, stamp)
    assert state(buf) == before
    # The refusal is a value: its code, the child frame it named and the logged text.
    assert isinstance(rejection, Rejection) and rejection.code is code
    assert rejection.frame == (child.lstrip('/') if isinstance(child, str) else repr(child))
    assert rejection.text.startswith(code.value) and text in rejection.text
    assert heard == [rejection, rejection]  # listeners receive each refusal
    assert buf.last_rejection == rejection.text  # the deprecated attribute still works
    assert buf.rejection_counts == {code: 2}
    assert [r.name for r in caplog.records] == ['kin_ros.tree']  # repeats at DEBUG
    assert caplog.records[0].getMessage() == rejection.text


def test_set_transform_rejects_what_is_not_a_transform(buf, caplog):
    before = state(buf)
    with caplog.at_level(logging.DEBUG, logger='kin_ros.tree'):
        assert buf.set_transform('not a transform', 'odom', 'x', 5 * S) is False
        assert buf.set_transform(None, 'odom', 'x', 5 * S) is False
        assert buf.set_transform_tuple((1, 0, 0, 0, 10**400, 0, 0), 'odom', 'x', 5 * S) is False
        assert buf.set_transform_tuple((1, 0, 0, 0, 0, 0, 0), 'odom', 'x', object()) is False
    assert state(buf) == before
    # The first refusal per (reason, child) warns; repeats are counted and logged at DEBUG.
    assert [r.levelname for r in caplog.records] == ['WARNING', 'DEBUG', 'DEBUG', 'DEBUG']
    assert all('TF_BAD_INPUT' in r.getMessage() for r in caplog.records)
    assert buf.rejection_counts == {'TF_BAD_INPUT': 4}


def test_repeated_refusals_warn_once_per_reason_and_frame(caplog):
    buf = TransformBuffer(cache_time_ns=S)
    buf.set_transform(tf(), 'odom', 'base_link', 10 * S)
    with caplog.at_level(logging.DEBUG, logger='kin_ros.tree'):
        for _ in range(50):
            assert not buf.set_transform(tf(), 'odom', 'base_link', 1 * S)  # too old
            assert not buf.set_transform(tf(), 'odom', 'odom', 1 * S)
    warnings = [r.getMessage() for r in caplog.records if r.levelname == 'WARNING']
    assert len(warnings) == 2
    assert warnings[0].startswith('TF_OLD_DATA') and warnings[1].startswith('TF_SELF_TRANSFORM')
    assert buf.rejection_counts == {'TF_OLD_DATA': 50, 'TF_SELF_TRANSFORM': 50}


def test_dynamic_to_static_switch_is_refused_too(buf):
    assert not buf.set_transform(tf(), 'odom', 'base_link', 3 * S, static=True)
    assert 'already a dynamic frame' in buf.last_rejection
    assert buf.frame_info('base_link').static is False


def test_quaternion_close_to_unit_is_normalised():
    buf = TransformBuffer()
    s = 1.0049  # norm² off by 0.0098 < 1e-2 (tf2's tolerance): accepted and normalised
    c, sn = math.cos(0.3), math.sin(0.3)
    assert buf.set_transform_tuple((c * s, 0, 0, sn * s, 1, 2, 3), 'a', 'b', S)
    q = buf.lookup_transform('a', 'b', S).rotation_wxyz
    assert q == pytest.approx((c, 0.0, 0.0, sn), abs=1e-15)
    assert math.fsum(v * v for v in q) == pytest.approx(1.0, abs=1e-15)


def test_leading_slash_is_stripped_on_insert_and_lookup():
    buf = TransformBuffer()
    assert buf.set_transform(tf(2.0), '/map', '/odom', S)
    assert buf.frames() == ['map', 'odom']
    assert buf.lookup_transform('/map', 'odom', S).translation_xyz == (2.0, 0.0, 0.0)
    assert buf.lookup_transform('map', '/odom', S).target == 'map'
    assert buf.parent_of('/odom') == 'map'


def test_prune_keeps_the_window_behind_the_newest_stamp_and_refuses_older(caplog):
    buf = TransformBuffer(cache_time_ns=10 * S)
    for k in range(0, 31):  # 0 .. 30 s at 1 Hz
        assert buf.set_transform(tf(float(k)), 'odom', 'base_link', k * S)
    info = buf.frame_info('base_link')
    # tf2 prunes before it inserts, relative to the newest stamp before the insert: the
    # insert at 30 s pruned what was older than 29 - 10 s, so 19 .. 30 s remain.
    assert (info.oldest_stamp_ns, info.latest_stamp_ns, info.samples) == (19 * S, 30 * S, 12)
    assert buf.lookup_transform('odom', 'base_link', 19 * S + S // 2).translation_xyz == (
        19.5, 0.0, 0.0)
    with pytest.raises(BackwardExtrapolationException, match='into the past.  Requested time '
                       '18.500000 but the earliest data is at time 19.000000'):
        buf.lookup_transform('odom', 'base_link', 18 * S + S // 2)
    # Older than the window behind the newest stamp: refused with a logged reason.
    with caplog.at_level(logging.WARNING, logger='kin_ros.tree'):
        assert not buf.set_transform(tf(), 'odom', 'base_link', 19 * S, authority='late_pub')
    msg = caplog.records[-1].getMessage()
    assert 'TF_OLD_DATA' in msg and 'base_link' in msg and 'late_pub' in msg
    assert 'older than the cache window' in msg
    assert buf.frame_info('base_link').samples == 11
    # Late but inside the window: inserted in order and interpolated around.
    assert buf.set_transform(tf(100.0), 'odom', 'base_link', 25 * S + S // 2)
    assert buf.lookup_transform('odom', 'base_link', 25 * S + S // 4).translation_xyz[0] == \
        pytest.approx((25.0 + 100.0) / 2)


def test_same_stamp_replaces_and_memory_does_not_grow():
    buf = TransformBuffer()
    for k in range(1000):
        assert buf.set_transform(tf(float(k)), 'odom', 'base_link', 5 * S)
    info = buf.frame_info('base_link')
    assert info.samples == 1
    assert buf.lookup_transform('odom', 'base_link', 5 * S).translation_xyz == (999.0, 0.0, 0.0)
    # A replaced sample in the middle of the cache.
    buf.set_transform(tf(0.0), 'odom', 'base_link', 4 * S)
    buf.set_transform(tf(0.0), 'odom', 'base_link', 6 * S)
    buf.set_transform(tf(7.0), 'odom', 'base_link', 5 * S)
    assert buf.frame_info('base_link').samples == 3
    assert buf.lookup_transform('odom', 'base_link', 5 * S).translation_xyz == (7.0, 0.0, 0.0)


def test_static_republish_updates_holds_at_all_times_and_never_extrapolates():
    buf = TransformBuffer()
    assert buf.set_transform(tf(0.1), 'base_link', 'laser', 0, static=True)
    for t in (0, 1, 10**18):
        assert buf.lookup_transform('base_link', 'laser', t).translation_xyz == (0.1, 0.0, 0.0)
    assert buf.set_transform(tf(0.25, yaw=math.pi), 'base_link', 'laser', 7 * S, static=True)
    st = buf.lookup_transform('base_link', 'laser', 3 * S)
    assert st.translation_xyz == (0.25, 0.0, 0.0)
    assert st.rotation_wxyz == pytest.approx((0.0, 0.0, 0.0, 1.0), abs=1e-15)
    # Time 0 over static links only: stamp 0, as in tf2.
    assert buf.lookup_transform('base_link', 'laser').stamp_ns == 0
    info = buf.frame_info('laser')
    assert info.static and info.samples == 1 and info.latest_stamp_ns == 7 * S
    # A static re-published under another parent moves in the tree.
    assert buf.set_transform(tf(1.0), 'mount', 'laser', 8 * S, static=True)
    assert buf.parent_of('laser') == 'mount'
    assert buf.frames() == ['laser', 'mount']


def test_clear_keeps_statics_and_forgets_dynamic_frames(buf):
    assert buf.set_transform(tf(0.2), 'base_link', 'laser', 0, static=True)
    buf.clear()
    assert buf.frames() == ['base_link', 'laser', 'map', 'odom']  # base_link: laser's parent
    assert buf.lookup_transform('map', 'odom', 123).translation_xyz == (1.0, 0.0, 0.0)
    with pytest.raises(ConnectivityException, match="between 'map' and 'laser'"):
        buf.lookup_transform('map', 'laser')
    # After a clock jump back, old stamps are accepted again.
    assert buf.set_transform(tf(9.0), 'odom', 'base_link', 1)
    assert buf.lookup_transform('map', 'laser').translation_xyz == pytest.approx((10.2, 0, 0))
    # And a dynamic frame with no data left may come back as static.
    buf.clear()
    assert buf.set_transform(tf(), 'odom', 'base_link', 0, static=True)


def test_cycles_are_refused_including_through_older_parents():
    buf = TransformBuffer()
    assert buf.set_transform(tf(), 'a', 'b', 1 * S)
    assert buf.set_transform(tf(), 'b', 'c', 1 * S)
    assert not buf.set_transform(tf(), 'c', 'a', 1 * S)
    assert 'TF_CYCLE' in buf.last_rejection and '"a" is already an ancestor of "c"' in \
        buf.last_rejection
    # b re-parents to x: b's cache still names a as a parent inside the window, so a <- b
    # would make a loop at the times when b hung from a; refused.
    assert buf.set_transform(tf(), 'x', 'b', 2 * S)
    assert buf.parent_of('b') == 'x' and buf.parent_of('b', 1 * S) == 'a'
    assert not buf.set_transform(tf(), 'b', 'a', 3 * S)
    # Once the old sample has been pruned, the edge no longer exists and a may hang from b.
    small = TransformBuffer(cache_time_ns=S)
    assert small.set_transform(tf(), 'a', 'b', 1 * S)
    assert small.set_transform(tf(), 'x', 'b', 3 * S)
    # tf2 prunes before an insert: the 1 s sample goes at the next insert (cutoff 3 - 1 s).
    assert small.frame_info('b').samples == 2
    assert not small.set_transform(tf(), 'b', 'a', 3 * S)
    assert small.set_transform(tf(), 'x', 'b', 3 * S + S // 2)
    assert small.frame_info('b').samples == 2 and small.parent_of('b', 3 * S) == 'x'
    assert small.set_transform(tf(), 'b', 'a', 3 * S)
    assert small.lookup_transform('x', 'a', 3 * S).translation_xyz == (0.0, 0.0, 0.0)


def test_authority_and_listener_and_change_count(buf):
    seen = []
    buf.add_listener(lambda *args: seen.append(args))
    buf.add_listener(lambda *args: 1 / 0)  # a failing listener must not break inserts
    refused = []
    buf.add_rejection_listener(lambda r: 1 / 0)
    buf.add_rejection_listener(refused.append)
    n = buf.change_count
    assert buf.insert_tuple((1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 'odom', 'base_link', 3 * S,
                            authority='other') is None
    assert not buf.set_transform(tf(), 'odom', 'odom', 3 * S)
    assert seen == [('odom', 'base_link', 3 * S, False)]
    assert [(r.code, r.frame) for r in refused] == [(RejectionCode.SELF_TRANSFORM, 'odom')]
    buf.remove_rejection_listener(refused.append)
    buf.remove_rejection_listener(refused.append)  # not registered any more: no error
    assert buf.change_count == n + 1
    assert buf.frame_info('base_link').authority == 'other'


def test_constructor_and_lookup_argument_checks():
    with pytest.raises(ValueError):
        TransformBuffer(cache_time_ns=0)
    buf = TransformBuffer()
    buf.set_transform(tf(), 'a', 'b', S)
    for bad in ('', '/', None, 3):
        with pytest.raises(InvalidArgumentException):
            buf.lookup_transform(bad, 'b')
        with pytest.raises(InvalidArgumentException):
            buf.lookup_transform('a', bad)
    for bad_time in (-1, 1.5, '1', True):
        with pytest.raises(InvalidArgumentException):
            buf.lookup_transform('a', 'b', bad_time)
    with pytest.raises(InvalidArgumentException, match='cannot be empty'):
        buf.lookup_transform('', 'b')


def test_geometry_transform_goes_in_exactly():
    buf = TransformBuffer()
    q = Quaternion.from_rpy(0.1, -0.2, 0.3)
    T = Transform(q, (1.0, -2.0, 3.0))
    assert buf.set_transform(T, 'a', 'b', S)
    st = buf.lookup_transform('a', 'b', S)
    assert st.as_tuple() == (q.w, q.x, q.y, q.z, 1.0, -2.0, 3.0)
    assert st.transform.isclose(T, 1e-15)


def test_a_parent_pruned_away_and_named_again_stays_a_known_frame():
    # b hangs from a, then from x; the next sample from a prunes a's only sample (the window
    # behind x's 15 s is 5 .. 15 s) and names a again in the same insert: a stays known.
    buf = TransformBuffer(cache_time_ns=10 * S)
    assert buf.set_transform(tf(1.0), 'a', 'b', 0)
    assert buf.set_transform(tf(2.0), 'x', 'b', 15 * S)
    assert buf.set_transform(tf(3.0), 'a', 'b', 16 * S)
    info = buf.frame_info('b')
    assert (info.samples, info.oldest_stamp_ns, info.parent) == (2, 15 * S, 'a')
    assert buf.frames() == ['a', 'b', 'x'] and buf.has_frame('a')
    assert buf.lookup_transform('a', 'b', 16 * S).translation_xyz == (3.0, 0.0, 0.0)
    # x's last sample goes at the insert after 26 s (cutoff 16 s): x is forgotten, a is not.
    assert buf.set_transform(tf(4.0), 'a', 'b', 26 * S)
    assert buf.frames() == ['a', 'b', 'x']
    assert buf.set_transform(tf(5.0), 'a', 'b', 27 * S)
    assert buf.frames() == ['a', 'b'] and not buf.has_frame('x')


def test_an_old_sample_is_refused_after_the_prune_tf2_runs_first(caplog):
    buf = TransformBuffer(cache_time_ns=10 * S)
    for k in (0, 5, 20):
        assert buf.set_transform(tf(float(k)), 'odom', 'base_link', k * S)
    assert buf.frame_info('base_link').samples == 3  # 0 s goes at the next insert
    with caplog.at_level(logging.WARNING, logger='kin_ros.tree'):
        rejection = buf.insert_tuple((1.0, 0, 0, 0, 0, 0, 0), 'odom', 'base_link', 9 * S)
    assert rejection.code == R.OLD_DATA and 'older than the cache window' in rejection.text
    # Refused, and pruned all the same (tf2's insertData): 0 s and 5 s are gone.
    info = buf.frame_info('base_link')
    assert (info.samples, info.oldest_stamp_ns) == (1, 20 * S)


def test_numbers_that_are_not_floats_are_stored_as_floats():
    buf = TransformBuffer()

    class Float(float):
        pass

    poses = [(1, 0, 0, 0, 1, 2, 3), tuple(np.float64(v) for v in (1, 0, 0, 0, 1, 2, 3)),
             (Float(1.0), 0.0, 0.0, 0.0, 1.0, 2.0, Float(3.0))]
    for k, pose in enumerate(poses):
        assert buf.insert_tuple(pose, 'a', f'b{k}', S) is None
        got = buf.lookup_transform('a', f'b{k}', S).as_tuple()
        assert got == (1.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0)
        assert all(v.__class__ is float for v in got)
