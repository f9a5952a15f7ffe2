"""Group properties of lookups (hypothesis) and a cross-check against pytransform3d."""

import math
import random

from hypothesis import assume, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from pytransform3d.transform_manager import TransformManager
import pytransform3d.transformations as pt

from kin_ros.geometry import Quaternion, Transform
from kin_ros.tree import ConnectivityException, ExtrapolationException, TransformBuffer

S = 10**9

angle = st.floats(-4.0, 4.0, allow_nan=False)
coord = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def transforms(draw):
    """Draw a rigid transform: any rotation (as a rotation vector) and a translation."""
    q = Quaternion.from_rotation_vector((draw(angle), draw(angle), draw(angle)))
    return Transform(q, (draw(coord), draw(coord), draw(coord)))


@st.composite
def trees(draw):
    """Draw a random tree of 3..9 frames; each link static or dynamic (two samples)."""
    n = draw(st.integers(3, 9))
    buf = TransformBuffer()
    for k in range(1, n):
        parent = draw(st.integers(0, k - 1))
        if draw(st.booleans()):
            assert buf.set_transform(draw(transforms()), f'f{parent}', f'f{k}', 0, static=True)
        else:
            assert buf.set_transform(draw(transforms()), f'f{parent}', f'f{k}', 1 * S)
            assert buf.set_transform(draw(transforms()), f'f{parent}', f'f{k}', 3 * S)
    frame = st.integers(0, n - 1).map(lambda i: f'f{i}')
    return buf, draw(frame), draw(frame), draw(frame)


times = st.integers(1 * S, 3 * S)


def assert_close(T: Transform, U: Transform, tol=1e-9):
    assert np.allclose(T.matrix(), U.matrix(), atol=tol), (T, U)


@settings(max_examples=150, deadline=None)
@given(trees(), times)
def test_lookup_ab_times_lookup_ba_is_identity(tree, t):
    buf, a, b, _ = tree
    T_ab = buf.lookup_transform(a, b, t).transform
    T_ba = buf.lookup_transform(b, a, t).transform
    assert_close(T_ab * T_ba, Transform.identity())
    assert_close(T_ba, T_ab.inverse())


@settings(max_examples=150, deadline=None)
@given(trees(), times)
def test_lookup_ac_is_lookup_ab_times_lookup_bc(tree, t):
    buf, a, b, c = tree
    T_ac = buf.lookup_transform(a, c, t).transform
    # Through b the path may climb past the common frame of a and c and back: up to 16 links
    # of translations up to 50 m, so rounding reaches ~1e-9 m (seen: 1.00001e-9).
    assert_close(T_ac, buf.lookup_transform(a, b, t).transform
                 * buf.lookup_transform(b, c, t).transform, tol=1e-8)


@settings(max_examples=60, deadline=None)
@given(trees(), st.lists(times, min_size=1, max_size=8))
def test_lookup_transforms_agrees_with_lookup_transform(tree, ts):
    buf, a, b, _ = tree
    q, tr = buf.lookup_transforms(a, b, np.array(ts))
    for k, t in enumerate(ts):
        want = buf.lookup_transform(a, b, t).as_tuple()
        assert np.allclose(q[k], want[:4], atol=1e-9) and np.allclose(tr[k], want[4:], atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(transforms(), transforms(), st.floats(0.0, 1.0))
def test_one_interpolated_link_equals_geometry_interpolate(T0, T1, r):
    buf = TransformBuffer()
    buf.set_transform(T0, 'a', 'b', S)  # not at 0: time 0 means 'latest'
    buf.set_transform(T1, 'a', 'b', 2 * S)
    dt = round(r * S)
    got = buf.lookup_transform('a', 'b', S + dt).transform
    assert_close(got, T0.interpolate(T1, dt / S), tol=1e-9)


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_random_static_trees_of_50_frames_match_pytransform3d(seed):
    rng = random.Random(seed)
    np_rng = np.random.default_rng(seed)
    buf = TransformBuffer()
    tm = TransformManager()
    for k in range(1, 50):
        parent = f'f{rng.randrange(k)}'
        q = np_rng.normal(size=4)
        q /= np.linalg.norm(q)
        p = np_rng.uniform(-5, 5, size=3)
        assert buf.set_transform_tuple((*q, *p), parent, f'f{k}', 0, static=True)
        tm.add_transform(f'f{k}', parent, pt.transform_from_pq(np.r_[p, q]))
    for _ in range(60):
        a, b = f'f{rng.randrange(50)}', f'f{rng.randrange(50)}'
        ours = buf.lookup_transform(a, b).transform.matrix()
        theirs = tm.get_transform(b, a)  # pytransform3d: from b to a, i.e. T_a_b
        assert np.allclose(ours, theirs, atol=1e-9), (a, b)
        pts = np_rng.normal(size=(4, 3))
        assert np.allclose(buf.transform_points(pts, a, b),
                           (theirs @ np.c_[pts, np.ones(4)].T).T[:, :3], atol=1e-9)


def test_deep_chain_composes_accurately():
    # 200 links of 1 degree about z and 1 m along x: a polygon; compare with the closed form.
    buf = TransformBuffer()
    step = math.radians(1.0)
    for k in range(1, 201):
        buf.set_transform(Transform.from_pose2d(1.0, 0.0, step), f'f{k - 1}', f'f{k}', 0,
                          static=True)
    T = buf.lookup_transform('f0', 'f200').transform
    # Sum of unit steps at headings 0, 1, ..., 199 degrees.
    want_x = sum(math.cos(k * step) for k in range(200))
    want_y = sum(math.sin(k * step) for k in range(200))
    assert T.translation == pytest.approx((want_x, want_y, 0.0), abs=1e-9)
    assert math.cos(T.yaw - 200 * step) == pytest.approx(1.0, abs=1e-12)


def _edge_matrix(samples: list, t: int) -> np.ndarray | None:
    """Brute force: one link's ``T_parent_child`` at ``t`` from its samples, None outside them.

    ``samples``: ``[(stamp, q wxyz, p)]`` sorted by stamp, or one ``(None, q, p)`` for a static
    link. Lerp of translation, shortest-arc slerp of rotation, as a 4x4 matrix.
    """
    if samples[0][0] is None:
        q, p = samples[0][1], samples[0][2]
    else:
        stamps = [s for s, _, _ in samples]
        if t < stamps[0] or t > stamps[-1]:
            return None
        k = max(i for i, s in enumerate(stamps) if s <= t)
        if stamps[k] == t:
            q, p = samples[k][1], samples[k][2]
        else:
            (s0, q0, p0), (s1, q1, p1) = samples[k], samples[k + 1]
            r = (t - s0) / (s1 - s0)
            if np.dot(q0, q1) < 0.0:
                q1 = -q1
            theta = math.acos(min(1.0, float(np.dot(q0, q1))))
            if math.sin(theta) < 1e-9:
                q = q0 + r * (q1 - q0)
            else:
                q = (math.sin((1 - r) * theta) * q0 + math.sin(r * theta) * q1) / math.sin(theta)
            q = q / np.linalg.norm(q)
            p = p0 + r * (p1 - p0)
    w, x, y, z = q
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = p
    return T


@st.composite
def forests(draw):
    """Draw 2..10 frames, each hanging from an earlier one (or, rarely, a new root).

    Links are static or dynamic with 1..4 samples at distinct stamps in [1 s, 3 s]. Returns the
    buffer, ``{child: (parent, samples)}`` and the frames the buffer knows.
    """
    n = draw(st.integers(2, 10))
    unit = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=4, max_size=4).filter(
        lambda v: sum(c * c for c in v) > 0.01)
    buf = TransformBuffer()
    links = {}
    for k in range(1, n):
        if draw(st.integers(0, 9)) == 0:
            continue  # f{k} starts a tree of its own
        parent = f'f{draw(st.integers(0, k - 1))}'
        if draw(st.booleans()):
            stamps = [None]
        else:
            stamps = sorted(draw(st.sets(st.integers(1 * S, 3 * S), min_size=1, max_size=4)))
        samples = []
        for s in stamps:
            q = np.array(draw(unit))
            q /= np.linalg.norm(q)
            p = np.array([draw(st.floats(-5.0, 5.0, allow_nan=False)) for _ in range(3)])
            samples.append((s, q, p))
            assert buf.set_transform_tuple((*q, *p), parent, f'f{k}', s or 0,
                                           static=s is None)
        links[f'f{k}'] = (parent, samples)
    assume(links)
    return buf, links, buf.frames()


def _ancestors(links: dict, frame: str) -> list[str]:
    """Return ``frame`` and its ancestors up to the root, in order."""
    out = [frame]
    while out[-1] in links:
        out.append(links[out[-1]][0])
    return out


@settings(max_examples=200, deadline=None)
@given(forests(), st.data())
def test_the_walk_agrees_with_brute_force_composition_of_edges(forest, data):
    buf, links, frames = forest
    frame = st.sampled_from(frames)
    target, source = data.draw(frame), data.draw(frame)
    t = data.draw(st.integers(0, 4 * S))
    up_s, up_t = _ancestors(links, source), _ancestors(links, target)
    if source == target:
        assert buf.lookup_transform(target, source, t).as_tuple() == (1.0, 0, 0, 0, 0, 0, 0)
        return
    if up_s[-1] != up_t[-1]:  # different roots
        with pytest.raises((ConnectivityException, ExtrapolationException)):
            buf.lookup_transform(target, source, t)
        assert not buf.can_transform(target, source, t)
        return
    common = next(f for f in up_s if f in up_t)
    path_s, path_t = up_s[:up_s.index(common)], up_t[:up_t.index(common)]
    dynamic = [links[f][1] for f in path_s + path_t if links[f][1][0][0] is not None]
    # Time 0 means the latest time every dynamic link of the path has data for.
    want_t = t or min((samples[-1][0] for samples in dynamic), default=0)
    assert buf.get_latest_common_time(target, source) == min(
        (samples[-1][0] for samples in dynamic), default=0)
    edges = {f: _edge_matrix(links[f][1], want_t) for f in path_s + path_t}
    if any(T is None for T in edges.values()):
        with pytest.raises(ExtrapolationException):
            buf.lookup_transform(target, source, t)
        assert not buf.can_transform(target, source, t)
        return
    T_common_source, T_common_target = np.eye(4), np.eye(4)
    for f in path_s:
        T_common_source = edges[f] @ T_common_source
    for f in path_t:
        T_common_target = edges[f] @ T_common_target
    want = np.linalg.inv(T_common_target) @ T_common_source
    got = buf.lookup_transform(target, source, t)
    assert got.stamp_ns == want_t
    assert np.allclose(got.transform.matrix(), want, atol=1e-9)
    assert buf.can_transform(target, source, t)
    q, p = buf.lookup_transforms(target, source, np.array([t]))
    assert np.allclose(q[0], got.rotation_wxyz, atol=1e-12)
    assert np.allclose(p[0], got.translation_xyz, atol=1e-9)
