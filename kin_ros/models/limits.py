"""Velocity, acceleration, deceleration and jerk limits for one command channel.

The same semantics as ros2_controllers' ``SpeedLimiter``: every limit is optional and NaN
turns it off. ``max_acceleration`` bounds how fast ``|v|`` grows, ``max_deceleration`` how
fast it shrinks (both magnitudes: the sign is ignored, so ros2_controllers' negative
``max_deceleration`` values work too), ``max_jerk`` bounds the change of acceleration.
Units follow the channel (m/s, m/s^2, m/s^3 for ``linear.x``; rad/s... for ``angular.z``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

NAN = math.nan


def _on(value: float) -> bool:
    return not math.isnan(value)


@dataclass(frozen=True)
class SpeedLimits:
    """Limits of one channel; NaN means no limit."""

    min_velocity: float = NAN
    max_velocity: float = NAN
    max_acceleration: float = NAN
    max_deceleration: float = NAN
    max_jerk: float = NAN

    def __post_init__(self) -> None:
        for name in ('max_acceleration', 'max_deceleration', 'max_jerk'):
            value = getattr(self, name)
            if _on(value) and abs(value) == 0.0:
                raise ValueError(f'{name} = 0 would freeze the channel: use NaN to disable it')
        if _on(self.min_velocity) and _on(self.max_velocity) \
                and self.min_velocity > self.max_velocity:
            raise ValueError(f'min_velocity {self.min_velocity} > max_velocity '
                             f'{self.max_velocity}')

    def clamp_velocity(self, v: float) -> float:
        """Clamp ``v`` into [min_velocity, max_velocity] (the limits that are on)."""
        if _on(self.max_velocity) and v > self.max_velocity:
            v = self.max_velocity
        if _on(self.min_velocity) and v < self.min_velocity:
            v = self.min_velocity
        return v


def limit_acceleration(v: float, v0: float, dt: float, limits: SpeedLimits) -> float:
    """Return ``v`` moved toward ``v0`` so that the change over ``dt`` respects the limits."""
    dv = v - v0
    speeding_up = v0 == 0.0 or (dv > 0.0) == (v0 > 0.0)
    bound = limits.max_acceleration if speeding_up else limits.max_deceleration
    if _on(bound):
        step = abs(bound) * dt
        dv = max(-step, min(step, dv))
    return v0 + dv


def limit_jerk(v: float, v0: float, v1: float, dt: float, limits: SpeedLimits) -> float:
    """Return ``v`` so that the acceleration changes at most ``max_jerk * dt`` per step.

    ``v0`` is the previous output, ``v1`` the one before it; steps are assumed ``dt`` apart.
    """
    if not _on(limits.max_jerk) or dt <= 0.0:
        return v
    dv = v - v0
    dv0 = v0 - v1
    bound = abs(limits.max_jerk) * dt * dt
    dda = max(-bound, min(bound, dv - dv0))
    return v0 + dv0 + dda


class SpeedLimiter:
    """Stateful limiter: ``step(command, dt)`` returns the limited velocity and remembers it."""

    def __init__(self, limits: SpeedLimits | None = None, initial: float = 0.0) -> None:
        self.limits = limits or SpeedLimits()
        self.reset(initial)

    @property
    def limits(self) -> SpeedLimits:
        """Return the limits in force (assign new ones at any time; the history is kept)."""
        return self._limits

    @limits.setter
    def limits(self, limits: SpeedLimits) -> None:
        self._limits = limits
        self._unlimited = all(math.isnan(getattr(limits, f)) for f in (
            'min_velocity', 'max_velocity', 'max_acceleration', 'max_deceleration', 'max_jerk'))

    def reset(self, value: float = 0.0) -> None:
        """Forget the history: the channel is at ``value`` and not accelerating."""
        self._v0 = float(value)
        self._v1 = float(value)

    @property
    def value(self) -> float:
        """Return the last limited velocity."""
        return self._v0

    def step(self, command: float, dt: float) -> float:
        """Limit ``command`` for a step of ``dt`` seconds: velocity, then jerk and acceleration."""
        lim = self._limits
        if self._unlimited:   # every limit off: the command passes (the common case)
            v = float(command) if dt > 0.0 else self._v0
            self._v1, self._v0 = self._v0, v
            return v
        v = lim.clamp_velocity(float(command))
        if dt > 0.0:
            v = limit_jerk(v, self._v0, self._v1, dt, lim)
            v = limit_acceleration(v, self._v0, dt, lim)
            v = lim.clamp_velocity(v)
        else:
            v = self._v0
        self._v1, self._v0 = self._v0, v
        return v
