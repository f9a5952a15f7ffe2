"""Quaternion ``w + x i + y j + z k`` (scalar first, as ``a + bi + cj + dk``).

ROS messages store ``x, y, z, w`` (scalar last): convert only with the explicitly named
:meth:`Quaternion.from_xyzw` and :attr:`Quaternion.xyzw`.

The class is an immutable value type over four Python floats (no numpy per call: a single
product costs about a microsecond). A unit quaternion ``q`` represents the rotation
``R(q)``; ``q`` and ``-q`` represent the same rotation (double cover): compare rotations with
:meth:`Quaternion.isclose`, while ``==`` compares components exactly.
"""

import math
from typing import Sequence

import numpy as np

from kin_ros.geometry.errors import GeometryError
from kin_ros.geometry.euler import GIMBAL_TOL, RPYAngles, rpy_from_floats
from kin_ros.geometry.rotations import (
    _finite_angle,
    as_points,
    as_vector3,
    rotate_points,
    rotation_floats,
)

_new = object.__new__

#: Products whose squared norm is within this of 1 are renormalised (unit times unit).
_RENORM_BAND = 1e-6
#: A squared norm within this of 1 counts as unit already (normalising again would only move
#: the components by an ulp, and would make ``q * identity != q``).
_UNIT_EPS = 1e-15
#: Squared norms outside this range may have lost precision to over- or underflow.
_SAFE_N2_LOW = 1e-290
_SAFE_N2_HIGH = 1e290


def _make(w: float, x: float, y: float, z: float) -> 'Quaternion':
    q = _new(Quaternion)
    q._w = w
    q._x = x
    q._y = y
    q._z = z
    return q


def _unit(w: float, x: float, y: float, z: float) -> 'Quaternion':
    n2 = w * w + x * x + y * y + z * z
    if abs(n2 - 1.0) > _UNIT_EPS:
        if not _SAFE_N2_LOW < n2 < _SAFE_N2_HIGH:
            # The squares over- or underflowed (components near 1e+-154 or beyond): scale by
            # the largest component first, so that a finite non-zero input stays a rotation.
            m = max(abs(w), abs(x), abs(y), abs(z))
            if m == 0.0:
                raise GeometryError('the zero quaternion is not a rotation')
            w, x, y, z = w / m, x / m, y / m, z / m
            n2 = w * w + x * x + y * y + z * z
        s = 1.0 / math.sqrt(n2)
        return _make(w * s, x * s, y * s, z * s)
    return _make(w, x, y, z)


def quaternion_from_floats(m: Sequence[Sequence[float]]) -> 'Quaternion':
    """Return the unit quaternion (w >= 0) of a rotation given as nested float rows (Shepperd).

    Branches on the largest of (trace, r11, r22, r33), so it stays exact at 180 degrees, where
    ``w = sqrt(1 + trace) / 2`` is 0 and dividing by ``4 w`` fails.
    """
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = m
    tr = r11 + r22 + r33
    if tr >= r11 and tr >= r22 and tr >= r33:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))  # 4 w
        w, x, y, z = 0.25 * s, (r32 - r23) / s, (r13 - r31) / s, (r21 - r12) / s
    elif r11 >= r22 and r11 >= r33:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r22 - r33, 0.0))  # 4 x
        w, x, y, z = (r32 - r23) / s, 0.25 * s, (r12 + r21) / s, (r13 + r31) / s
    elif r22 >= r33:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r11 - r33, 0.0))  # 4 y
        w, x, y, z = (r13 - r31) / s, (r12 + r21) / s, 0.25 * s, (r23 + r32) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r33 - r11 - r22, 0.0))  # 4 z
        w, x, y, z = (r21 - r12) / s, (r13 + r31) / s, (r23 + r32) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return _unit(w, x, y, z)


class Quaternion:
    """Immutable quaternion ``w + x i + y j + z k`` with Hamilton's product.

    ``Quaternion(w, x, y, z)`` stores the components as given (not normalised); zero or
    non-finite components, or a norm outside 1e-145..1e145 (its square would over- or
    underflow), raise GeometryError. Rotation methods treat ``q`` as ``q / |q|``.
    """

    __slots__ = ('_w', '_x', '_y', '_z')

    def __init__(self, w: float, x: float, y: float, z: float) -> None:
        """Create ``w + x i + y j + z k`` (scalar first)."""
        try:
            w, x, y, z = float(w), float(x), float(y), float(z)
        except (TypeError, ValueError) as exc:
            raise GeometryError(f'Quaternion(w, x, y, z): components must be numbers: {exc}') \
                from None
        if w * 0.0 + x * 0.0 + y * 0.0 + z * 0.0 != 0.0:
            raise GeometryError(
                f'Quaternion(w, x, y, z): components must be finite, got {(w, x, y, z)}')
        if w == 0.0 and x == 0.0 and y == 0.0 and z == 0.0:
            raise GeometryError('Quaternion(w, x, y, z): the zero quaternion is not a rotation')
        n2 = w * w + x * x + y * y + z * z
        if not _SAFE_N2_LOW < n2 < _SAFE_N2_HIGH:
            raise GeometryError(
                f'Quaternion(w, x, y, z): norm out of range, got {(w, x, y, z)}: its square '
                'over- or underflows a float (keep the norm within 1e-145..1e145)')
        self._w = w
        self._x = x
        self._y = y
        self._z = z

    # Components (read-only).
    @property
    def w(self) -> float:
        """Scalar part."""
        return self._w

    @property
    def x(self) -> float:
        """Coefficient of i."""
        return self._x

    @property
    def y(self) -> float:
        """Coefficient of j."""
        return self._y

    @property
    def z(self) -> float:
        """Coefficient of k."""
        return self._z

    @property
    def wxyz(self) -> np.ndarray:
        """Return the components as a new array ``[w, x, y, z]`` (scalar first)."""
        return np.array((self._w, self._x, self._y, self._z))

    @property
    def xyzw(self) -> tuple[float, float, float, float]:
        """Return the components in ROS message order ``(x, y, z, w)`` (scalar last)."""
        return (self._x, self._y, self._z, self._w)

    # Constructors.
    @classmethod
    def from_xyzw(cls, x: float, y: float, z: float, w: float) -> 'Quaternion':
        """Create from ROS message order ``x, y, z, w`` (scalar last)."""
        return cls(w, x, y, z)

    @classmethod
    def from_wxyz(cls, wxyz: Sequence[float]) -> 'Quaternion':
        """Create from a sequence ``[w, x, y, z]`` (scalar first)."""
        try:
            w, x, y, z = wxyz
        except (TypeError, ValueError):
            raise GeometryError('Quaternion.from_wxyz: expected 4 components [w, x, y, z], got '
                                f'shape {np.shape(wxyz)}') from None
        return cls(w, x, y, z)

    @classmethod
    def identity(cls) -> 'Quaternion':
        """Return the identity rotation ``1 + 0i + 0j + 0k``."""
        return _make(1.0, 0.0, 0.0, 0.0)

    @classmethod
    def from_axis_angle(cls, axis: Sequence[float], angle: float) -> 'Quaternion':
        """Rotation of ``angle`` radians about ``axis`` (any non-zero length; normalised)."""
        ax, ay, az = as_vector3(axis, 'Quaternion.from_axis_angle: axis')
        a = _finite_angle(angle, 'Quaternion.from_axis_angle')
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n == 0.0:
            raise GeometryError('Quaternion.from_axis_angle: the axis has zero length')
        s = math.sin(0.5 * a) / n
        return _unit(math.cos(0.5 * a), ax * s, ay * s, az * s)

    @classmethod
    def from_rotation_vector(cls, rotvec: Sequence[float]) -> 'Quaternion':
        """Rotation of ``|v|`` radians about ``v`` (zero vector: identity)."""
        vx, vy, vz = as_vector3(rotvec, 'Quaternion.from_rotation_vector')
        a = math.sqrt(vx * vx + vy * vy + vz * vz)
        if a == 0.0:
            return _make(1.0, 0.0, 0.0, 0.0)
        s = math.sin(0.5 * a) / a
        return _unit(math.cos(0.5 * a), vx * s, vy * s, vz * s)

    @classmethod
    def from_matrix(cls, R: object) -> 'Quaternion':
        """Return the unit quaternion (w >= 0) of rotation matrix ``R`` (Shepperd's method).

        ``R`` must be orthonormal to 1e-6 (``ROTATION_TOL``; it is re-orthonormalised), else
        GeometryError with the orthonormality error and determinant; project a matrix known
        only to a few digits with ``nearest_rotation`` first.
        """
        return quaternion_from_floats(rotation_floats(R, 'Quaternion.from_matrix'))

    @classmethod
    def from_rpy(cls, roll: float, pitch: float, yaw: float) -> 'Quaternion':
        """Return the rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` (radians, fixed axes)."""
        r = 0.5 * _finite_angle(roll, 'Quaternion.from_rpy: roll')
        p = 0.5 * _finite_angle(pitch, 'Quaternion.from_rpy: pitch')
        y = 0.5 * _finite_angle(yaw, 'Quaternion.from_rpy: yaw')
        cr, sr = math.cos(r), math.sin(r)
        cp, sp = math.cos(p), math.sin(p)
        cy, sy = math.cos(y), math.sin(y)
        return _unit(cy * cp * cr + sy * sp * sr,
                     cy * cp * sr - sy * sp * cr,
                     cy * sp * cr + sy * cp * sr,
                     sy * cp * cr - cy * sp * sr)

    @classmethod
    def from_yaw(cls, yaw: float) -> 'Quaternion':
        """Return the rotation of ``yaw`` radians about z (planar heading, REP 103)."""
        h = 0.5 * _finite_angle(yaw, 'Quaternion.from_yaw')
        return _make(math.cos(h), 0.0, 0.0, math.sin(h))

    # Algebra.
    def __mul__(self, other: 'Quaternion') -> 'Quaternion':
        """Return the Hamilton product ``self other`` (renormalised if both are unit)."""
        if not isinstance(other, Quaternion):
            return NotImplemented
        aw, ax, ay, az = self._w, self._x, self._y, self._z
        bw, bx, by, bz = other._w, other._x, other._y, other._z
        w = aw * bw - ax * bx - ay * by - az * bz
        x = aw * bx + ax * bw + ay * bz - az * by
        y = aw * by - ax * bz + ay * bw + az * bx
        z = aw * bz + ax * by - ay * bx + az * bw
        n2 = w * w + x * x + y * y + z * z
        if _UNIT_EPS < abs(n2 - 1.0) < _RENORM_BAND:
            s = 1.0 / math.sqrt(n2)
            w, x, y, z = w * s, x * s, y * s, z * s
        elif n2 == 0.0:
            raise GeometryError('Quaternion.__mul__: the product underflowed to zero')
        return _make(w, x, y, z)

    def __neg__(self) -> 'Quaternion':
        """Return ``-q`` (the same rotation)."""
        return _make(-self._w, -self._x, -self._y, -self._z)

    def conjugate(self) -> 'Quaternion':
        """Return ``w - x i - y j - z k``."""
        return _make(self._w, -self._x, -self._y, -self._z)

    def norm(self) -> float:
        """Return ``sqrt(w^2 + x^2 + y^2 + z^2)``."""
        return math.sqrt(self._w * self._w + self._x * self._x + self._y * self._y
                         + self._z * self._z)

    def normalized(self) -> 'Quaternion':
        """Return ``q / |q|`` (``q`` itself if it is unit to 1e-15)."""
        w, x, y, z = self._w, self._x, self._y, self._z
        if abs(w * w + x * x + y * y + z * z - 1.0) <= _UNIT_EPS:
            return self
        return _unit(w, x, y, z)

    def inverse(self) -> 'Quaternion':
        """Return ``q* / |q|^2`` (for a unit quaternion the conjugate: the inverse rotation)."""
        w, x, y, z = self._w, self._x, self._y, self._z
        n2 = w * w + x * x + y * y + z * z
        if abs(n2 - 1.0) <= _UNIT_EPS:
            return _make(w, -x, -y, -z)
        return _make(w / n2, -x / n2, -y / n2, -z / n2)

    def canonical(self) -> 'Quaternion':
        """Return the one of ``q``, ``-q`` with w > 0 (w = 0: first non-zero of x, y, z > 0)."""
        w, x, y, z = self._w, self._x, self._y, self._z
        if w > 0.0 or (w == 0.0 and (x > 0.0 or (x == 0.0 and (y > 0.0 or (y == 0.0
                                                                             and z > 0.0))))):
            return self
        return _make(-w, -x, -y, -z)

    def dot(self, other: 'Quaternion') -> float:
        """Return the 4D dot product of the components."""
        return (self._w * other._w + self._x * other._x + self._y * other._y
                + self._z * other._z)

    # Rotations.
    def to_matrix(self) -> np.ndarray:
        """Return the (3, 3) rotation matrix ``R(q / |q|)``."""
        w, x, y, z = self._w, self._x, self._y, self._z
        s = 2.0 / (w * w + x * x + y * y + z * z)
        xs, ys, zs = x * s, y * s, z * s
        wx, wy, wz = w * xs, w * ys, w * zs
        xx, xy, xz = x * xs, x * ys, x * zs
        yy, yz, zz = y * ys, y * zs, z * zs
        return np.array((1.0 - (yy + zz), xy - wz, xz + wy,
                         xy + wz, 1.0 - (xx + zz), yz - wx,
                         xz - wy, yz + wx, 1.0 - (xx + yy))).reshape(3, 3)

    def to_axis_angle(self) -> tuple[np.ndarray, float]:
        """Return ``(axis, angle)``: unit axis (3,) and angle in [0, pi] radians.

        ``angle = 2 atan2(|(x, y, z)|, |w|)`` (accurate near 0, where ``2 acos(w)`` loses
        digits); at angle 0 the axis is the fixed ``[1, 0, 0]``.
        """
        c = self.canonical()
        w, x, y, z = c._w, c._x, c._y, c._z
        v = math.sqrt(x * x + y * y + z * z)
        if v == 0.0:
            return np.array([1.0, 0.0, 0.0]), 0.0
        return np.array([x / v, y / v, z / v]), 2.0 * math.atan2(v, w)

    def to_rotation_vector(self) -> np.ndarray:
        """Return ``axis * angle`` (3,), angle in [0, pi] radians."""
        axis, angle = self.to_axis_angle()
        return axis * angle

    def to_rpy(self, alternative: bool = False) -> RPYAngles:
        """Return ``(roll, pitch, yaw)`` in radians as :func:`matrix_to_rpy` does."""
        return rpy_from_floats(self.to_matrix().tolist(), alternative)

    @property
    def yaw(self) -> float:
        """Return the yaw (radians, about z) of the roll-pitch-yaw decomposition.

        Equals ``to_rpy().yaw``, also at gimbal lock (where that solution has roll = 0).
        """
        w, x, y, z = self._w, self._x, self._y, self._z
        n2 = w * w + x * x + y * y + z * z
        r21, r11 = 2.0 * (w * z + x * y), w * w + x * x - y * y - z * z
        if math.hypot(r21, r11) <= GIMBAL_TOL * n2:
            return self.to_rpy().yaw
        return math.atan2(r21, r11)

    def rotate(self, p: object) -> np.ndarray:
        """Return ``q p q*`` for a point (3,) or points (N, 3) (same shape as the input)."""
        if isinstance(p, np.ndarray) and p.ndim == 2:
            return rotate_points(self.to_matrix(), as_points(p, 'Quaternion.rotate'))
        try:
            px, py, pz = as_vector3(p, 'Quaternion.rotate')
        except GeometryError:
            return rotate_points(self.to_matrix(), as_points(p, 'Quaternion.rotate'))
        return np.array(self._rotate_floats(px, py, pz))

    def _rotate_floats(self, px: float, py: float, pz: float) -> tuple[float, float, float]:
        w, x, y, z = self._w, self._x, self._y, self._z
        n2 = w * w + x * x + y * y + z * z
        if abs(n2 - 1.0) > _UNIT_EPS:
            u = _unit(w, x, y, z)
            w, x, y, z = u._w, u._x, u._y, u._z
        # p' = p + w t + v x t with t = 2 v x p.
        tx = 2.0 * (y * pz - z * py)
        ty = 2.0 * (z * px - x * pz)
        tz = 2.0 * (x * py - y * px)
        return (px + w * tx + (y * tz - z * ty),
                py + w * ty + (z * tx - x * tz),
                pz + w * tz + (x * ty - y * tx))

    def angle_to(self, other: 'Quaternion') -> float:
        """Return the angle in [0, pi] radians of the rotation taking ``self`` to ``other``."""
        r = self.normalized().conjugate() * other.normalized()
        v = math.sqrt(r._x * r._x + r._y * r._y + r._z * r._z)
        return 2.0 * math.atan2(v, abs(r._w))

    def slerp(self, other: 'Quaternion', t: float) -> 'Quaternion':
        """Spherical linear interpolation along the shortest path (t = 0: self, 1: other)."""
        t = _finite_angle(t, 'Quaternion.slerp: t')
        a = self.normalized()
        r = a.conjugate() * other.normalized()
        if r._w < 0.0:
            r = -r
        v = math.sqrt(r._x * r._x + r._y * r._y + r._z * r._z)
        if v == 0.0:
            return a
        half = math.atan2(v, r._w) * t
        s = math.sin(half) / v
        return a * _unit(math.cos(half), r._x * s, r._y * s, r._z * s)

    # Comparison and display.
    def isclose(self, other: 'Quaternion', tol: float = 1e-9) -> bool:
        """Return True if both are the same rotation to ``tol`` (q and -q are the same)."""
        a, b = self.normalized(), other.normalized()
        # min(|a - b|, |a + b|): the component distance with the better sign.
        diff = min(math.sqrt((a._w - b._w) ** 2 + (a._x - b._x) ** 2 + (a._y - b._y) ** 2
                             + (a._z - b._z) ** 2),
                   math.sqrt((a._w + b._w) ** 2 + (a._x + b._x) ** 2 + (a._y + b._y) ** 2
                             + (a._z + b._z) ** 2))
        return diff <= tol

    def __eq__(self, other: object) -> bool:
        """Return True if the components are exactly equal (use isclose for rotations)."""
        if not isinstance(other, Quaternion):
            return NotImplemented
        return (self._w == other._w and self._x == other._x and self._y == other._y
                and self._z == other._z)

    def __hash__(self) -> int:
        return hash((self._w, self._x, self._y, self._z))

    def __repr__(self) -> str:
        return f'Quaternion(w={self._w!r}, x={self._x!r}, y={self._y!r}, z={self._z!r})'

    def __reduce__(self):
        return (Quaternion, (self._w, self._x, self._y, self._z))
