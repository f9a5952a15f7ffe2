"""A fleet of simulated robots in one process, stepped together (``bringup`` ``fleets:``).

Each robot is a node of its own (``/r7/sim``..., ``kin_ros.nodes.fleet_robot``) with every
parameter, descriptor and refusal of a single ``diff_drive_sim`` / ``ackermann_sim``, its
``cmd_vel`` (Twist or TwistStamped), ``initialpose``, ``~/reset``, ``odom``,
``joint_states``, ``ground_truth`` (with noise), ``path`` and ``markers`` (when enabled). One
loop steps them all:

- one clock: wall time, ``/clock`` (``use_sim_time``, one polled subscription) or the fleet's
  own (``publish_clock``: one ``/clock`` publisher);
- one poll of every ``cmd_vel`` (one rcl wait set; the executor never sees them), then the
  queued commands of the ready ones (keep-last ``CMD_DEPTH``, the last valid wins);
- one step of all robots (``kin_ros.models.fleet.Fleet``: numpy for the diff drives);
- the messages as CDR bytes: each robot's ``Odometry`` and ``JointState`` are the bytes its
  message serialises to (built by the single simulator's code), refilled in place at the
  offsets of the fields the single simulator refills, and published raw; one ``TFMessage``
  with every robot's ``odom -> base_link`` on ``/tf``.

The executor thread only serves parameter services and ``~/reset`` (it sleeps otherwise);
``initialpose`` is polled by the loop too (at ``DECORATION_RATE_HZ``). Robots without
parameter services are not in the executor at all. A robot's messages are byte for byte
what the same robot alone publishes for the same commands and stamps
(``test/ros/test_fleet.py``).
"""

from __future__ import annotations

import math
import struct
import threading
import time
from typing import Sequence

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from kin_ros.models import VelocityCommand
from kin_ros.models.fleet import Fleet
from kin_ros.nodes.fleet_cdr import (
    STAMP,
    Buffers,
    field_bytes,
    find,
    joint_layout,
    odom_layout,
    sentinel,
)
from kin_ros.nodes.fleet_robot import ROBOT_TYPES, FleetAckermann, FleetDiffDrive, FleetRobot
from kin_ros.nodes.sim_base import (
    CMD_DEPTH,
    DECORATION_RATE_HZ,
    _SimClock,
)
from kin_ros.ros.conversions import (
    clock_msg,
    path_msg,
    pose_stamped_msg,
    update_odometry,
)
from kin_ros.ros.rclpy_internals import (
    PolledGroup,
    SubscriptionPoller,
    declare_quietly,
    drain,
    raw_publisher,
)

__all__ = ['FLEET_WIDE', 'FleetDiffDrive', 'FleetAckermann', 'FleetSim', 'ROBOT_TYPES']

#: Parameters every robot of a fleet shares (one clock, one step).
FLEET_WIDE = ('publish_rate', 'publish_clock', 'speed_factor', 'realtime_priority')
#: A loop late by up to this (s) catches up (steps back to back, each ``dt`` measured); later
#: than that it skips the missed steps.
CATCH_UP_S = 0.5


class FleetSim:
    """Steps the robots of one fleet together and publishes their messages.

    ``robots``: the robot nodes (fleet order); ``node``: the fleet's own node (``/tf`` and
    ``/clock``); ``use_sim_time``: step on ``/clock`` (one polled subscription).
    """

    def __init__(self, robots: Sequence[FleetRobot], node: Node, lock: threading.Lock,
                 use_sim_time: bool = False) -> None:
        if not robots:
            raise ValueError('a fleet needs at least one robot')
        first = robots[0].config
        for r in robots[1:]:
            for name in FLEET_WIDE:
                if r.get_parameter(name).value != robots[0].get_parameter(name).value:
                    raise ValueError(f'{r.get_namespace()}: {name} must be the same for every '
                                     f'robot of a fleet (one clock, one step)')
        if first.publish_clock and use_sim_time:
            raise ValueError('publish_clock: the fleet owns time and publishes /clock; do not '
                             'also set use_sim_time on it')
        self.robots = list(robots)
        self.node = node
        self.lock = lock
        self.rate = first.publish_rate
        self.fleet = Fleet([r.sim for r in robots])
        for r, member in zip(robots, self.fleet.members):
            r.sim = member
        self.use_sim_time = use_sim_time
        self.clock = _SimClock(node, first.publish_clock, first.speed_factor)
        qos = QoSProfile(depth=10)
        self.tf_pub = node.create_publisher(TFMessage, '/tf', QoSProfile(depth=100))
        self.clock_pub = (node.create_publisher(Clock, '/clock', qos)
                          if first.publish_clock else None)
        self._clock_sub = None
        self._sim_now = 0
        if use_sim_time:
            self._clock_sub = node.create_subscription(
                Clock, '/clock', self._on_clock,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
                callback_group=PolledGroup())
            self._clock_poller = SubscriptionPoller([self._clock_sub], node.context)
        self._poller = SubscriptionPoller([r._cmd_sub for r in robots], node.context)
        self._pose_poller = SubscriptionPoller([r._pose_sub for r in robots], node.context)
        self._robot_of_pose_sub = {id(r._pose_sub): r for r in robots}
        self._robot_of_sub = {id(r._cmd_sub): r for r in robots}
        self._index = {id(r): i for i, r in enumerate(robots)}
        self._last_ns: int | None = None
        #: When set, ``sink(topic, cdr_bytes)`` receives the raw messages instead of DDS.
        self.sink = None
        self._steps = 0
        self._decorate_every = max(1, round(self.rate / DECORATION_RATE_HZ))
        self.counts = {'/tf': 0, '/clock': 0}
        for r in robots:
            self.counts[r.odom_pub.topic_name] = 0
            self.counts[r.joint_pub.topic_name] = 0
        self._layout()

    # Parameters on the fleet's node.
    def expose_parameters(self) -> None:
        """Declare every robot's parameters on the fleet's node as ``<namespace>.<name>``.

        For robots without parameter services: one node's services reach all of them. The
        descriptors are the robot's; a set is handed to the robot's node (its refusals apply).
        ``~/reset`` on the fleet's node resets every robot to its initial pose.
        """
        self._exposed: dict[str, tuple[FleetRobot, str]] = {}
        node = self.node
        for r in self.robots:
            key = r.get_namespace().strip('/').replace('/', '.')
            names = [*r._specs, 'use_sim_time']
            for name, descriptor in zip(names, r.describe_parameters(names)):
                full = f'{key}.{name}'
                declare_quietly(node, full, r.get_parameter(name).value, descriptor)
                self._exposed[full] = (r, name)
        node.add_on_set_parameters_callback(self._on_set_exposed)
        node.create_service(Trigger, '~/reset', self._on_reset_all)

    def _on_set_exposed(self, params: list[Parameter]) -> SetParametersResult:
        by_robot: dict[int, tuple[FleetRobot, list[Parameter]]] = {}
        for p in params:
            target = self._exposed.get(p.name)
            if target is not None:
                robot, name = target
                by_robot.setdefault(id(robot), (robot, []))[1].append(
                    Parameter(name, p.type_, p.value))
        for robot, changes in by_robot.values():
            result = robot.set_parameters_atomically(changes)
            if not result.successful:
                return SetParametersResult(successful=False,
                                           reason=f'{robot.get_namespace()}: {result.reason}')
        return SetParametersResult(successful=True)

    def _on_reset_all(self, request: Trigger.Request, response: Trigger.Response):
        for r in self.robots:
            r._on_reset(request, Trigger.Response())
        response.success = True
        response.message = f'reset {len(self.robots)} robots to their initial poses'
        return response

    # Message layout.
    def _layout(self) -> None:
        """Serialise every robot's messages and find where each step writes."""
        odoms, joints = [], []
        odom_stamps, odom_fields, joint_stamps, joint_fields = [], [], [], []
        base_o = base_j = 0
        for r in self.robots:
            data, stamp, fields = odom_layout(r._odom_msg)
            odoms.append(data)
            odom_stamps.append(base_o + stamp)
            odom_fields.extend(base_o + f for f in fields)
            base_o += len(data)
            data, stamp, fields = joint_layout(r._joint_msg)
            joints.append(data)
            joint_stamps.append(base_j + stamp)
            joint_fields.extend(base_j + f for f in fields)
            base_j += len(data)
            r.layout_dirty = False
            r.ensure_decoration_publishers()
        self._odom = Buffers(odoms)
        self._odom_stamp = field_bytes(odom_stamps)
        self._odom_fields = field_bytes(odom_fields)
        self._joint = Buffers(joints)
        self._joint_stamp = field_bytes(joint_stamps)
        self._joint_fields = field_bytes(joint_fields)
        self._odom_sends = [raw_publisher(r.odom_pub) for r in self.robots]
        self._joint_sends = [raw_publisher(r.joint_pub) for r in self.robots]
        self._tf_send = raw_publisher(self.tf_pub)
        self._decorated = [r for r in self.robots if r.truth_pub is not None
                           or r.config.publish_path or r.config.publish_markers]
        self._layout_tf()

    def _layout_tf(self) -> None:
        tf_robots = [i for i, r in enumerate(self.robots) if r.config.enable_odom_tf]
        self._tf_robots = np.array(tf_robots, dtype=np.intp)
        probe = TFMessage()
        transforms = []
        for k, i in enumerate(tf_robots):
            t = type(self.robots[i]._tf_msg)()
            t.header.frame_id = self.robots[i]._tf_msg.header.frame_id
            t.child_frame_id = self.robots[i]._tf_msg.child_frame_id
            t.header.stamp.sec, t.header.stamp.nanosec = 1000000 + k, 987654321
            t.transform.translation.x = sentinel(k)
            transforms.append(t)
        probe.transforms = transforms
        data = serialize_message(probe)
        stamps, fields = [], []
        for k in range(len(tf_robots)):
            stamps.append(find(data, STAMP.pack(1000000 + k, 987654321)))
            x = find(data, struct.pack('<d', sentinel(k)))
            fields.extend((x, x + 8, x + 40, x + 48))   # translation x, y; rotation z, w
        template = TFMessage(transforms=[self.robots[i]._tf_msg for i in tf_robots])
        self._tf = Buffers([serialize_message(template)])
        self._tf_stamp = field_bytes(stamps)
        self._tf_fields = field_bytes(fields)

    # Time and commands.
    def _on_clock(self, msg: Clock) -> None:
        self._sim_now = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    def now_ns(self) -> int:
        """Return the fleet's time (ns): wall, ``/clock`` or its own."""
        if self.use_sim_time:
            return self._sim_now
        return self.clock.now_ns()

    def take_commands(self) -> dict[int, VelocityCommand]:
        """Take the queued ``cmd_vel`` of every robot with one (the last valid one wins)."""
        commands = {}
        for sub in self._poller.ready(0):
            r = self._robot_of_sub[id(sub)]
            r._command = None
            drain(sub, r.on_cmd_vel_raw, CMD_DEPTH, context=r.context)
            if r._command is not None:
                commands[self._index[id(r)]] = r._command
        return commands

    def take_initial_poses(self) -> None:
        """Teleport the robots that have an ``initialpose`` queued (the last one wins)."""
        for sub in self._pose_poller.ready(0):
            r = self._robot_of_pose_sub[id(sub)]
            drain(sub, lambda msg, info, r=r: r._on_initial_pose(msg), 10, context=r.context)

    # The step.
    def step(self, now: int, commands: dict[int, VelocityCommand] | None = None) -> bool:
        """Step every robot to time ``now`` (ns) and publish; return whether it stepped.

        ``commands`` (robot index -> command) replaces the poll of ``cmd_vel`` (tests).
        """
        if now <= 0:
            return False  # use_sim_time and no /clock yet
        with self.lock:
            if self._last_ns is None:
                self._last_ns = now
                self._publish(now, None)
                return True
            dt = (now - self._last_ns) * 1e-9
            if dt <= 0.0:
                if dt < 0.0:  # time jumped back (a /clock reset): restart the measurement
                    self._last_ns = now
                return False
            self._last_ns = now
            if commands is None:
                commands = self.take_commands()
            result = self.fleet.step(commands, dt)
            for i in result.overflowed:
                r = self.robots[i]
                cmd = r._last_command or VelocityCommand(0.0, 0.0)
                r.get_logger().warning(
                    f'cmd_vel (linear.x={cmd.linear_x:g}, angular.z={cmd.angular_z:g}) '
                    'overflows the simulation: stopping (set linear.x.max_velocity / '
                    'angular.z.max_velocity to limit commands)', throttle_duration_sec=2.0)
            for i, state in result.states.items():
                self.robots[i].note_state(state)
            self._publish(now, result)
            return True

    def _publish(self, now: int, result) -> None:
        robots = self.robots
        if any(r.layout_dirty for r in robots):
            self._layout()
        n = len(robots)
        if result is None:   # the first step: the state at rest
            states = [r.sim.state for r in robots]
            x = np.array([s.pose[0] for s in states])
            y = np.array([s.pose[1] for s in states])
            yaw = np.array([s.pose[2] for s in states])
            v = np.array([s.v for s in states])
            w = np.array([s.w for s in states])
            positions = [s.joint_positions for s in states]
            velocities = [s.joint_velocities for s in states]
        else:
            x, y, yaw = np.array(result.x), np.array(result.y), np.array(result.yaw)
            v, w = np.array(result.v), np.array(result.w)
            positions, velocities = result.positions, result.velocities
        h = 0.5 * yaw
        qz = np.fromiter(map(math.sin, h.tolist()), dtype=float, count=n)
        qw = np.fromiter(map(math.cos, h.tolist()), dtype=float, count=n)
        stamp = np.frombuffer(STAMP.pack(*divmod(int(now), 1_000_000_000)), dtype=np.uint8)
        # Odometry: x, y, qz, qw, v, w of every robot.
        self._odom.data[self._odom_stamp] = np.tile(stamp, n)
        self._odom.fill(self._odom_fields, np.stack((x, y, qz, qw, v, w), axis=1))
        flat: list[float] = []
        for p, s in zip(positions, velocities):
            flat.extend(p)
            flat.extend(s)
        self._joint.data[self._joint_stamp] = np.tile(stamp, n)
        self._joint.fill(self._joint_fields, np.array(flat, dtype=float))
        tf = self._tf_robots
        if tf.size:
            self._tf.data[self._tf_stamp] = np.tile(stamp, tf.size)
            self._tf.fill(self._tf_fields, np.stack((x[tf], y[tf], qz[tf], qw[tf]), axis=1))
        if self.sink is not None:
            self._to_sink(tf.size > 0)
        else:
            for send, data in zip(self._odom_sends, self._odom.pieces()):
                send(data)
            for send, data in zip(self._joint_sends, self._joint.pieces()):
                send(data)
            if tf.size:
                self._tf_send(self._tf.data.tobytes())
        if tf.size:
            self.counts['/tf'] += 1
        if self.clock_pub is not None:
            self.clock_pub.publish(clock_msg(now))
            self.counts['/clock'] += 1
        self._steps += 1
        self._decorate(now, result)

    def _to_sink(self, with_tf: bool) -> None:
        for r, data in zip(self.robots, self._odom.pieces()):
            self.sink(r.odom_pub.topic_name, data)
        for r, data in zip(self.robots, self._joint.pieces()):
            self.sink(r.joint_pub.topic_name, data)
        if with_tf:
            self.sink('/tf', self._tf.data.tobytes())

    def _decorate(self, now: int, result) -> None:
        """Ground truth every step; path trail and markers at ``DECORATION_RATE_HZ``."""
        decorate = (self._steps - 1) % self._decorate_every == 0
        for r in self._decorated:
            c = r.config
            if r.truth_pub is not None:
                s = r.sim.state
                r.truth_pub.publish(update_odometry(r._truth_msg, now, s.true_pose, s.v_true,
                                                    s.w_true))
            if c.publish_path:
                pose = r.sim.state.pose
                last = r._path_last
                if last is None or math.hypot(pose[0] - last[0], pose[1] - last[1]) > 1e-3 \
                        or abs(pose[2] - last[2]) > 1e-3:
                    r._path.append(pose_stamped_msg(now, c.odom_frame, pose))
                    r._path_last = pose
                if decorate and r.path_pub is not None:
                    r.path_pub.publish(path_msg(now, c.odom_frame, r._path))
            if decorate and c.publish_markers and r.marker_pub is not None:
                r.marker_pub.publish(MarkerArray(markers=r.markers(now, r.sim.state)))

    def count_published(self) -> dict[str, int]:
        """Return the messages published per topic so far."""
        steps = self._steps
        counts = dict(self.counts)
        for r in self.robots:
            counts[r.odom_pub.topic_name] = steps
            counts[r.joint_pub.topic_name] = steps
        return counts

    # The loop.
    def run(self, stop: threading.Event) -> None:
        """Step at ``publish_rate`` until ``stop`` is set (on ``/clock`` with sim time).

        Steps are due at fixed multiples of the period on the steady clock: a late one runs at
        once, so the rate holds on a loaded machine (see ``CATCH_UP_S``).
        """
        if self.use_sim_time:
            self._run_sim_time(stop)
            return
        period = 1.0 / self.rate
        due = time.monotonic()
        while not stop.is_set():
            delay = due - time.monotonic()
            if delay > 0.0 and stop.wait(delay):
                break
            self.step(self.now_ns())
            if self._steps % self._decorate_every == 0:
                self.take_initial_poses()
            due += period
            late = time.monotonic() - due
            if late > CATCH_UP_S:   # far behind: restart the schedule instead of a burst
                due += period * math.floor(late / period)

    def _run_sim_time(self, stop: threading.Event) -> None:
        period_ns = int(1e9 / self.rate)
        due = None
        while not stop.is_set():
            if not self._clock_poller.ready(100_000_000):
                continue
            drain(self._clock_sub, lambda msg, info: self._on_clock(msg), 10,
                  context=self.node.context)
            now = self._sim_now
            if due is None or now < due - period_ns:   # first tick, or time jumped back
                due = now
            if now >= due:
                self.step(now)
                if self._steps % self._decorate_every == 0:
                    self.take_initial_poses()
                due += period_ns * max(1, (now - due) // period_ns + 1)
