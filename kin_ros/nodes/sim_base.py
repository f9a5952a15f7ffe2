"""The shared wiring of the vehicle simulator nodes (``diff_drive_sim``, ``ackermann_sim``).

The simulation itself is a pure object (``kin_ros.models.simulator``); a ``VehicleSim`` node
only wires it: it declares the parameters from their specs (``kin_ros.models.sim_config``,
the one place their bounds are written) and validates them into frozen configs at start-up
and for every ``set_parameters``; one timer measures the step, takes the queued commands,
calls ``simulator.step(command, dt)`` and publishes the state: odometry, the
``odom -> base_link`` transform, joint states, optional ground truth, ``/clock``, a path
trail and markers.

A flood of commands cannot delay the step: the executor never runs the ``cmd_vel``
subscription (its callback group never executes, so it is not even in the wait set); each
step takes the queued commands itself (at most ``CMD_DEPTH``, keep-last: DDS drops the older
ones without Python seeing them), so the Python work per step is bounded whatever the
command rate. Between steps the node sleeps; on a busy machine the kernel may wake it late.
With ``realtime_priority`` > 0 each thread that runs a step runs under ``SCHED_FIFO``
(``kin_ros.realtime``), and a woken step preempts the normal threads.
"""

from __future__ import annotations

from collections import deque
import math
import threading
import time
from typing import Any

from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from kin_ros.models import SimState, VehicleSimulator, VelocityCommand
from kin_ros.models.sim_config import (
    COMMON_PARAMETERS,
    LIMIT_FIELDS,
    CommonConfig,
    MotionConfig,
    ParamSpec,
    frame_prefix,
)
from kin_ros.realtime import RealtimeStepper
from kin_ros.ros import TransformBroadcaster
from kin_ros.ros.conversions import (
    clock_msg,
    covariance_from_diagonal,
    joint_state_msg,
    odometry_msg,
    path_msg,
    pose2d_from_msg,
    pose2d_to_transform,
    pose_stamped_msg,
    to_transform_stamped,
    twist_components,
    update_joint_state,
    update_odometry,
    update_pose2d_transform,
)
from kin_ros.ros.rclpy_internals import PolledGroup, drain

__all__ = ['ParamSpec', 'CommonConfig', 'COMMON_PARAMETERS', 'VehicleSim', 'LIMIT_FIELDS',
           'descriptor', 'frame_prefix']

#: Rate (Hz) at which the path trail and markers are published.
DECORATION_RATE_HZ = 10.0
#: Keep-last depth of ``cmd_vel``: the most commands one step reads.
CMD_DEPTH = 10
#: A step this many periods (and at least ``LATE_MIN_S``) after the last one is logged as late.
LATE_PERIODS = 5
LATE_MIN_S = 0.1


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ParameterDescriptor of a spec: description, range, read-only, choices."""
    d = ParameterDescriptor(description=spec.meaning_text(), read_only=spec.read_only)
    if spec.choices:
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    elif spec.range_text():
        d.additional_constraints = spec.range_text()
    if spec.low is not None and isinstance(spec.default, int):
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=1)]
    elif spec.low is not None and isinstance(spec.default, float):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return d


class _SimClock:
    """Time of the simulation in integer nanoseconds.

    Without ``publish_clock`` it is the node's clock (wall time, or ``/clock`` when the node
    runs with ``use_sim_time``). With it the simulator owns time: it starts at the wall-clock
    time of start-up and advances ``speed_factor`` times as fast as the steady clock.
    """

    def __init__(self, node: Node, owns: bool, speed_factor: float) -> None:
        self.node = node
        self.owns = owns
        self.speed_factor = speed_factor
        self.start_ns = time.time_ns()
        self.mono0 = time.monotonic_ns()
        self._clock = node.get_clock()

    def now_ns(self) -> int:
        if self.owns:
            return self.start_ns + int((time.monotonic_ns() - self.mono0) * self.speed_factor)
        return self._clock.now().nanoseconds


class VehicleSim(Node):
    """Base node of a kinematic vehicle simulator: topics, parameters and the timer.

    Subclasses set ``MODEL_PARAMETERS`` (their specs) and implement
    ``build_simulator(values)`` -> a ``VehicleSimulator``, and optionally ``describe_model()``,
    ``markers(stamp_ns, state)``, ``check_runtime(values)`` / ``apply_runtime(motion, extra)``
    for their run-time parameters and ``note_state(state)`` (log what a step reports).
    """

    MODEL_PARAMETERS: tuple[ParamSpec, ...] = ()
    DEFAULT_NAME = 'vehicle_sim'

    @classmethod
    def parameter_specs(cls) -> tuple[ParamSpec, ...]:
        """Return every parameter of this simulator (common first, then the model's)."""
        return COMMON_PARAMETERS + cls.MODEL_PARAMETERS

    def __init__(self, node_name: str | None = None, **node_kwargs: Any) -> None:
        """Declare and validate the parameters, then create topics, services and the timer."""
        super().__init__(node_name or self.DEFAULT_NAME, **node_kwargs)
        values = self._declare_parameters()
        if self.config.publish_clock and self.get_parameter('use_sim_time').value:
            raise ValueError('publish_clock: the simulator owns time and publishes /clock; '
                             'do not also set use_sim_time on it')
        self.sim: VehicleSimulator = self.build_simulator(values)
        c = self.config
        self.joint_names = [c.prefix + name for name in self.sim.JOINT_NAMES]
        self._lock = threading.Lock()
        self.clock = _SimClock(self, c.publish_clock, c.speed_factor)
        self._command: VelocityCommand | None = None     # taken this step
        self._last_command: VelocityCommand | None = None
        self._last_ns: int | None = None
        self._last_mono_ns = 0
        self._expired = False
        self._steps = 0
        self._decorate_every = max(1, round(c.publish_rate / DECORATION_RATE_HZ))
        self._path: deque = deque(maxlen=c.path_length)
        self._path_last: tuple[float, float, float] | None = None
        self._build_messages()
        self._realtime = RealtimeStepper(c.realtime_priority)

        qos = QoSProfile(depth=10)
        self._sim_group = MutuallyExclusiveCallbackGroup()
        cmd_type = TwistStamped if c.use_stamped_vel else Twist
        self._cmd_sub = self.create_subscription(cmd_type, 'cmd_vel', self._on_cmd_vel,
                                                 QoSProfile(depth=CMD_DEPTH),
                                                 callback_group=PolledGroup())
        self.create_subscription(PoseWithCovarianceStamped, 'initialpose',
                                 self._on_initial_pose, qos, callback_group=self._sim_group)
        self.create_service(Trigger, '~/reset', self._on_reset, callback_group=self._sim_group)
        self.odom_pub = self.create_publisher(Odometry, 'odom', qos)
        self.joint_pub = self.create_publisher(JointState, 'joint_states', qos)
        self.truth_pub = (self.create_publisher(Odometry, 'ground_truth', qos)
                          if self.sim.has_ground_truth else None)
        self.clock_pub = (self.create_publisher(Clock, '/clock', qos)
                          if c.publish_clock else None)
        self.path_pub = self.create_publisher(Path, 'path', qos)
        self.marker_pub = self.create_publisher(MarkerArray, 'markers', qos)
        self.tf = TransformBroadcaster(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.timer = self.create_timer(1.0 / c.publish_rate, self._step,
                                       callback_group=self._sim_group)
        self.get_logger().info(
            f'{self.describe_model()}; {c.odom_frame} -> {c.base_frame} at '
            f'{c.publish_rate:g} Hz ({c.motion.integration}), cmd_vel '
            f'{"TwistStamped" if c.use_stamped_vel else "Twist"}'
            + (f', /clock at x{c.speed_factor:g}' if c.publish_clock else ''))

    def _declare_parameters(self) -> dict[str, Any]:
        """Declare every parameter from its spec, validate them into ``self.config``.

        Returns the values by name (raises ValueError naming a bad one).
        """
        self._specs = {s.name: s for s in self.parameter_specs()}
        for spec in self._specs.values():
            self.declare_parameter(spec.name, spec.default, descriptor(spec))
        values = {name: self.get_parameter(name).value for name in self._specs}
        self.config = CommonConfig.from_values(values, self.get_namespace())
        for spec in self.MODEL_PARAMETERS:
            spec.check(values[spec.name])
        return values

    # Subclass interface.
    def build_simulator(self, values: dict[str, Any]) -> VehicleSimulator:
        """Build the pure simulator from parameter values (raise ValueError)."""
        raise NotImplementedError

    def describe_model(self) -> str:
        """Return a one-line description of the model for the start-up log."""
        return type(self).__name__

    def markers(self, stamp_ns: int, state: SimState) -> list[Marker]:
        """Return the markers (footprint, wheels) in the base frame."""
        return []

    def check_runtime(self, values: dict[str, Any]) -> Any:
        """Validate the model's run-time parameters (raise ValueError); return them."""
        return None

    def apply_runtime(self, motion: MotionConfig, extra: Any) -> None:
        """Hand validated run-time settings to the simulator."""
        self.sim.configure(motion)

    def note_state(self, state: SimState) -> None:
        """Log what a step reported (the base logs overflows)."""

    @property
    def state(self) -> SimState:
        """Return the simulator's current state."""
        return self.sim.state

    @property
    def model(self) -> Any:
        """Return the simulator's kinematic model (``DiffDrive``, ``Ackermann``...)."""
        return self.sim.model

    # Callbacks.
    def _poll_commands(self) -> None:
        """Take the queued ``cmd_vel`` messages (oldest first); the last valid one wins."""
        drain(self._cmd_sub, self._on_cmd_vel_info, CMD_DEPTH, context=self.context)

    def _on_cmd_vel_info(self, msg: Twist | TwistStamped, info: Any) -> None:
        self._on_cmd_vel(msg)

    def _on_cmd_vel(self, msg: Twist | TwistStamped) -> None:
        v, w = twist_components(msg)
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().warning(
                f'dropping cmd_vel with a non-finite value (linear.x={v}, angular.z={w})',
                throttle_duration_sec=2.0)
            return
        self._command = self._last_command = VelocityCommand(v, w)

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        pose = pose2d_from_msg(msg.pose.pose)
        if not all(math.isfinite(p) for p in pose):
            self.get_logger().warning(f'ignoring initialpose with non-finite values {pose}')
            return
        frame = msg.header.frame_id.lstrip('/')
        if frame and frame != self.config.odom_frame:
            self.get_logger().warning(
                f'initialpose in frame {frame!r} is taken as a pose in {self.config.odom_frame!r}',
                once=True)
        with self._lock:
            self.sim.teleport(pose)
            self._clear_path()
        self.get_logger().info(f'teleported to x={pose[0]:.3f} y={pose[1]:.3f} '
                               f'yaw={pose[2]:.3f}')

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        with self._lock:
            self.sim.reset()
            self._command = None
            self._clear_path()
        response.success = True
        x, y, yaw = self.config.motion.initial_pose
        response.message = f'reset to the initial pose [{x:g}, {y:g}, {yaw:g}]'
        return response

    def _clear_path(self) -> None:
        self._path.clear()
        self._path_last = None

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = {name: self.get_parameter(name).value for name in self._specs}
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            if spec.read_only:
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} is read-only: restart the node')
            values[p.name] = p.value
        try:
            config = CommonConfig.from_values(values, self.get_namespace())
            extra = self.check_runtime(values)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        with self._lock:
            self.config = config
            self.apply_runtime(config.motion, extra)
            self._build_messages()
            if config.path_length != self._path.maxlen:
                self._path = deque(self._path, maxlen=config.path_length)
        return SetParametersResult(successful=True)

    # The simulation step.
    def _step(self) -> None:
        entered = self._realtime.enter()   # once per thread: SCHED_FIFO if asked for
        if entered is not None:
            ok, text = entered
            (self.get_logger().info if ok else self.get_logger().warning)(text)
        try:
            self._step_once()
        except Exception:
            if self.context.ok():
                raise
            # Ctrl-C shut the context down while this step was publishing: nothing to do.

    def _step_once(self) -> None:
        now = self.clock.now_ns()
        if now <= 0:
            return  # use_sim_time and no /clock yet
        if self._last_ns is None:
            self._last_ns = now
            self._publish(now, self.sim.state)
            return
        dt = (now - self._last_ns) * 1e-9
        if dt <= 0.0:
            if dt < 0.0:  # time jumped back (a /clock reset): restart the step measurement
                self._last_ns = now
            return
        self._last_ns = now
        self._note_lateness()
        with self._lock:
            self._command = None
            self._poll_commands()
            state = self.sim.step(self._command, dt)
            self._note_expiry()
            if state.overflowed:
                # A finite but huge command (no limits set) overflowed the pose or the wheel
                # angles: the simulator stopped the robot where it is.
                cmd = self._last_command or VelocityCommand(0.0, 0.0)
                self.get_logger().warning(
                    f'cmd_vel (linear.x={cmd.linear_x:g}, angular.z={cmd.angular_z:g}) '
                    'overflows the simulation: stopping (set linear.x.max_velocity / '
                    'angular.z.max_velocity to limit commands)', throttle_duration_sec=2.0)
            self.note_state(state)
            self._publish(now, state)

    def _note_lateness(self) -> None:
        """Log (throttled) a step that came ``LATE_PERIODS`` periods or more after the last.

        Measured on the steady clock, whatever the simulation's clock: the process was not
        scheduled (a stalled host, a CPU hog) and this step integrates the whole interval.
        """
        mono = time.monotonic_ns()
        last, self._last_mono_ns = self._last_mono_ns, mono
        period = 1.0 / self.config.publish_rate
        gap = (mono - last) * 1e-9
        if last and gap > max(LATE_PERIODS * period, LATE_MIN_S):
            self.get_logger().warning(
                f'step {gap * 1e3:.0f} ms after the last one (period {period * 1e3:.0f} ms): '
                'this process was not scheduled; the step integrates the whole interval',
                throttle_duration_sec=5.0)

    def _note_expiry(self) -> None:
        """Log once each time the held command outlives ``cmd_vel_timeout``."""
        expired = self.sim.command_expired
        if expired and not self._expired:
            self.get_logger().info(
                f'cmd_vel: no command for {self.config.motion.cmd_vel_timeout:g} s '
                '(cmd_vel_timeout): braking to zero')
        self._expired = expired

    def _build_messages(self) -> None:
        """Build the messages every step refills and re-sends (frames, covariances)."""
        c, s = self.config, self.sim.state
        pose_cov = covariance_from_diagonal(c.pose_covariance)
        twist_cov = covariance_from_diagonal(c.twist_covariance)
        self._odom_msg = odometry_msg(0, c.odom_frame, c.base_frame, s.pose, 0.0, 0.0,
                                      pose_cov, twist_cov)
        self._truth_msg = odometry_msg(0, c.odom_frame, c.base_frame, s.pose, 0.0, 0.0,
                                       pose_cov, twist_cov)
        self._tf_msg = to_transform_stamped(pose2d_to_transform(*s.pose), c.odom_frame,
                                            c.base_frame, 0)
        self._joint_msg = joint_state_msg(0, self.joint_names, s.joint_positions,
                                          s.joint_velocities)

    def _publish(self, now: int, state: SimState) -> None:
        c = self.config
        pose = state.pose
        # The messages are refilled in place: publish() has serialised the previous ones.
        self.odom_pub.publish(update_odometry(self._odom_msg, now, pose, state.v, state.w))
        if c.enable_odom_tf:
            self.tf.send_transform(update_pose2d_transform(self._tf_msg, now, pose))
        self.joint_pub.publish(update_joint_state(self._joint_msg, now, state.joint_positions,
                                                  state.joint_velocities))
        if self.truth_pub is not None:
            self.truth_pub.publish(update_odometry(self._truth_msg, now, state.true_pose,
                                                   state.v_true, state.w_true))
        if self.clock_pub is not None:
            self.clock_pub.publish(clock_msg(now))
        if c.publish_path:
            last = self._path_last
            if last is None or math.hypot(pose[0] - last[0], pose[1] - last[1]) > 1e-3 \
                    or abs(pose[2] - last[2]) > 1e-3:
                self._path.append(pose_stamped_msg(now, c.odom_frame, pose))
                self._path_last = pose
        self._steps += 1
        if (self._steps - 1) % self._decorate_every == 0:
            if c.publish_path:
                self.path_pub.publish(path_msg(now, c.odom_frame, self._path))
            if c.publish_markers:
                self.marker_pub.publish(MarkerArray(markers=self.markers(now, state)))
