"""Ackermann (car-like) simulator: ``ros2 run kin_ros ackermann_sim``.

The bicycle model at the rear-axle midpoint (``base_link``). ``cmd_mode: yaw_rate`` (default)
reads ``angular.z`` as the yaw rate and steers for it; ``cmd_mode: steering_angle`` reads it
as the steering angle (rad). The steering moves at most ``max_steering_rate``. The simulation
is ``kin_ros.models.AckermannSimulator``; parameters and topics: ``docs/simulators.md``.
Example::

    ackermann_sim --ros-args -p wheelbase:=2.5 -p track_width:=1.5 -p max_steering_angle:=0.6
"""

from __future__ import annotations

from typing import Any, Sequence

from visualization_msgs.msg import Marker

from kin_ros.models import Ackermann, AckermannSimulator, MotionConfig, SimState, SteeringConfig
from kin_ros.models.sim_config import ACKERMANN_PARAMETERS, CMD_MODES
from kin_ros.nodes.runtime import run_node
from kin_ros.nodes.sim_base import VehicleSim
from kin_ros.ros.conversions import box_marker

__all__ = ['AckermannSim', 'CMD_MODES', 'JOINTS', 'main']

BODY_RGBA = (0.9, 0.4, 0.1, 0.6)
WHEEL_RGBA = (0.1, 0.1, 0.1, 0.9)
STEERED_RGBA = (0.8, 0.1, 0.1, 0.9)
JOINTS = AckermannSimulator.JOINT_NAMES


class AckermannSim(VehicleSim):
    """A car-like robot: bicycle kinematics, steering-angle limit and steering-rate limit."""

    DEFAULT_NAME = 'ackermann_sim'
    MODEL_PARAMETERS = ACKERMANN_PARAMETERS

    def build_simulator(self, values: dict[str, Any]) -> AckermannSimulator:
        """Build the Ackermann model and its simulator."""
        model = Ackermann(float(values['wheelbase']), float(values['max_steering_angle']),
                          float(values['track_width']), float(values['wheel_radius']))
        self._told_in_place = False
        return AckermannSimulator(model, self.config.motion, SteeringConfig.from_values(values))

    def check_runtime(self, values: dict[str, Any]) -> SteeringConfig:
        """Validate ``max_steering_rate`` and ``cmd_mode`` (raise ValueError)."""
        return SteeringConfig.from_values(values)

    def apply_runtime(self, motion: MotionConfig, extra: SteeringConfig) -> None:
        """Hand the new settings to the simulator."""
        self.sim.configure(motion, extra)

    def note_state(self, state: SimState) -> None:
        """Say once that a car cannot turn in place."""
        if state.turn_in_place_refused and not self._told_in_place:
            w = self._last_command.angular_z if self._last_command else 0.0
            self.get_logger().warning(
                'a car cannot turn in place: cmd_vel with linear.x = 0 and angular.z '
                f'= {w:g} only holds the steering (said once)')
            self._told_in_place = True

    def describe_model(self) -> str:
        """Describe the geometry for the start-up log."""
        m = self.sim.model
        return (f'ackermann: wheelbase {m.wheelbase:g} m, track {m.track_width:g} m, steering '
                f'limit {m.max_steering_angle:g} rad (min radius {m.min_turning_radius:.3g} m), '
                f'cmd_mode {self.sim.steering_config.cmd_mode}')

    def markers(self, stamp_ns: int, state: SimState) -> list[Marker]:
        """Return the body footprint, the rear wheels and the steered front wheels."""
        m = self.sim.model
        frame = self.config.base_frame
        wb, half, r = m.wheelbase, 0.5 * m.track_width, m.wheel_radius
        length = 1.4 * wb
        wheel = (2 * r, max(0.3 * r, 0.01), 2 * r)
        out = [box_marker('footprint', 0, frame, stamp_ns, (0.5 * wb, 0.0, r), 0.0,
                          (length, 2 * half * 0.9, 0.5 * r), BODY_RGBA)]
        left, right = m.front_wheel_angles(state.steering_angle)
        out.append(box_marker('wheels', 0, frame, stamp_ns, (0.0, half, r), 0.0, wheel,
                              WHEEL_RGBA))
        out.append(box_marker('wheels', 1, frame, stamp_ns, (0.0, -half, r), 0.0, wheel,
                              WHEEL_RGBA))
        out.append(box_marker('steered_wheels', 0, frame, stamp_ns, (wb, half, r), left, wheel,
                              STEERED_RGBA))
        out.append(box_marker('steered_wheels', 1, frame, stamp_ns, (wb, -half, r), right,
                              wheel, STEERED_RGBA))
        return out


def main(args: Sequence[str] | None = None) -> int:
    """Run ``ackermann_sim`` (exit status 2 on invalid parameters)."""
    # One thread: the step polls cmd_vel itself, and a thread pool's hand-off between the
    # timer and its callback is what made the period jitter (bench/sims.py).
    return run_node(AckermannSim, args, 'ackermann_sim', threads=1)


if __name__ == '__main__':
    raise SystemExit(main())
