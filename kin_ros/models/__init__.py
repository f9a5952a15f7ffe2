"""Kinematic motion models of wheeled vehicles (no rclpy): exact and fast.

- ``DiffDrive`` / ``SkidSteer``: wheel speeds (left, right) <-> body twist (v, w).
- ``Ackermann``: the bicycle model at the rear axle, steering for a yaw rate, wheel angles.
- ``integrate`` / ``integrate_fleet`` / ``step_pose``: step poses (x, y, yaw) with ``exact``,
  ``rk2``, ``euler``.
- ``SpeedLimiter`` / ``SpeedLimits``: velocity/acceleration/deceleration/jerk limits (NaN = off).
- ``OdometryNoise``: seeded multiplicative wheel slip.
- ``DiffDriveSimulator`` / ``AckermannSimulator``: a simulated robot's whole state,
  ``step(VelocityCommand, dt) -> SimState``; ``sim_config``: the simulators' parameters
  (specs, validation, docs tables) and configs.

Example::

    >>> from kin_ros.models import DiffDrive, integrate
    >>> DiffDrive(0.05, 0.15).inverse(0.1, 0.05)
    WheelSpeeds(left=1.925, right=2.075)
    >>> integrate((0.0, 0.0, 0.0), 0.1, 0.05, 1.0)  # one second of that turn
    Pose2D(x=0.0999..., y=0.0024..., yaw=0.05)
"""

from kin_ros.models.ackermann import (
    Ackermann,
    AckermannWheelSpeeds,
    FrontWheelAngles,
    SteeringCommand,
)
from kin_ros.models.diff_drive import BodyTwist, DiffDrive, SkidSteer, WheelSpeeds
from kin_ros.models.integrators import (
    METHODS,
    Pose2D,
    arc_pose,
    integrate,
    integrate_fleet,
    sinc,
    step_pose,
    wrap_angle,
)
from kin_ros.models.limits import SpeedLimiter, SpeedLimits
from kin_ros.models.noise import OdometryNoise
from kin_ros.models.sim_config import CommonConfig, MotionConfig, SteeringConfig
from kin_ros.models.simulator import (
    AckermannSimulator,
    DiffDriveSimulator,
    SimState,
    VehicleSimulator,
    VelocityCommand,
)

__all__ = [
    'Ackermann', 'AckermannSimulator', 'AckermannWheelSpeeds', 'BodyTwist', 'CommonConfig',
    'DiffDrive', 'DiffDriveSimulator', 'FrontWheelAngles', 'METHODS', 'MotionConfig',
    'OdometryNoise', 'Pose2D', 'SimState', 'SkidSteer', 'SpeedLimiter', 'SpeedLimits',
    'SteeringCommand', 'SteeringConfig', 'VehicleSimulator', 'VelocityCommand', 'WheelSpeeds',
    'arc_pose', 'integrate', 'integrate_fleet', 'sinc', 'step_pose', 'wrap_angle',
]
