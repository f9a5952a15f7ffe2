"""A robot of a fleet (``kin_ros.nodes.fleet_sim``): a simulator node the fleet steps.

Each is a node of its own with every parameter, descriptor and refusal of a single
``diff_drive_sim`` / ``ackermann_sim`` and its topics; its ``cmd_vel`` and ``initialpose``
are polled by the fleet (``PolledGroup``), its messages published by the fleet as CDR bytes.
"""

from __future__ import annotations

from collections import deque
import math
import threading
from typing import Any

from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from kin_ros.models import VelocityCommand
from kin_ros.nodes.ackermann_sim import AckermannSim
from kin_ros.nodes.diff_drive_sim import DiffDriveSim
from kin_ros.nodes.fleet_cdr import cmd_vel_values
from kin_ros.nodes.sim_base import CMD_DEPTH, VehicleSim
from kin_ros.ros.rclpy_internals import PolledGroup, detach_time_source

__all__ = ['FleetRobot', 'FleetDiffDrive', 'FleetAckermann', 'ROBOT_TYPES']

# Without rclpy's default QoS-event handlers: each is a waitable that an executor polls at
# every wake-up, thousands of them in a fleet (the robots' entities never see an executor).
_NO_EVENTS_SUB = {'event_callbacks': SubscriptionEventCallbacks(use_default_callbacks=False)}
_NO_EVENTS_PUB = {'event_callbacks': PublisherEventCallbacks(use_default_callbacks=False)}


class FleetRobot:
    """A simulator node stepped by a ``FleetSim``: the single node's parameters and topics.

    Mixed in before ``DiffDriveSim`` / ``AckermannSim``: their parameter handling, teleport,
    reset and markers are reused; the timer, the per-robot ``/tf`` broadcaster and ``/clock``
    are the fleet's.
    """

    def __init__(self, node_name: str | None = None, *, lock: threading.Lock,
                 parameter_services: bool = True, **node_kwargs: Any) -> None:
        if not parameter_services:
            node_kwargs['parameter_overrides'] = [
                *node_kwargs.get('parameter_overrides', ()),
                Parameter('start_type_description_service', value=False)]
        Node.__init__(self, node_name or self.DEFAULT_NAME,
                      start_parameter_services=parameter_services, **node_kwargs)
        detach_time_source(self)   # the fleet's clock steps every robot
        values = self._declare_parameters()
        self.sim = self.build_simulator(values)
        c = self.config
        self.joint_names = [c.prefix + name for name in self.sim.JOINT_NAMES]
        self._lock = lock
        self._command: VelocityCommand | None = None
        self._last_command: VelocityCommand | None = None
        self._path: deque = deque(maxlen=c.path_length)
        self._path_last: tuple[float, float, float] | None = None
        self.layout_dirty = True
        qos = QoSProfile(depth=10)
        cmd_type = TwistStamped if c.use_stamped_vel else Twist
        polled = PolledGroup()
        self._cmd_sub = self.create_subscription(cmd_type, 'cmd_vel', self._on_cmd_vel,
                                                 QoSProfile(depth=CMD_DEPTH), raw=True,
                                                 callback_group=polled, **_NO_EVENTS_SUB)
        self._pose_sub = self.create_subscription(PoseWithCovarianceStamped, 'initialpose',
                                                  self._on_initial_pose, qos,
                                                  callback_group=polled, **_NO_EVENTS_SUB)
        self.has_services = parameter_services
        if parameter_services:   # else the fleet node's ~/reset
            self.create_service(Trigger, '~/reset', self._on_reset)
        self.odom_pub = self._publisher(Odometry, 'odom')
        self.joint_pub = self._publisher(JointState, 'joint_states')
        self.truth_pub = (self._publisher(Odometry, 'ground_truth')
                          if self.sim.has_ground_truth else None)
        self.path_pub = None     # created when publish_path / publish_markers are on
        self.marker_pub = None
        self._build_messages()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_on_set_parameters_callback(self._refuse_clock_change)

    def on_cmd_vel_raw(self, data: bytes, info: Any = None) -> None:
        """Take a ``cmd_vel`` as CDR bytes: ``_on_cmd_vel`` without building the message."""
        v, w = cmd_vel_values(data, self.config.use_stamped_vel)
        if math.isfinite(v) and math.isfinite(w):
            self._command = self._last_command = VelocityCommand(v, w)
        else:   # the single simulator's warning
            self._on_cmd_vel(deserialize_message(data, self._cmd_sub.msg_type))

    def _publisher(self, msg_type, topic: str):
        return self.create_publisher(msg_type, topic, QoSProfile(depth=10), **_NO_EVENTS_PUB)

    def _refuse_clock_change(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == 'use_sim_time' and p.value != self.get_parameter(p.name).value:
                return SetParametersResult(successful=False, reason=(
                    "use_sim_time is the fleet's (one clock steps every robot): set it in "
                    'the fleet config and restart'))
        return SetParametersResult(successful=True)

    def _build_messages(self) -> None:
        VehicleSim._build_messages(self)
        self.layout_dirty = True

    def ensure_decoration_publishers(self) -> None:
        """Create ``path`` / ``markers`` publishers once they are enabled."""
        if self.config.publish_path and self.path_pub is None:
            self.path_pub = self._publisher(Path, 'path')
        if self.config.publish_markers and self.marker_pub is None:
            self.marker_pub = self._publisher(MarkerArray, 'markers')


class FleetDiffDrive(FleetRobot, DiffDriveSim):
    """A differential-drive (or skid-steer) robot of a fleet."""


class FleetAckermann(FleetRobot, AckermannSim):
    """An Ackermann robot of a fleet."""


#: Bringup type name -> the fleet robot class.
ROBOT_TYPES = {'diff_drive_sim': FleetDiffDrive, 'ackermann_sim': FleetAckermann}
