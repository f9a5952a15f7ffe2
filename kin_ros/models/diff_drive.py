"""Differential-drive and skid-steer kinematics (REP 103 body axes).

``v`` is the forward speed of the axle midpoint (m/s), ``w`` the yaw rate (rad/s, positive
counter-clockwise), wheel speeds are angular (rad/s, positive rolls the robot forward).
Wheels are always given left first, then right: ``WheelSpeeds(left, right)``, the order of
the simulators' joints ``[left_wheel_joint, right_wheel_joint]``; ``forward`` takes them by
keyword only, so a call cannot swap them.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple


class BodyTwist(NamedTuple):
    """Planar body twist: forward speed ``v`` (m/s) and yaw rate ``w`` (rad/s)."""

    v: float
    w: float


class WheelSpeeds(NamedTuple):
    """Angular speeds of the left and right wheels (rad/s), in joint order."""

    left: float
    right: float


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f'{name} must be a positive finite number of metres, not {value}')
    return value


@dataclass(frozen=True)
class DiffDrive:
    """Two coupled wheel sides of radius ``wheel_radius`` (m), ``wheel_separation`` (m) apart.

    ``forward`` turns wheel speeds into the body twist, ``inverse`` a desired twist into wheel
    speeds. Example: R = 0.05 m, L = 0.15 m, v = 0.1 m/s, w = 0.05 rad/s needs
    ``WheelSpeeds(left=1.925, right=2.075)`` rad/s.
    """

    wheel_radius: float
    wheel_separation: float

    def __post_init__(self) -> None:
        _positive('wheel_radius', self.wheel_radius)
        _positive('wheel_separation', self.wheel_separation)

    @property
    def effective_separation(self) -> float:
        """Track width (m) that relates wheel-speed difference to yaw rate."""
        return float(self.wheel_separation)

    def forward(self, *, left: float, right: float) -> BodyTwist:
        """Return the body twist for wheel speeds (rad/s): v = R/2 (wR + wL), w = R/L (wR - wL).

        Keyword-only (``forward(left=..., right=...)``); ``forward(**speeds._asdict())`` takes
        a ``WheelSpeeds``.
        """
        r = self.wheel_radius
        return BodyTwist(0.5 * r * (right + left), r * (right - left) / self.effective_separation)

    def inverse(self, v: float, w: float) -> WheelSpeeds:
        """Return the wheel speeds (rad/s, left then right) that drive (v m/s, w rad/s)."""
        half = 0.5 * w * self.effective_separation
        return WheelSpeeds((v - half) / self.wheel_radius, (v + half) / self.wheel_radius)


@dataclass(frozen=True)
class SkidSteer(DiffDrive):
    """Skid steering: a differential drive whose wheels slip sideways when it turns.

    The lateral slip makes the robot turn slower than its geometric track suggests; the
    usual first-order model replaces the track by an effective one,
    ``wheel_separation * wheel_separation_multiplier`` (ros2_controllers' name; >= 1 for skid
    steer, typically 1.2 to 2 depending on wheel base and ground).
    """

    wheel_separation_multiplier: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _positive('wheel_separation_multiplier', self.wheel_separation_multiplier)

    @property
    def effective_separation(self) -> float:
        """Effective track width (m): the geometric track times the slip multiplier."""
        return float(self.wheel_separation * self.wheel_separation_multiplier)
