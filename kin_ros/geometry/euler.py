"""Roll-pitch-yaw (fixed axes) and ZYZ Euler angles (moving axes), both directions.

- Roll-pitch-yaw: ``R = Rz(yaw) Ry(pitch) Rx(roll)``, rotations about the fixed axes x, y, z
  in that order; identical to scipy's extrinsic ``'xyz'`` and to ROS's RPY.
- ZYZ Euler: ``R = Rz(alpha) Ry(beta) Rz(gamma)``, rotations about the moving axes;
  identical to scipy's intrinsic ``'ZYZ'``.

The inverse functions return one of the two solution sets (``alternative=False``: pitch in
[-pi/2, pi/2], ZYZ beta in [0, pi]; ``alternative=True``: the other set, ZYZ beta in [-pi, 0])
as a tuple subclass that unpacks as the three angles in call order and carries
``degenerate``: True at gimbal lock (pitch = +-pi/2, ZYZ beta = k pi). There only a sum or
difference of the outer angles is determined; the functions then return the solution with
roll = 0 (RPY) or gamma = 0 (ZYZ), which reproduces R. No warning is issued unless the caller
passes ``warn=True``, which issues :class:`GimbalLockWarning`.
"""

import math
from typing import NamedTuple
import warnings

import numpy as np

from kin_ros.geometry.errors import GimbalLockWarning
from kin_ros.geometry.rotations import ROTATION_TOL, _finite_angle, rotation_floats

#: At gimbal lock when the sine of the middle angle (cos pitch, sin beta) is at most this.
#: Dropping the lost angle there moves R by at most ~2 GIMBAL_TOL, so R is still reproduced
#: to 1e-12; exactly locked matrices built in floating point have it ~1e-16.
GIMBAL_TOL = 2.5e-13


def _wrap_pi(angle: float) -> float:
    """Add pi to an angle in [-pi, pi] and wrap the result to [-pi, pi]."""
    return angle - math.pi if angle > 0.0 else angle + math.pi


class _RPY(NamedTuple):
    roll: float
    pitch: float
    yaw: float


class RPYAngles(_RPY):
    """Roll, pitch, yaw in radians; unpacks as ``roll, pitch, yaw``; ``degenerate`` at lock."""

    degenerate: bool

    def __new__(cls, roll: float, pitch: float, yaw: float, degenerate: bool = False):
        """Create the angles; ``degenerate`` marks a gimbal-lock solution."""
        self = super().__new__(cls, roll, pitch, yaw)
        self.degenerate = degenerate
        return self

    def __repr__(self) -> str:
        return (f'RPYAngles(roll={self.roll!r}, pitch={self.pitch!r}, yaw={self.yaw!r}, '
                f'degenerate={self.degenerate!r})')


class _ZYZ(NamedTuple):
    alpha: float
    beta: float
    gamma: float


class EulerZYZ(_ZYZ):
    """ZYZ Euler angles in radians; unpacks as ``alpha, beta, gamma``; ``degenerate`` at lock."""

    degenerate: bool

    def __new__(cls, alpha: float, beta: float, gamma: float, degenerate: bool = False):
        """Create the angles; ``degenerate`` marks a gimbal-lock solution."""
        self = super().__new__(cls, alpha, beta, gamma)
        self.degenerate = degenerate
        return self

    def __repr__(self) -> str:
        return (f'EulerZYZ(alpha={self.alpha!r}, beta={self.beta!r}, gamma={self.gamma!r}, '
                f'degenerate={self.degenerate!r})')


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Return ``Rz(yaw) Ry(pitch) Rx(roll)`` (3, 3); angles in radians about the fixed axes."""
    r = _finite_angle(roll, 'rpy_to_matrix: roll')
    p = _finite_angle(pitch, 'rpy_to_matrix: pitch')
    y = _finite_angle(yaw, 'rpy_to_matrix: yaw')
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array((
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
        -sp, cp * sr, cp * cr,
    )).reshape(3, 3)


def _lock(where: str, warn: bool) -> None:
    if warn:
        warnings.warn(f'{where}: gimbal lock, only the sum/difference of the outer angles is '
                      'determined; returning the solution with the last angle 0',
                      GimbalLockWarning, stacklevel=3)


def _other_pitch(pitch: float) -> float:
    """Return pi - pitch wrapped to [-pi, pi]."""
    return math.pi - pitch if pitch >= 0.0 else -math.pi - pitch


def rpy_from_floats(m: list[list[float]], alternative: bool = False,
                    warn: bool = False) -> RPYAngles:
    """Decompose a validated rotation (nested float rows) into roll, pitch, yaw."""
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = m
    cp = math.hypot(r11, r21)
    pitch = math.atan2(-r31, cp)
    if cp <= GIMBAL_TOL:
        # pitch = +-pi/2: R = Rz(yaw -+ roll) Ry(+-pi/2); take roll = 0, so column 2 is
        # Rz(yaw) e_y = (-sin yaw, cos yaw, 0). Both solution sets coincide here.
        _lock('matrix_to_rpy', warn)
        return RPYAngles(0.0, pitch, math.atan2(-r12, r22), True)
    yaw = math.atan2(r21, r11)
    # Roll from M = Ry(pitch)^T Rz(yaw)^T R = Rx(roll), consistent with the yaw just found, so
    # that R is reproduced to rounding even close to the singularity.
    cy, sy = math.cos(yaw), math.sin(yaw)
    m11 = -sy * r12 + cy * r22
    m21 = math.sin(pitch) * (cy * r12 + sy * r22) + math.cos(pitch) * r32
    roll = math.atan2(m21, m11)
    if alternative:
        return RPYAngles(_wrap_pi(roll), _other_pitch(pitch), _wrap_pi(yaw), False)
    return RPYAngles(roll, pitch, yaw, False)


def matrix_to_rpy(R: object, alternative: bool = False, *, warn: bool = False) -> RPYAngles:
    """Return ``(roll, pitch, yaw)`` in radians with ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    ``alternative=False`` gives pitch in [-pi/2, pi/2]
    (``pitch = atan2(-r31, sqrt(r11^2 + r21^2))``, ``yaw = atan2(r21, r11)``,
    ``roll = atan2(r32, r33)``); ``alternative=True`` the other set, ``pi - pitch`` with yaw
    and roll shifted by pi (all wrapped to [-pi, pi]). At gimbal lock (|pitch| = pi/2) the
    result has ``degenerate=True``, roll = 0 and the yaw that reproduces R; with ``warn=True``
    a :class:`GimbalLockWarning` is also issued. ``R`` must be orthonormal to ``ROTATION_TOL``
    (1e-6; it is re-orthonormalised), else GeometryError.
    """
    return rpy_from_floats(rotation_floats(R, 'matrix_to_rpy', ROTATION_TOL), alternative, warn)


def euler_zyz_to_matrix(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """Return ``Rz(alpha) Ry(beta) Rz(gamma)`` (3, 3); angles in radians about moving axes."""
    a = _finite_angle(alpha, 'euler_zyz_to_matrix: alpha')
    b = _finite_angle(beta, 'euler_zyz_to_matrix: beta')
    g = _finite_angle(gamma, 'euler_zyz_to_matrix: gamma')
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    cg, sg = math.cos(g), math.sin(g)
    return np.array((
        ca * cb * cg - sa * sg, -ca * cb * sg - sa * cg, ca * sb,
        sa * cb * cg + ca * sg, -sa * cb * sg + ca * cg, sa * sb,
        -sb * cg, sb * sg, cb,
    )).reshape(3, 3)


def matrix_to_euler_zyz(R: object, alternative: bool = False, *,
                        warn: bool = False) -> EulerZYZ:
    """Return ``(alpha, beta, gamma)`` in radians with ``R = Rz(alpha) Ry(beta) Rz(gamma)``.

    ``alternative=False`` is the set with beta in [0, pi]:
    ``alpha = atan2(r23, r13)``, ``beta = atan2(sqrt(r13^2 + r23^2), r33)``,
    ``gamma = atan2(r32, -r31)``; ``alternative=True`` is the second set, beta in [-pi, 0]:
    ``alpha = atan2(-r23, -r13)``, ``beta = atan2(-sqrt(r13^2 + r23^2), r33)``,
    ``gamma = atan2(-r32, r31)``. At gimbal lock (beta = k pi) the result has
    ``degenerate=True``, gamma = 0 and the alpha that reproduces R; with ``warn=True`` a
    :class:`GimbalLockWarning` is also issued. ``R`` must be orthonormal to ``ROTATION_TOL``.
    """
    m = rotation_floats(R, 'matrix_to_euler_zyz', ROTATION_TOL)
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = m
    sb = math.hypot(r13, r23)
    if sb <= GIMBAL_TOL:
        # beta = 0: R = Rz(alpha + gamma); beta = pi: R = Rz(alpha - gamma) Ry(pi). With
        # gamma = 0, column 2 of R is Rz(alpha) e_y = (-sin alpha, cos alpha, 0) in both.
        _lock('matrix_to_euler_zyz', warn)
        beta = math.atan2(-sb if alternative else sb, r33)
        return EulerZYZ(math.atan2(-r12, r22), beta, 0.0, True)
    alpha = math.atan2(r23, r13)
    beta = math.atan2(sb, r33)
    # Gamma from M = Ry(beta)^T Rz(alpha)^T R = Rz(gamma), consistent with alpha.
    ca, sa = math.cos(alpha), math.sin(alpha)
    m10 = -sa * r11 + ca * r21
    m00 = math.cos(beta) * (ca * r11 + sa * r21) - math.sin(beta) * r31
    gamma = math.atan2(m10, m00)
    if alternative:
        return EulerZYZ(_wrap_pi(alpha), -beta, _wrap_pi(gamma), False)
    return EulerZYZ(alpha, beta, gamma, False)
