"""diff_drive_sim in its own process: odometry against the analytic arc, tf, joints, limits.

One long test per process start: each checks several behaviours of the same running node.
"""

from collections import deque
import math
import os
import re
import signal
import threading
import time

from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from kin_ros.models import integrate, wrap_angle

from conftest import call_service, wait_for
from procs import executable
import seen

#: The Commander publishes from its own thread: see conftest.probe.
PROBE_SINGLE_THREADED = True


def stamp(msg) -> int:
    """Header stamp in integer nanoseconds (floats lose ~0.2 us at today's epoch)."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def elapsed(a, b) -> float:
    """Seconds from message a's stamp to message b's."""
    return (stamp(b) - stamp(a)) * 1e-9


def pose_of(odom: Odometry) -> tuple[float, float, float]:
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    return p.x, p.y, 2.0 * math.atan2(q.z, q.w)


def twist_of(odom: Odometry) -> tuple[float, float]:
    return odom.twist.twist.linear.x, odom.twist.twist.angular.z


class Commander:
    """Publish a settable command at 20 Hz from a thread (None = publish nothing).

    Setting ``cmd`` waits until the thread is between two messages, so that no message of the
    previous command goes out after the assignment. The last commands sent, with their times,
    are in what a failed wait reports.
    """

    def __init__(self, node, topic='cmd_vel', stamped=False):
        self.pub = node.create_publisher(TwistStamped if stamped else Twist, topic, 10)
        self.topic = self.pub.topic_name
        self.stamped = stamped
        self._cmd = None
        self._lock = threading.Lock()
        self.sent: deque = deque(maxlen=10)
        self.count = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        self._seen = seen.watch(f'commands on {self.topic}', self.report)

    @property
    def cmd(self):
        return self._cmd

    @cmd.setter
    def cmd(self, value):
        with self._lock:
            self._cmd = value

    def _run(self):
        while not self.stop.wait(0.05):
            with self._lock:
                cmd = self._cmd
                if cmd is None:
                    continue
                msg = TwistStamped() if self.stamped else Twist()
                twist = msg.twist if self.stamped else msg
                twist.linear.x, twist.angular.z = float(cmd[0]), float(cmd[1])
                self.pub.publish(msg)
                self.count += 1
                self.sent.append((time.monotonic(), cmd))

    def report(self) -> str:
        now = time.monotonic()
        sent = list(self.sent)
        lines = [f'{self.count} sent, now {self._cmd}, matched subscriptions '
                 f'{self.pub.get_subscription_count()}']
        lines += [f'  -{now - t:7.3f} s  {c}' for t, c in sent]
        return '\n'.join(lines)

    def close(self):
        self.stop.set()
        self.thread.join(2)
        seen.unwatch(self._seen)


def steady_run(odoms, cmd, tol=1e-12):
    """Return the longest contiguous run of odometry messages whose twist equals ``cmd``."""
    best, run = [], []
    for m in odoms:
        v, w = twist_of(m)
        if abs(v - cmd[0]) < tol and abs(w - cmd[1]) < tol:
            run.append(m)
            if len(run) > len(best):
                best = list(run)
        else:
            run = []
    return best


def set_params(probe, node_name, **values):
    """Call ``node_name``/set_parameters; return the list of results."""
    client = probe.node.create_client(SetParameters, f'{node_name}/set_parameters')
    assert wait_for(client.service_is_ready, timeout=20)
    req = SetParameters.Request()
    req.parameters = [Parameter(k.replace('__', '.'), value=v).to_parameter_msg()
                      for k, v in values.items()]
    return call_service(client, req).results


def test_drive_arc_odometry_tf_joints_timeout_params_teleport(spawn, probe):
    odoms = probe.collect(Odometry, 'odom')
    joints = probe.collect(JointState, 'joint_states')
    tfs = probe.collect_transforms('/tf')
    sim = spawn([executable('diff_drive_sim'), '--ros-args',
                 '-p', 'cmd_vel_timeout:=0.3', '-p', 'initial_pose:=[1.0, 2.0, 0.5]',
                 '-p', 'pose_covariance_diagonal:=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]',
                 '-p', 'twist_covariance_diagonal:=[0.01, 0.02, 0.03, 0.04, 0.05, 0.06]'])
    assert wait_for(lambda: len(odoms) > 3 and tfs, timeout=30), spawn.output(sim)

    # Standing at the initial pose, with the covariance from the parameters.
    first = odoms[0]
    assert first.header.frame_id == 'odom' and first.child_frame_id == 'base_link'
    assert pose_of(first) == (1.0, 2.0, 0.5) or max(
        abs(a - b) for a, b in zip(pose_of(first), (1.0, 2.0, 0.5))) < 1e-12
    assert [first.pose.covariance[7 * i] for i in range(6)] == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    assert [first.twist.covariance[7 * i] for i in range(6)] == [0.01, 0.02, 0.03, 0.04,
                                                                  0.05, 0.06]
    assert sum(first.pose.covariance) == sum([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])  # off-diagonal 0

    # The worked example's command: v = 0.1 m/s, w = 0.05 rad/s.
    cmd = Commander(probe.node)
    try:
        cmd.cmd = (0.1, 0.05)
        assert wait_for(lambda: len(steady_run(odoms, (0.1, 0.05))) > 60, timeout=40), \
            spawn.output(sim)
        run = steady_run(odoms, (0.1, 0.05))
        a, b = run[0], run[-1]
        # Between any two odometry messages under the same command, the pose moved along
        # the analytic arc over the stamp difference (the sim integrates the measured step).
        expected = integrate(pose_of(a), 0.1, 0.05, elapsed(a, b))
        got = pose_of(b)
        # 1e-10 m: tighter than rk2's error over this run (a few 1e-9 m), so only the exact
        # arc passes.
        assert math.hypot(got[0] - expected.x, got[1] - expected.y) < 1e-10
        assert abs(wrap_angle(got[2] - expected.yaw)) < 1e-10
        assert elapsed(a, b) > 1.0
        # Wheel speeds of the worked example (R = 0.05 m, L = 0.15 m), left then right.
        wheel = [j for j in joints if abs(j.velocity[0] - 1.925) < 1e-9]
        assert wheel, [list(j.velocity) for j in joints[-3:]]
        assert list(wheel[-1].name) == ['left_wheel_joint', 'right_wheel_joint']
        assert abs(wheel[-1].velocity[1] - 2.075) < 1e-9
        # The transform on /tf is the odometry pose at the same stamp.
        # (It travels on another topic, so it may arrive a little after the odometry.)
        key = (b.header.stamp.sec, b.header.stamp.nanosec)
        assert wait_for(lambda: any((t.header.stamp.sec, t.header.stamp.nanosec) == key
                                    for t in list(tfs)), timeout=30), key
        t = next(t for t in list(tfs) if (t.header.stamp.sec, t.header.stamp.nanosec) == key)
        assert (t.header.frame_id, t.child_frame_id) == ('odom', 'base_link')
        assert t.transform.translation.x == b.pose.pose.position.x
        assert t.transform.translation.y == b.pose.pose.position.y
        assert t.transform.rotation.z == b.pose.pose.orientation.z

        # NaN and inf commands are dropped: the robot keeps the last valid command.
        # Each kind is sent until the sim's warning shows it arrived (the warning is throttled
        # to one per 2 s, so the second one shows up about 2 s after the first).
        n_before = len(odoms)
        cmd.cmd = (math.nan, 0.05)
        assert wait_for(lambda: 'linear.x=nan' in spawn.output(sim), timeout=20), \
            spawn.output(sim)
        cmd.cmd = (0.1, math.inf)
        assert wait_for(lambda: 'angular.z=inf' in spawn.output(sim), timeout=20), \
            spawn.output(sim)
        cmd.cmd = None  # nothing more: the timeout must brake the robot
        assert wait_for(lambda: len(odoms) > n_before + 5 and twist_of(odoms[-1]) == (0, 0),
                        timeout=20), twist_of(odoms[-1])
        assert all(math.isfinite(c) for m in odoms for c in pose_of(m) + twist_of(m))
        assert all(twist_of(m) in ((0.1, 0.05), (0.0, 0.0)) for m in odoms[n_before:])
        assert spawn.output(sim).count('non-finite') <= 2  # throttled, not one per message
        # Stopped: the next odometry messages all have the same pose.
        n = len(odoms)
        stopped = pose_of(odoms[n - 1])
        assert wait_for(lambda: len(odoms) > n + 10, timeout=20)
        assert all(pose_of(m) == stopped for m in odoms[n:])

        # Runtime parameters: wrong values are refused with a reason, good ones applied.
        node = '/diff_drive_sim'
        bad = set_params(probe, node, cmd_vel_timeout=-1.0)
        assert not bad[0].successful and bad[0].reason
        bad = set_params(probe, node, integration='rk4')
        assert not bad[0].successful and 'integration' in bad[0].reason
        bad = set_params(probe, node, wheel_radius=0.1)
        assert not bad[0].successful and 'read-only' in bad[0].reason
        bad = set_params(probe, node, cmd_vel_timeout='soon')
        assert not bad[0].successful
        bad = set_params(probe, node, linear__x__max_acceleration=math.inf)
        assert not bad[0].successful and 'NaN' in bad[0].reason
        ok = set_params(probe, node, linear__x__max_velocity=0.05)
        assert ok[0].successful, ok[0].reason
        # Clamped: asked for 0.1 m/s, driven at 0.05 m/s.
        cmd.cmd = (0.1, 0.0)
        assert wait_for(lambda: len(steady_run(odoms, (0.05, 0.0))) > 5, timeout=20)
        assert not any(twist_of(m)[0] > 0.05 for m in odoms[-20:])
        cmd.cmd = None
        assert wait_for(lambda: twist_of(odoms[-1]) == (0, 0), timeout=20)
    finally:
        cmd.close()

    # initialpose teleports; ~/reset puts the robot back to initial_pose.
    pub = probe.node.create_publisher(PoseWithCovarianceStamped, 'initialpose', 10)
    target = PoseWithCovarianceStamped()
    target.header.frame_id = 'odom'
    target.pose.pose.position.x, target.pose.pose.position.y = 3.0, -1.0
    target.pose.pose.orientation.z, target.pose.pose.orientation.w = math.sin(0.5), math.cos(0.5)

    def teleported():
        pub.publish(target)
        p = pose_of(odoms[-1])
        return abs(p[0] - 3.0) < 1e-12 and abs(p[1] + 1.0) < 1e-12 and abs(p[2] - 1.0) < 1e-9

    assert wait_for(teleported, timeout=20, period=0.2), pose_of(odoms[-1])
    client = probe.node.create_client(Trigger, '/diff_drive_sim/reset')
    assert wait_for(client.service_is_ready, timeout=20)
    reset = call_service(client, Trigger.Request())
    assert reset.success, reset.message
    assert wait_for(lambda: max(abs(a - b) for a, b in zip(pose_of(odoms[-1]),
                                                             (1.0, 2.0, 0.5))) < 1e-12,
                    timeout=20)
    assert spawn.stop(sim) == 0, spawn.output(sim)
    assert 'Traceback' not in spawn.output(sim)


def test_namespace_stamped_accel_limit_noise_and_clock(spawn, probe):
    odoms = probe.collect(Odometry, '/robot7/odom')
    truth = probe.collect(Odometry, '/robot7/ground_truth')
    joints = probe.collect(JointState, '/robot7/joint_states')
    clocks = []
    arrivals = []
    clock_ns = set()

    def on_clock(msg, info):
        # The DDS source timestamp (wall time at publication), not the arrival time here:
        # delivery delays on a loaded machine must not distort the speed factor.
        clocks.append(msg)
        arrivals.append(info['source_timestamp'] * 1e-9)
        clock_ns.add(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    # Keep-last 1000 like the other probes: 100 (2 s at 50 Hz) overflows when this process
    # lags on a loaded machine, and the /clock message looked for below is lost.
    probe.node.create_subscription(Clock, '/clock', on_clock, 1000)
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-r', '__ns:=/robot7',
                 '-p', 'use_stamped_vel:=true', '-p', 'linear.x.max_acceleration:=0.1',
                 '-p', 'odom_noise.slip_stddev:=0.05', '-p', 'odom_noise.seed:=3',
                 '-p', 'publish_clock:=true', '-p', 'speed_factor:=4.0',
                 '-p', 'cmd_vel_timeout:=0.0'])
    assert wait_for(lambda: len(odoms) > 3 and truth and len(clocks) > 3, timeout=30), \
        spawn.output(sim)
    assert odoms[0].header.frame_id == 'robot7/odom'
    assert odoms[0].child_frame_id == 'robot7/base_link'
    assert list(joints[0].name) == ['robot7/left_wheel_joint', 'robot7/right_wheel_joint']

    cmd = Commander(probe.node, '/robot7/cmd_vel', stamped=True)
    try:
        cmd.cmd = (0.4, 0.0)
        assert wait_for(lambda: abs(twist_of(odoms[-1])[0] - 0.4) < 1e-12, timeout=30), \
            spawn.output(sim)
    finally:
        cmd.close()
    # The ramp respects 0.1 m/s^2 over each measured step (in simulated time): 4 s of simulated
    # time, 1 s of wall time at x4, so that no single late step can span it.
    ramp = [m for m in odoms if twist_of(m)[0] > 0.0]
    steps = 0
    prev = odoms[odoms.index(ramp[0]) - 1]
    for m in ramp:
        dv = twist_of(m)[0] - twist_of(prev)[0]
        dt = elapsed(prev, m)
        assert dv <= 0.1 * dt + 1e-9
        steps += dv > 1e-12
        prev = m
    assert steps >= 4  # a ramp, not a jump
    # Timeout disabled: the robot keeps driving without new commands.
    n = len(odoms)
    assert wait_for(lambda: len(odoms) > n + 20, timeout=20)
    assert abs(twist_of(odoms[-1])[0] - 0.4) < 1e-12
    # Wheel slip: ground truth drifts away from odometry, both finite.
    # The ground truth of one odometry stamp travels on another topic, published after the
    # odometry: wait for that very message.
    assert wait_for(lambda: len(truth) > 40, timeout=20)
    last = odoms[-1]
    o = pose_of(last)
    key = stamp(last)
    assert wait_for(lambda: any(stamp(t) == key for t in reversed(list(truth))),
                    timeout=30), key
    g = [t for t in list(truth) if stamp(t) == key]
    assert g and all(math.isfinite(c) for c in pose_of(g[0]))
    assert math.hypot(o[0] - pose_of(g[0])[0], o[1] - pose_of(g[0])[1]) > 1e-6
    # /clock: the simulator owns time, stamps odometry with it, and runs 4x faster. The /clock
    # message of that stamp is published after the odometry too.
    assert wait_for(lambda: key in clock_ns, timeout=30), (key, max(clock_ns))
    assert wait_for(lambda: arrivals[-1] - arrivals[5] > 1.5, timeout=20)
    n = min(len(clocks), len(arrivals))
    c0, c1 = clocks[5], clocks[n - 1]
    sim_elapsed = (c1.clock.sec - c0.clock.sec) + (c1.clock.nanosec - c0.clock.nanosec) * 1e-9
    wall_elapsed = arrivals[n - 1] - arrivals[5]
    assert wall_elapsed > 1.0
    assert 3.0 < sim_elapsed / wall_elapsed < 5.0, (sim_elapsed, wall_elapsed)
    assert spawn.stop(sim) == 0, spawn.output(sim)


STALL_LINE = re.compile(r'step (\d+) ms after the last one \(period 20 ms\): this process was '
                        r'not scheduled')


def test_a_stalled_step_and_a_command_timeout_are_logged(spawn, probe):
    """A process that was not scheduled says so; each cmd_vel timeout is logged once."""
    odoms = probe.collect(Odometry, 'odom')
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-p', 'cmd_vel_timeout:=0.3'])
    assert wait_for(lambda: len(odoms) > 3, timeout=30), spawn.output(sim)
    timeout_line = 'cmd_vel: no command for 0.3 s (cmd_vel_timeout): braking to zero'

    def expiries() -> int:
        return spawn.output(sim).count(timeout_line)
    cmd = Commander(probe.node)
    try:
        for _ in range(2):
            cmd.cmd = (0.2, 0.0)
            assert wait_for(lambda: twist_of(odoms[-1]) == (0.2, 0.0), timeout=30)
            before = expiries()   # a pause in the command stream may already have logged one
            cmd.cmd = None
            assert wait_for(lambda b=before: expiries() == b + 1, timeout=30), spawn.output(sim)
            assert wait_for(lambda: twist_of(odoms[-1]) == (0.0, 0.0), timeout=30)
    finally:
        cmd.close()
    # Once: standing with the command expired, further steps log nothing more.
    logged, n = expiries(), len(odoms)
    assert wait_for(lambda: len(odoms) > n + 20, timeout=30)
    assert expiries() == logged, spawn.output(sim)

    def stalls() -> list[int]:
        return [int(ms) for ms in STALL_LINE.findall(spawn.output(sim))]
    # A loaded host may have stalled it already (one CI run: 325 ms at start): the warning is
    # throttled to one in 5 s, so the stall below comes 5.5 s after the last one logged.
    if stalls():
        count, since = len(stalls()), time.monotonic()
        deadline = since + 60.0
        while time.monotonic() - since < 5.5:
            assert time.monotonic() < deadline, spawn.output(sim)
            if len(stalls()) != count:
                count, since = len(stalls()), time.monotonic()
            time.sleep(0.05)
    # Stop the simulator for 0.6 s (a host that did not schedule it): the next step is late.
    n, before = len(odoms), len(stalls())
    os.kill(sim.pid, signal.SIGSTOP)
    time.sleep(0.6)
    os.kill(sim.pid, signal.SIGCONT)
    assert wait_for(lambda: any(ms >= 550 for ms in stalls()[before:]), timeout=30), \
        spawn.output(sim)
    assert wait_for(lambda: len(odoms) > n + 5, timeout=30)
    assert max(elapsed(a, b) for a, b in zip(odoms[n - 1:], odoms[n:])) > 0.5
    assert expiries() == logged   # the stall is no new expiry: the command had expired already
    assert spawn.stop(sim) == 0, spawn.output(sim)
