"""Rigid transforms: ``T_a_b`` maps coordinates in frame b into frame a.

``T_a_b = Transform(rotation=q_a_b, translation=p_a_b)`` where ``q_a_b`` is the orientation of
frame b in frame a and ``p_a_b`` the origin of b in a (metres), so that
``p_a = R(q_a_b) p_b + p_a_b``. Chaining cancels diagonally: ``T_a_c = T_a_b * T_b_c``.
"""

import math
from typing import Sequence

import numpy as np

from kin_ros.geometry.errors import GeometryError
from kin_ros.geometry.quaternion import Quaternion, _make, quaternion_from_floats
from kin_ros.geometry.rotations import (
    ROTATION_TOL,
    _finite_angle,
    as_matrix,
    as_points,
    as_vector3,
    rotate_points,
    rotation_floats,
)

_new = object.__new__


def _transform(q: Quaternion, t: tuple[float, float, float]) -> 'Transform':
    tf = _new(Transform)
    tf._q = q
    tf._t = t
    tf._ta = None
    return tf


class Transform:
    """Immutable rigid transform ``T_a_b``: a unit rotation and a translation (metres).

    ``Transform(rotation, translation)``: ``rotation`` is a :class:`Quaternion` (normalised
    here), ``translation`` a 3-vector (default zero).
    """

    __slots__ = ('_q', '_t', '_ta')

    def __init__(self, rotation: Quaternion | None = None,
                 translation: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> None:
        """Create ``T_a_b`` from the orientation of b in a and the origin of b in a."""
        if rotation is None:
            q = _make(1.0, 0.0, 0.0, 0.0)
        elif isinstance(rotation, Quaternion):
            q = rotation.normalized()
        else:
            raise GeometryError(
                'Transform: rotation must be a Quaternion, got '
                f'{type(rotation).__name__} (use Transform.from_rotation_matrix for a matrix)')
        self._q = q
        self._t = as_vector3(translation, 'Transform: translation')
        self._ta = None

    # Constructors.
    @classmethod
    def identity(cls) -> 'Transform':
        """Return the identity transform."""
        return _transform(_make(1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    @classmethod
    def from_rotation_matrix(cls, R: object,
                             t: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> 'Transform':
        """Create from a (3, 3) rotation (orthonormal to 1e-6) and a translation."""
        q = quaternion_from_floats(rotation_floats(R, 'Transform.from_rotation_matrix: R'))
        return _transform(q, as_vector3(t, 'Transform.from_rotation_matrix: t'))

    @classmethod
    def from_matrix(cls, T: object, tol: float = ROTATION_TOL) -> 'Transform':
        """Create from a (4, 4) homogeneous matrix ``[[R, t], [0 0 0 1]]``.

        ``R`` must be orthonormal to ``tol`` and the last row ``[0, 0, 0, 1]`` to ``tol``.
        """
        arr = as_matrix(T, (4, 4), 'Transform.from_matrix')
        bottom = arr[3]
        if np.abs(bottom - (0.0, 0.0, 0.0, 1.0)).max() > tol:
            raise GeometryError(
                f'Transform.from_matrix: last row must be [0, 0, 0, 1], got {bottom.tolist()}')
        q = quaternion_from_floats(rotation_floats(arr[:3, :3], 'Transform.from_matrix', tol))
        return _transform(q, tuple(arr[:3, 3].tolist()))

    @classmethod
    def from_pose2d(cls, x: float, y: float, yaw: float) -> 'Transform':
        """Create a planar pose (REP 103): position (x, y) metres, heading ``yaw`` radians."""
        q = Quaternion.from_yaw(yaw)
        return _transform(q, as_vector3((x, y, 0.0), 'Transform.from_pose2d'))

    # Accessors.
    @property
    def rotation(self) -> Quaternion:
        """Return the unit orientation ``q_a_b`` of frame b in frame a."""
        return self._q

    @property
    def translation(self) -> np.ndarray:
        """Return the origin of b in a, metres: a read-only float array (3,)."""
        ta = self._ta
        if ta is None:
            ta = np.array(self._t)
            ta.flags.writeable = False
            self._ta = ta
        return ta

    @property
    def yaw(self) -> float:
        """Return the heading about z in radians (the yaw of the roll-pitch-yaw angles)."""
        return self._q.yaw

    def to_pose2d(self) -> tuple[float, float, float]:
        """Return ``(x, y, yaw)``: the planar part (metres, radians)."""
        return (self._t[0], self._t[1], self._q.yaw)

    def rotation_matrix(self) -> np.ndarray:
        """Return the (3, 3) rotation matrix ``R_a_b``."""
        return self._q.to_matrix()

    def matrix(self) -> np.ndarray:
        """Return the (4, 4) homogeneous matrix ``[[R, t], [0, 0, 0, 1]]``."""
        m = np.eye(4)
        m[:3, :3] = self._q.to_matrix()
        m[:3, 3] = self._t
        return m

    # Group operations.
    def __mul__(self, other: 'Transform') -> 'Transform':
        """Return ``T_a_c = T_a_b * T_b_c``: ``R = R1 R2``, ``t = R1 t2 + t1``."""
        if not isinstance(other, Transform):
            return NotImplemented
        q = self._q
        rx, ry, rz = q._rotate_floats(*other._t)
        tx, ty, tz = self._t
        return _transform(q * other._q, (rx + tx, ry + ty, rz + tz))

    def inverse(self) -> 'Transform':
        """Return ``T_b_a``: ``R^T`` and ``-R^T t``."""
        qi = self._q.conjugate()
        x, y, z = qi._rotate_floats(*self._t)
        return _transform(qi, (-x, -y, -z))

    # Acting on points and directions.
    def apply_point(self, p: object) -> np.ndarray:
        """Return ``R p + t`` for a point (3,) or points (N, 3) given in frame b, in frame a."""
        if isinstance(p, np.ndarray) and p.ndim == 2:
            return self.apply(p)
        try:
            px, py, pz = as_vector3(p, 'Transform.apply_point')
        except GeometryError:
            return self.apply(p)
        x, y, z = self._q._rotate_floats(px, py, pz)
        tx, ty, tz = self._t
        return np.array((x + tx, y + ty, z + tz))

    def apply_direction(self, d: object) -> np.ndarray:
        """Return ``R d`` (directions are not translated) for (3,) or (N, 3)."""
        return self._q.rotate(d)

    def apply(self, points: object) -> np.ndarray:
        """Return ``R p + t`` for every row of an (N, 3) array (a (3,) input gives (3,)).

        Blocked BLAS products with the translation added while each block is in cache;
        rows are not scanned for NaN (NaN in, NaN out).
        """
        single = isinstance(points, (np.ndarray, list, tuple)) and np.ndim(points) == 1
        out = rotate_points(self._q.to_matrix(), as_points(points, 'Transform.apply'), self._t)
        return out[0] if single else out

    def interpolate(self, other: 'Transform', t: float) -> 'Transform':
        """Interpolate: lerp of translations, slerp of rotations (t = 0: self, 1: other)."""
        t = _finite_angle(t, 'Transform.interpolate: t')
        a, b = self._t, other._t
        trans = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t)
        return _transform(self._q.slerp(other._q, t), trans)

    # Comparison and display.
    def isclose(self, other: 'Transform', tol: float = 1e-9) -> bool:
        """Return True if rotations agree to ``tol`` (q ~ -q) and translations to ``tol`` m."""
        return self._q.isclose(other._q, tol) and math.dist(self._t, other._t) <= tol

    def __eq__(self, other: object) -> bool:
        """Return True if rotation components and translations are exactly equal."""
        if not isinstance(other, Transform):
            return NotImplemented
        return self._q == other._q and self._t == other._t

    def __hash__(self) -> int:
        return hash((self._q, self._t))

    def __repr__(self) -> str:
        return f'Transform(rotation={self._q!r}, translation={list(self._t)!r})'

    def __reduce__(self):
        return (Transform, (self._q, self._t))
