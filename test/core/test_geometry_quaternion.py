"""Quaternion: the lecture's formulas, round trips, double cover, scipy as a peer."""

import math

from hypothesis import example, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from kin_ros.geometry import GeometryError, Quaternion, rot_x, rot_y, rot_z

finite = st.floats(-10.0, 10.0, allow_nan=False)
angles = st.floats(-math.pi, math.pi, allow_nan=False)


@st.composite
def unit_quaternions(draw):
    v = np.array([draw(finite) for _ in range(4)])
    if np.linalg.norm(v) < 1e-3:
        v = np.array([1.0, 0.0, 0.0, 0.0])
    return Quaternion(*v).normalized()


def lecture_matrix(q: Quaternion) -> np.ndarray:
    """Return R(q) exactly as the lecture prints it (unit q = a + bi + cj + dk)."""
    a, b, c, d = q.w, q.x, q.y, q.z
    return np.array([
        [2 * (a * a + b * b) - 1, 2 * (b * c - a * d), 2 * (b * d + a * c)],
        [2 * (b * c + a * d), 2 * (a * a + c * c) - 1, 2 * (c * d - a * b)],
        [2 * (b * d - a * c), 2 * (c * d + a * b), 2 * (a * a + d * d) - 1],
    ])


def test_components_and_ros_order():
    q = Quaternion(0.5, -0.5, 0.5, 0.5)
    assert (q.w, q.x, q.y, q.z) == (0.5, -0.5, 0.5, 0.5)
    assert q.wxyz.tolist() == [0.5, -0.5, 0.5, 0.5]
    assert tuple(q.xyzw) == (-0.5, 0.5, 0.5, 0.5)
    assert Quaternion.from_xyzw(1.0, 2.0, 3.0, 4.0) == Quaternion(4.0, 1.0, 2.0, 3.0)
    assert Quaternion.from_xyzw(*q.xyzw) == q
    assert isinstance(q.w, float) and isinstance(q.xyzw[3], float)
    assert Quaternion.identity() == Quaternion(1, 0, 0, 0)


def test_immutable():
    q = Quaternion(1, 0, 0, 0)
    with pytest.raises(AttributeError):
        q.w = 2.0
    with pytest.raises(AttributeError):
        q.extra = 1


@pytest.mark.parametrize('bad, what', [
    ((0, 0, 0, 0), 'zero'), ((math.nan, 0, 0, 1), 'finite'), ((0, math.inf, 0, 1), 'finite'),
    ((0, 0, -math.inf, 1), 'finite')])
def test_bad_components_raise_with_message(bad, what):
    with pytest.raises(GeometryError, match=what) as info:
        Quaternion(*bad)
    assert 'Quaternion' in str(info.value)
    assert isinstance(info.value, ValueError)


def test_zero_axis_raises():
    with pytest.raises(GeometryError, match='axis has zero length'):
        Quaternion.from_axis_angle([0, 0, 0], 1.0)
    with pytest.raises(GeometryError, match='axis'):
        Quaternion.from_axis_angle([0, 0], 1.0)
    with pytest.raises(GeometryError, match='finite'):
        Quaternion.from_axis_angle([1, 0, 0], math.nan)


def test_hamilton_units():
    i, j, k = Quaternion(0, 1, 0, 0), Quaternion(0, 0, 1, 0), Quaternion(0, 0, 0, 1)
    minus_one = Quaternion(-1, 0, 0, 0)
    assert i * i == minus_one and j * j == minus_one and k * k == minus_one
    assert i * j * k == minus_one
    assert i * j == k and j * k == i and k * i == j and j * i == -k


def test_product_of_non_unit_is_algebraic():
    a, b = Quaternion(1, 2, 3, 4), Quaternion(5, 6, 7, 8)
    # (1 + 2i + 3j + 4k)(5 + 6i + 7j + 8k) = -60 + 12i + 30j + 24k.
    assert a * b == Quaternion(-60, 12, 30, 24)
    assert math.isclose((a * b).norm(), a.norm() * b.norm())


def test_conjugate_norm_inverse():
    q = Quaternion(1, 2, 3, 4)
    assert q.conjugate() == Quaternion(1, -2, -3, -4)
    assert q.norm() == pytest.approx(math.sqrt(30))
    assert (q * q.inverse()).isclose(Quaternion.identity(), 1e-15)
    assert q.normalized().norm() == pytest.approx(1.0, abs=1e-15)


def test_matrix_matches_lecture_formula_and_elementary_rotations():
    for axis, rot in (([1, 0, 0], rot_x), ([0, 1, 0], rot_y), ([0, 0, 1], rot_z)):
        for angle in (0.3, -2.0, math.pi):
            q = Quaternion.from_axis_angle(axis, angle)
            np.testing.assert_allclose(q.to_matrix(), rot(angle), atol=1e-15)
            np.testing.assert_allclose(lecture_matrix(q), rot(angle), atol=1e-15)


def test_axis_angle_lecture_formulas():
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    theta = 1.2
    q = Quaternion.from_axis_angle(axis * 7.0, theta)  # any length: normalised
    # q = cos(theta/2) + sin(theta/2) (r1 i + r2 j + r3 k).
    np.testing.assert_allclose(q.wxyz, [math.cos(0.6), *(math.sin(0.6) * axis)], atol=1e-16)
    # theta = 2 arccos a, r = (b, c, d) / sin(theta/2).
    assert 2 * math.acos(q.w) == pytest.approx(theta, abs=1e-14)
    got_axis, got_angle = q.to_axis_angle()
    assert got_angle == pytest.approx(theta, abs=1e-15)
    np.testing.assert_allclose(got_axis, np.array([q.x, q.y, q.z]) / math.sin(theta / 2),
                               atol=1e-15)


def test_axis_angle_at_zero_and_tiny():
    axis, angle = Quaternion.identity().to_axis_angle()
    assert angle == 0.0 and axis.tolist() == [1.0, 0.0, 0.0]
    q = Quaternion.from_axis_angle([0, 0, 1], 1e-9)
    axis, angle = q.to_axis_angle()
    assert abs(angle - 1e-9) <= 1e-21
    np.testing.assert_allclose(axis, [0, 0, 1], atol=1e-12)


def test_matrix_to_quaternion_lecture_formula_and_shepperd_at_180():
    q = Quaternion.from_axis_angle([1, -1, 2], 0.8)
    R = q.to_matrix()
    a = math.sqrt(R[0, 0] + R[1, 1] + R[2, 2] + 1) / 2
    lecture = [a, (R[2, 1] - R[1, 2]) / (4 * a), (R[0, 2] - R[2, 0]) / (4 * a),
               (R[1, 0] - R[0, 1]) / (4 * a)]
    np.testing.assert_allclose(Quaternion.from_matrix(R).wxyz, lecture, atol=1e-15)
    # 180 degrees: the lecture's a = 0; Shepperd is exact.
    for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -2, 3]):
        R = Quaternion.from_axis_angle(axis, math.pi).to_matrix()
        q = Quaternion.from_matrix(R)
        np.testing.assert_allclose(q.to_matrix(), R, atol=1e-15)
        assert q.to_axis_angle()[1] == pytest.approx(math.pi, abs=1e-15)


def test_from_matrix_rejects_with_orthonormality_error_and_determinant():
    lecture_4digit = [[0.5721, 0.0064, 0.8202], [0.5721, 0.7135, -0.4046],
                      [-0.5878, 0.7006, 0.4045]]
    with pytest.raises(GeometryError) as info:
        Quaternion.from_matrix(lecture_4digit)
    msg = str(info.value)
    assert 'orthonormality error' in msg and 'determinant' in msg
    assert 'nearest_rotation' in msg and 'Quaternion.from_matrix' in msg
    with pytest.raises(GeometryError, match='determinant = -1'):
        Quaternion.from_matrix(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(GeometryError, match='shape'):
        Quaternion.from_matrix(np.eye(4))
    with pytest.raises(GeometryError, match='finite'):
        Quaternion.from_matrix([[math.nan, 0, 0], [0, 1, 0], [0, 0, 1]])


def test_rotate_is_q_p_qstar_and_vectorised():
    q = Quaternion.from_axis_angle([0.3, -0.2, 0.9], 2.1)
    p = np.array([0.4, -1.5, 2.0])
    pq = Quaternion(0.0, *p)
    r = q * pq * q.conjugate()
    assert abs(r.w) < 1e-15
    np.testing.assert_allclose(q.rotate(p), [r.x, r.y, r.z], atol=1e-15)
    np.testing.assert_allclose(q.rotate(p), q.to_matrix() @ p, atol=1e-15)
    pts = np.random.default_rng(1).normal(size=(50, 3))
    np.testing.assert_allclose(q.rotate(pts), pts @ q.to_matrix().T, atol=1e-14)
    assert q.rotate([1, 0, 0]).shape == (3,)
    with pytest.raises(GeometryError, match='shape'):
        q.rotate(np.zeros((4, 2)))


def test_canonical_and_isclose():
    q = Quaternion(-0.5, 0.5, -0.5, 0.5)
    assert q.canonical() == Quaternion(0.5, -0.5, 0.5, -0.5)
    assert Quaternion(0, -1, 0, 0).canonical() == Quaternion(0, 1, 0, 0)
    assert q.isclose(-q) and q != -q
    assert not q.isclose(Quaternion.identity())
    assert Quaternion(2, 0, 0, 0).isclose(Quaternion.identity())


def test_angle_to():
    a = Quaternion.from_axis_angle([0, 0, 1], 0.2)
    b = Quaternion.from_axis_angle([0, 0, 1], -0.5)
    assert a.angle_to(b) == pytest.approx(0.7, abs=1e-15)
    assert a.angle_to(-b) == pytest.approx(0.7, abs=1e-15)
    assert a.angle_to(a) == 0.0


def test_million_small_rotations_stay_unit_and_do_not_drift():
    n = 1_000_000
    axis = [0.2, -0.7, 0.4]
    step = Quaternion.from_axis_angle(axis, 2.5 / n)
    q = Quaternion.identity()
    for _ in range(n):
        q = q * step
    assert abs(q.norm() - 1.0) <= 1e-12
    assert q.angle_to(Quaternion.from_axis_angle(axis, 2.5)) <= 1e-9


@settings(max_examples=200, deadline=None)
@given(unit_quaternions(), unit_quaternions(), unit_quaternions())
def test_group_axioms(a, b, c):
    assert ((a * b) * c).isclose(a * (b * c), 1e-14)
    assert (a * Quaternion.identity()).isclose(a, 1e-15)
    assert (a * a.inverse()).isclose(Quaternion.identity(), 1e-15)
    assert abs((a * b).norm() - 1.0) <= 1e-15
    np.testing.assert_allclose((a * b).to_matrix(), a.to_matrix() @ b.to_matrix(), atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(unit_quaternions())
def test_double_cover_and_round_trips(q):
    np.testing.assert_allclose(q.to_matrix(), (-q).to_matrix(), atol=1e-16)
    back = Quaternion.from_matrix(q.to_matrix())
    assert back.isclose(q, 1e-12) and back.w >= 0.0
    np.testing.assert_allclose(back.to_matrix(), q.to_matrix(), atol=1e-12)
    axis, angle = q.to_axis_angle()
    assert 0.0 <= angle <= math.pi
    assert Quaternion.from_axis_angle(axis, angle).isclose(q, 1e-12)
    assert Quaternion.from_rpy(*q.to_rpy()).isclose(q, 1e-12)
    rpy = q.to_rpy()
    # Near gimbal lock yaw is ill-conditioned (error ~ 1e-16 / cos(pitch)).
    yaw_tol = 1e-14 / max(math.cos(rpy.pitch), 1e-14) if not rpy.degenerate else 1e-12
    assert abs(math.remainder(q.yaw - rpy.yaw, 2 * math.pi)) < max(yaw_tol, 1e-12)


@settings(max_examples=200, deadline=None)
@given(unit_quaternions())
def test_matrix_agrees_with_scipy(q):
    scipy_r = Rotation.from_quat(q.xyzw)  # scipy is scalar last, like ROS
    np.testing.assert_allclose(q.to_matrix(), scipy_r.as_matrix(), atol=1e-14)
    back = Rotation.from_matrix(q.to_matrix()).as_quat(canonical=True)
    np.testing.assert_allclose(Quaternion.from_matrix(q.to_matrix()).canonical().xyzw, back,
                               atol=1e-14)


def half_turn_arcs(a: Quaternion, b: Quaternion, t: float) -> list[Quaternion]:
    """Return the rotations at ``t`` along both ways round from a to b (a half turn apart)."""
    ra = Rotation.from_quat(a.xyzw)
    rv = (ra.inv() * Rotation.from_quat(b.xyzw)).as_rotvec()  # angle pi (to ~1e-12)
    angle = float(np.linalg.norm(rv))
    other = -rv / angle * (2.0 * math.pi - angle)  # the same end rotation, the other way round
    return [Quaternion.from_xyzw(*(ra * Rotation.from_rotvec(t * w)).as_quat())
            for w in (rv, other)]


@settings(max_examples=100, deadline=None)
@given(unit_quaternions(), unit_quaternions(), st.floats(0.0, 1.0))
# The half-turn ties hypothesis found (a . b = 0: both ways round are shortest), every run.
@example(Quaternion(0, 0, 0, 1), Quaternion(1, 0, 0, 0), 0.5)
@example(Quaternion(1, 0, 0, 0), Quaternion(0, 0, 0, 1), 0.5)
@example(Quaternion(0, 1, 0, 0), Quaternion(0, 0, 1, 0), 0.25)
def test_slerp_agrees_with_scipy(a, b, t):
    if a.dot(b) < 0:
        b = -b  # scipy's Slerp does not flip; compare on the short arc
    got = [a.slerp(b, t), a.slerp(-b, t)]  # shortest path either way
    if abs(a.dot(b)) > 1e-12:
        ref = Slerp([0.0, 1.0], Rotation.from_quat([a.xyzw, b.xyzw]))([t]).as_quat()[0]
        for q in got:
            assert q.isclose(Quaternion.from_xyzw(*ref), 1e-12), (q, ref)
    else:
        # A half turn has two shortest arcs, and which one scipy's rotation vector (or the sign
        # of a zero scalar part here) picks is a tie: each result must be one of the two.
        arcs = half_turn_arcs(a, b, t)
        for q in got:
            assert any(q.isclose(arc, 1e-12) for arc in arcs), (q, arcs)


def test_slerp_endpoints_and_midpoint():
    a = Quaternion.from_axis_angle([0, 0, 1], 0.0)
    b = Quaternion.from_axis_angle([0, 0, 1], 1.0)
    assert a.slerp(b, 0.0).isclose(a, 1e-15)
    assert a.slerp(b, 1.0).isclose(b, 1e-15)
    assert a.slerp(b, 0.5).isclose(Quaternion.from_axis_angle([0, 0, 1], 0.5), 1e-15)
    assert a.slerp(a, 0.3) == a


def test_repr_round_trips():
    q = Quaternion(0.1, 0.2, -0.3, 0.4)
    assert eval(repr(q), {'Quaternion': Quaternion}) == q


@pytest.mark.parametrize('angle', [math.pi, -math.pi, math.pi - 1e-9, 1e-9, -1e-9, 0.0, 2.0])
@pytest.mark.parametrize('axis', [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [-0.3, 0.9, 0.2]])
def test_round_trips_at_pi_and_tiny_angles(axis, angle):
    q = Quaternion.from_axis_angle(axis, angle)
    R = q.to_matrix()
    back = Quaternion.from_matrix(R)
    np.testing.assert_allclose(back.to_matrix(), R, atol=1e-15)
    assert back.isclose(q, 1e-12)
    got_axis, got_angle = back.to_axis_angle()
    assert got_angle == pytest.approx(abs(angle), abs=1e-12)
    if abs(angle) > 0 and abs(angle) < math.pi - 1e-6:
        unit = np.asarray(axis, float) / np.linalg.norm(axis) * math.copysign(1.0, angle)
        np.testing.assert_allclose(got_axis, unit, atol=1e-12)
    np.testing.assert_allclose(Quaternion.from_axis_angle(got_axis, got_angle).to_matrix(), R,
                               atol=1e-15)
    rv = back.to_rotation_vector()
    assert Quaternion.from_rotation_vector(rv).isclose(q, 1e-12)
    if abs(angle) < math.pi - 1e-6:  # at pi the rotation vector's sign is a free choice
        np.testing.assert_allclose(rv, Rotation.from_matrix(R).as_rotvec(), atol=1e-12)


def test_other_constructors_and_pickle():
    import pickle
    assert Quaternion.from_wxyz([1, 0, 0, 0]) == Quaternion.identity()
    with pytest.raises(GeometryError, match='4 components'):
        Quaternion.from_wxyz([1, 0, 0])
    assert Quaternion.from_yaw(0.7).isclose(Quaternion.from_axis_angle([0, 0, 1], 0.7), 1e-15)
    assert Quaternion.from_yaw(0.7).yaw == pytest.approx(0.7, abs=1e-15)
    assert Quaternion.from_rotation_vector([0, 0, 0]) == Quaternion.identity()
    q = Quaternion(0.1, 0.2, -0.3, 0.4)
    assert pickle.loads(pickle.dumps(q)) == q
    with pytest.raises(GeometryError, match='numbers'):
        Quaternion('a', 0, 0, 0)
