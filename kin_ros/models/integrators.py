"""Integrate a planar pose (x, y, yaw) under a body twist (v, w) held constant over ``dt``.

Three methods, each for one pose (floats) or a whole fleet at once (numpy arrays):

- ``exact``: the arc that a constant twist really drives. Written as
  ``dx = v dt cos(yaw + w dt / 2) sinc(w dt / 2)`` (and ``sin`` for ``dy``), which equals the
  arc formula ``(v / w)(sin(yaw + w dt) - sin yaw)`` but has no cancellation as ``w -> 0``:
  ``sinc`` switches to its series below a threshold, so the straight-line limit
  ``dx = v dt cos(yaw)`` comes out with full precision (the formula over ``w`` loses every
  digit as ``w -> 0``, and the straight line is ``x += v dt cos(yaw)``,
  ``y += v dt sin(yaw)``).
- ``rk2``: the midpoint rule (heading at ``yaw + w dt / 2``), as ros2_controllers' odometry.
- ``euler``: the first-order discrete model (heading at the start of the step).

Units: metres, radians, seconds; ``v`` in m/s along the body x axis, ``w`` in rad/s about z.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

METHODS = ('exact', 'rk2', 'euler')
_TWO_PI = 2.0 * math.pi
# Below this |u| the series 1 - u^2/6 + u^4/120 equals sin(u)/u to the last bit.
_SINC_SERIES_BELOW = 1e-3


class Pose2D(NamedTuple):
    """A planar pose: position (x, y) in metres and heading ``yaw`` in radians."""

    x: float
    y: float
    yaw: float


def wrap_angle(angle, out: np.ndarray | None = None):
    """Wrap an angle (radians, float or array) into [-pi, pi].

    With an array, ``out`` (which may be ``angle`` itself) receives the result.
    """
    if isinstance(angle, float | int):
        return math.remainder(angle, _TWO_PI)
    angle = np.asarray(angle, dtype=float)
    turns = np.round(angle / _TWO_PI)
    turns *= _TWO_PI
    return np.subtract(angle, turns, out=out)


def _sinc_scalar(u: float) -> float:
    """Return sin(u) / u (1 at u = 0) without cancellation."""
    if abs(u) < _SINC_SERIES_BELOW:
        u2 = u * u
        return 1.0 - u2 / 6.0 + u2 * u2 / 120.0
    return math.sin(u) / u


def sinc(u):
    """Return sin(u) / u, 1 at u = 0 (unnormalised sinc), for floats or arrays."""
    if isinstance(u, float | int):
        return _sinc_scalar(float(u))
    return _sinc_array(np.asarray(u, dtype=float))


def _sinc_array(u: np.ndarray) -> np.ndarray:
    """``sinc`` of a float array: sin(u) / u, and the series where |u| is small."""
    flat = u.reshape(-1)
    with np.errstate(divide='ignore', invalid='ignore'):
        out = np.sin(flat)
        out /= flat
    small = np.abs(flat) < _SINC_SERIES_BELOW
    if small.any():
        u2 = flat[small] * flat[small]
        out[small] = 1.0 - u2 / 6.0 + u2 * u2 / 120.0
    return out.reshape(u.shape)


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ValueError(f'unknown integration method {method!r}: use one of {METHODS}')


def _chord(yaw, v, dyaw, dt, method: str):
    """Return (length, heading) of the straight step from the old to the new position.

    ``exact``: the chord of the arc, ``v dt sinc(w dt / 2)`` along ``yaw + w dt / 2``;
    ``rk2``: ``v dt`` along the midpoint heading; ``euler``: ``v dt`` along ``yaw``. Works on
    floats and on numpy arrays alike.
    """
    if method == 'exact':
        half = 0.5 * dyaw
        return v * dt * sinc(half), yaw + half
    if method == 'rk2':
        return v * dt, yaw + 0.5 * dyaw
    return v * dt, yaw


def _integrate_scalar(x: float, y: float, yaw: float, v: float, w: float, dt: float,
                      method: str) -> Pose2D:
    dyaw = w * dt
    dist, heading = _chord(yaw, v, dyaw, dt, method)
    return Pose2D(x + dist * math.cos(heading), y + dist * math.sin(heading),
                  math.remainder(yaw + dyaw, _TWO_PI))


def step_pose(pose: tuple[float, float, float], v: float, w: float, dt: float,
              method: str = 'exact') -> Pose2D:
    """Advance one pose (x m, y m, yaw rad) by (v m/s, w rad/s) for ``dt`` s; floats only.

    The scalar path of ``integrate`` without numpy (the simulators' step); ``yaw`` is wrapped.
    """
    if method not in METHODS:
        _check_method(method)
    x, y, yaw = pose
    return _integrate_scalar(x, y, yaw, v, w, dt, method)


def integrate(pose, v, w, dt: float, method: str = 'exact'):
    """Advance ``pose`` = (x, y, yaw) by the twist (v, w) held for ``dt`` seconds.

    With floats (a pose of three numbers and scalar ``v``, ``w``) the result is a ``Pose2D``.
    With arrays (``pose`` of shape (N, 3), ``v`` and ``w`` scalars or shape (N,)) the whole
    fleet steps at once and the result is a new (N, 3) array. ``yaw`` is wrapped into
    [-pi, pi]. ``dt`` may be negative (integrates backwards) for ``exact``.
    """
    _check_method(method)
    arr = np.asarray(pose, dtype=float)
    if arr.shape == (3,) and np.ndim(v) == 0 and np.ndim(w) == 0:
        return _integrate_scalar(float(arr[0]), float(arr[1]), float(arr[2]), float(v),
                                 float(w), float(dt), method)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f'pose must have shape (3,) or (N, 3), not {arr.shape}')
    return integrate_fleet(arr, v, w, dt, method)


def integrate_fleet(poses: np.ndarray, v, w, dt, method: str = 'exact',
                    out: np.ndarray | None = None) -> np.ndarray:
    """Step N poses (array (N, 3): x, y, yaw) by twists ``v``, ``w`` (scalars or (N,)).

    ``dt`` may be a scalar or an (N,) array. Writes into ``out`` when given (it may be
    ``poses`` itself for an in-place step) and returns it.
    """
    _check_method(method)
    poses = np.asarray(poses, dtype=float)
    if out is None:
        out = np.empty_like(poses)
    yaw = poses[:, 2]
    dyaw = np.asarray(w, dtype=float) * dt
    dist, heading = _chord(yaw, np.asarray(v, dtype=float), dyaw, dt, method)
    # Column by column, each one's inputs read before it is written (``out`` may be ``poses``).
    along = np.cos(heading)
    along *= dist
    np.add(poses[:, 0], along, out=out[:, 0])
    np.sin(heading, out=along)
    along *= dist
    np.add(poses[:, 1], along, out=out[:, 1])
    np.add(yaw, dyaw, out=out[:, 2])
    wrap_angle(out[:, 2], out=out[:, 2])
    return out


def arc_pose(pose, v: float, w: float, t: float) -> Pose2D:
    """Return the closed-form pose after driving (v, w) for ``t`` seconds from ``pose``.

    The same arc ``exact`` follows, evaluated in one piece; a reference for tests and tools.
    """
    return _integrate_scalar(float(pose[0]), float(pose[1]), float(pose[2]), float(v),
                             float(w), float(t), 'exact')
