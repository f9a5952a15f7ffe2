"""Differential-drive (and skid-steer) simulator: ``ros2 run kin_ros diff_drive_sim``.

Drive it with ``cmd_vel`` (``geometry_msgs/Twist``, or ``TwistStamped`` with
``use_stamped_vel``); it publishes ``odom``, ``joint_states`` (``left_wheel_joint``,
``right_wheel_joint``) and ``odom -> base_link`` on ``/tf``. The simulation is
``kin_ros.models.DiffDriveSimulator``; parameters and topics: ``docs/simulators.md``.
Example::

    diff_drive_sim --ros-args -p wheel_radius:=0.05 -p wheel_separation:=0.15
"""

from __future__ import annotations

from typing import Any, Sequence

from visualization_msgs.msg import Marker

from kin_ros.models import DiffDrive, DiffDriveSimulator, SimState, SkidSteer
from kin_ros.models.sim_config import DIFF_DRIVE_PARAMETERS
from kin_ros.nodes.runtime import run_node
from kin_ros.nodes.sim_base import VehicleSim
from kin_ros.ros.conversions import box_marker

__all__ = ['DiffDriveSim', 'main']

BODY_RGBA = (0.2, 0.5, 0.9, 0.6)
WHEEL_RGBA = (0.1, 0.1, 0.1, 0.9)


class DiffDriveSim(VehicleSim):
    """A differential-drive robot integrating its body twist; skid steer via the multiplier."""

    DEFAULT_NAME = 'diff_drive_sim'
    MODEL_PARAMETERS = DIFF_DRIVE_PARAMETERS

    def build_simulator(self, values: dict[str, Any]) -> DiffDriveSimulator:
        """Build the DiffDrive (or SkidSteer when the multiplier is not 1) simulator."""
        mult = float(values['wheel_separation_multiplier'])
        r, sep = float(values['wheel_radius']), float(values['wheel_separation'])
        model = DiffDrive(r, sep) if mult == 1.0 else SkidSteer(r, sep, mult)
        return DiffDriveSimulator(model, self.config.motion)

    def describe_model(self) -> str:
        """Describe the geometry for the start-up log."""
        m = self.sim.model
        kind = 'skid steer' if isinstance(m, SkidSteer) else 'diff drive'
        return (f'{kind}: wheel_radius {m.wheel_radius:g} m, wheel_separation '
                f'{m.wheel_separation:g} m (effective {m.effective_separation:g} m)')

    def markers(self, stamp_ns: int, state: SimState) -> list[Marker]:
        """Return the body footprint and both wheels, in the base frame."""
        r, sep = self.sim.model.wheel_radius, self.sim.model.wheel_separation
        frame = self.config.base_frame
        length, width = max(1.2 * sep, 3.0 * r), 0.8 * sep
        wheel_width = max(0.15 * sep, 0.01)
        out = [box_marker('footprint', 0, frame, stamp_ns, (0.0, 0.0, r), 0.0,
                          (length, width, 0.5 * r), BODY_RGBA)]
        for i, side in enumerate((1.0, -1.0)):
            out.append(box_marker('wheels', i, frame, stamp_ns, (0.0, side * sep / 2, r), 0.0,
                                  (2 * r, wheel_width, 2 * r), WHEEL_RGBA))
        return out


def main(args: Sequence[str] | None = None) -> int:
    """Run ``diff_drive_sim`` (exit status 2 on invalid parameters)."""
    # One thread: the step polls cmd_vel itself, and a thread pool's hand-off between the
    # timer and its callback is what made the period jitter (bench/sims.py).
    return run_node(DiffDriveSim, args, 'diff_drive_sim', threads=1)


if __name__ == '__main__':
    raise SystemExit(main())
