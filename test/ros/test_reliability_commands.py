"""Reliability of the simulators under bad and excessive commands.

NaN and infinite commands are dropped with a warning, huge ones are clamped by the configured
limits, the Ackermann car reverses within its steering limit, a publisher of the other message
type on ``cmd_vel`` is ignored, and a ``cmd_vel`` flood from another process neither slows the
odometry (its rate is counted over a window) nor delays the effect of a command for long (the
flood's ``linear.x`` is its send time, so every odometry message carries the age of the command
it obeyed).
"""

import math
import re
import sys
import threading
import time

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.qos import QoSProfile

from kin_ros.ros.conversions import time_msg_to_ns

from conftest import wait_for
from procs import executable
from reliability_log import SCALE, S, record


def twist(v: float, w: float = 0.0) -> Twist:
    """Return a Twist with ``linear.x = v`` (m/s) and ``angular.z = w`` (rad/s)."""
    m = Twist()
    m.linear.x, m.angular.z = float(v), float(w)
    return m


def stamped(v: float, w: float = 0.0) -> TwistStamped:
    """Return a TwistStamped with ``linear.x = v`` and ``angular.z = w``."""
    m = TwistStamped()
    m.header.frame_id = 'base_link'
    m.twist = twist(v, w)
    return m


class Steady:
    """Publish one command at 20 Hz from the probe until told otherwise."""

    def __init__(self, node, msg_type=Twist, topic: str = 'cmd_vel'):
        self.pub = node.create_publisher(msg_type, topic, QoSProfile(depth=10))
        self.msg = None
        self.timer = node.create_timer(0.05, self._tick)

    def _tick(self) -> None:
        if self.msg is not None:
            self.pub.publish(self.msg)


def odom_twist(m: Odometry) -> tuple[float, float]:
    return m.twist.twist.linear.x, m.twist.twist.angular.z


def finite(m: Odometry) -> bool:
    p, q = m.pose.pose.position, m.pose.pose.orientation
    return all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w,
                                          *odom_twist(m)))


def test_non_finite_commands_are_dropped_and_huge_ones_clamped(spawn, probe):
    odoms = probe.collect(Odometry, 'odom')
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-p', 'cmd_vel_timeout:=0.0',
                 '-p', 'linear.x.max_velocity:=1.0', '-p', 'linear.x.min_velocity:=-1.0',
                 '-p', 'angular.z.max_velocity:=2.0', '-p', 'angular.z.min_velocity:=-2.0'])
    cmd = Steady(probe.node)
    cmd.msg = twist(0.5, 0.25)
    assert wait_for(lambda: odoms and odom_twist(odoms[-1]) == (0.5, 0.25), 40), \
        spawn.output(sim)
    bad = [(math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (-math.inf, 0.0),
           (0.0, math.inf), (math.nan, math.inf)]
    for v, w in bad:
        cmd.msg = None
        for _ in range(5):
            cmd.pub.publish(twist(v, w))
        n = len(odoms)
        assert wait_for(lambda n=n: len(odoms) > n + 5, 20)
        assert odom_twist(odoms[-1]) == (0.5, 0.25)      # the last good command holds
    assert 'dropping cmd_vel with a non-finite value' in spawn.output(sim)
    # Huge finite commands are obeyed up to the configured limits.
    for v, w, want in ((1e300, -1e300, (1.0, -2.0)), (-1e300, 1e300, (-1.0, 2.0)),
                       (1e18, 1e-300, (1.0, 1e-300))):
        cmd.msg = twist(v, w)
        assert wait_for(lambda want=want: odom_twist(odoms[-1]) == want, 20), (v, w)
    assert all(finite(m) for m in odoms) and sim.poll() is None
    record('commands', 'NaN/inf cmd_vel (6 kinds x5) and +-1e300 with limits set',
           f'{len(bad) * 5} non-finite, 3 huge commands', 'none (dropped / clamped, odometry '
           'finite, node alive)')



@pytest.mark.parametrize('node', ['diff_drive_sim', 'ackermann_sim'])
def test_a_command_that_overflows_the_simulation_stops_the_robot(spawn, probe, node):
    """No limits set (the default): linear.x = 1.7e308 overflows the wheel angles at once.

    Before the fix, math.remainder(inf, 2 pi) ended the node ('math domain error', exit 2).
    """
    odoms = probe.collect(Odometry, 'odom')
    sim = spawn([executable(node), '--ros-args', '-p', 'cmd_vel_timeout:=0.0'])
    cmd = Steady(probe.node)
    cmd.msg = twist(0.2, 0.1)
    assert wait_for(lambda: odoms and odom_twist(odoms[-1]) == (0.2, pytest.approx(0.1)), 40), \
        spawn.output(sim)
    cmd.msg = twist(1.7e308, 0.3)
    assert wait_for(lambda: 'overflows the simulation: stopping' in spawn.output(sim), 20), \
        spawn.output(sim)
    n = len(odoms)
    assert wait_for(lambda: len(odoms) > n + 25, 20)
    assert sim.poll() is None and all(finite(m) for m in odoms)
    assert odom_twist(odoms[-1]) == (0.0, 0.0)        # stopped where it was
    cmd.msg = twist(0.3, 0.0)                          # and still obeys sane commands
    assert wait_for(lambda: odom_twist(odoms[-1]) == (0.3, 0.0), 20)
    assert 'Traceback' not in spawn.output(sim)
    record('commands', f'linear.x = 1.7e308 with no limits set ({node})', 'a 20 Hz stream',
           'none (the robot stops with a warning; the node used to die)')

def test_ackermann_in_reverse_stays_within_its_steering_limit(spawn, probe):
    odoms = probe.collect(Odometry, 'odom')
    wheelbase, max_steer = 0.26, 0.5
    sim = spawn([executable('ackermann_sim'), '--ros-args', '-p', 'cmd_vel_timeout:=0.0'])
    cmd = Steady(probe.node)
    w_max = math.tan(max_steer) / wheelbase       # yaw rate per m/s at full lock
    for v, w in ((-1.0, 0.5), (-1.0, 100.0), (-0.2, -1e300), (-1e3, 0.0)):
        cmd.msg = twist(v, w)
        want_w = math.copysign(min(abs(w), w_max * abs(v)), w) if w else 0.0

        def reached(v=v, want_w=want_w) -> bool:
            if not odoms:
                return False
            got_v, got_w = odom_twist(odoms[-1])
            return got_v == v and got_w == pytest.approx(want_w, rel=1e-9, abs=1e-12)
        assert wait_for(reached, 30), (v, w, odoms[-1].twist.twist if odoms else None,
                                       spawn.output(sim)[-2000:])
        # Driving backwards: the heading rate is the one asked for, up to full lock.
        n = len(odoms)
        assert wait_for(lambda n=n: len(odoms) > n + 10, 20)
        run = odoms[n:]
        a, b = run[0], run[-1]
        dt = (time_msg_to_ns(b.header.stamp) - time_msg_to_ns(a.header.stamp)) * 1e-9
        yaw = [2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
               for m in (a, b)]
        dyaw = math.remainder(yaw[1] - yaw[0], 2 * math.pi)
        if abs(want_w * dt) < math.pi:
            assert dyaw == pytest.approx(want_w * dt, abs=1e-6)
        dx = b.pose.pose.position.x - a.pose.pose.position.x
        dy = b.pose.pose.position.y - a.pose.pose.position.y
        heading = yaw[0]
        # Moving backwards: the displacement points against the heading (short arcs).
        if abs(want_w * dt) < 1.0:
            assert dx * math.cos(heading) + dy * math.sin(heading) < 0.0
    assert all(finite(m) for m in odoms) and sim.poll() is None
    assert 'Traceback' not in spawn.output(sim)
    record('commands', 'negative speeds on the Ackermann car with yaw rates up to 1e300',
           '4 commands', 'none (reverse, yaw rate clamped by the steering lock)')


PUBLISH = r"""
import sys, rclpy
from geometry_msgs.msg import Twist, TwistStamped
rclpy.init()
node = rclpy.create_node('cmd_' + sys.argv[1])
kind, v = sys.argv[1], float(sys.argv[2])
msg = TwistStamped() if kind == 'stamped' else Twist()
(msg.twist if kind == 'stamped' else msg).linear.x = v
pub = node.create_publisher(type(msg), '/cmd_vel', 10)
node.create_timer(0.05, lambda: pub.publish(msg))
rclpy.spin(node)
"""


def test_stamped_and_unstamped_publishers_alternating_on_one_cmd_vel(spawn, probe):
    """Each simulator follows the publishers of its own type and ignores the others."""
    plain = probe.collect(Odometry, '/plain/odom')
    with_stamp = probe.collect(Odometry, '/stamped/odom')
    common = ['-p', 'cmd_vel_timeout:=0.0', '-r', 'cmd_vel:=/cmd_vel']
    sims = [spawn([executable('diff_drive_sim'), '--ros-args', '-r', '__ns:=/plain', *common],
                  name='plain_sim'),
            spawn([executable('diff_drive_sim'), '--ros-args', '-r', '__ns:=/stamped',
                   '-p', 'use_stamped_vel:=true', *common], name='stamped_sim')]

    def publisher(kind: str, v: float):
        return spawn([sys.executable, '-c', PUBLISH, kind, str(v)], name=f'{kind}_{v}')

    def last_v(odoms: list) -> float | None:
        return odom_twist(odoms[-1])[0] if odoms else None

    steps = [('plain', 0.3), ('stamped', 0.9), ('plain', 0.4), ('stamped', 0.7)]
    current = {}
    for kind, v in steps:
        if kind in current:
            spawn.stop(current[kind])
        current[kind] = publisher(kind, v)
        odoms = plain if kind == 'plain' else with_stamp
        assert wait_for(lambda odoms=odoms, v=v: last_v(odoms) == v, 40), \
            spawn.output(sims[0] if kind == 'plain' else sims[1])
    assert {odom_twist(m)[0] for m in plain} <= {0.0, 0.3, 0.4}
    assert {odom_twist(m)[0] for m in with_stamp} <= {0.0, 0.9, 0.7}
    assert all(s.poll() is None for s in sims)
    assert not any('Traceback' in spawn.output(s) for s in sims)
    record('commands', 'Twist and TwistStamped publishers alternating on one cmd_vel',
           f'{len(steps)} publishers, {len(plain) + len(with_stamp)} odometry messages',
           'none (each simulator follows its own type only)')


FLOOD = r"""
import sys, time, rclpy
from geometry_msgs.msg import Twist
from rclpy.qos import QoSProfile
from kin_ros.process_group import lower_session_priority
duration, rate, base = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
# Below the simulator's priority: what is measured is how the simulator copes with the flood
# it receives, not how much of a loaded machine's CPU the flooding process takes from it.
lower_session_priority(10)
rclpy.init()
node = rclpy.create_node('cmd_flood')
pub = node.create_publisher(Twist, 'cmd_vel', QoSProfile(depth=10))
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
print('flooding', flush=True)
msg = Twist()
n, start = 0, time.monotonic()
period = 1.0 / rate if rate > 0 else 0.0
while True:
    now = time.monotonic()
    if now - start >= duration:
        break
    if period and n > (now - start) / period:
        continue
    msg.linear.x = time.time() - base   # the send time rides on the command
    pub.publish(msg)
    n += 1
elapsed = time.monotonic() - start
print(f'sent {n} in {elapsed:.3f} s = {n / elapsed:.0f} Hz', flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def run_flood(spawn, probe, duration_s: float, rate_hz: float) -> dict:
    """Flood ``cmd_vel`` of a 50 Hz diff_drive_sim; measure odometry rate and command age."""
    base = float(int(time.time()))
    got: list[tuple[float, Odometry]] = []
    lock = threading.Lock()

    def on_odom(m: Odometry) -> None:
        with lock:
            got.append((time.time(), m))
    probe.node.create_subscription(Odometry, 'odom', on_odom, QoSProfile(depth=1000))
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-p', 'cmd_vel_timeout:=0.0',
                 '-p', 'publish_rate:=50.0'])
    assert wait_for(lambda: len(got) > 20, 40), spawn.output(sim)
    # The rate without the flood, over 2 s of stamps.
    t_quiet = time_msg_to_ns(got[-1][1].header.stamp)
    assert wait_for(lambda: time_msg_to_ns(got[-1][1].header.stamp) > t_quiet + 2 * S, 20)
    quiet = [m for _, m in list(got) if t_quiet < time_msg_to_ns(m.header.stamp)
             <= t_quiet + 2 * S]
    flood = spawn([sys.executable, '-c', FLOOD, str(duration_s), str(rate_hz), repr(base)],
                  name='cmd_flood')
    assert wait_for(lambda: 'sent ' in spawn.output(flood), duration_s + 60), \
        spawn.output(flood)
    out = spawn.output(flood)
    sent, took = re.search(r'sent (\d+) in ([\d.]+) s', out).groups()
    sent, took = int(sent), float(took)
    # A window well inside the flood: from 0.5 s after the first flooded command was obeyed
    # to 0.5 s before the last.
    n_before = len(got)
    assert wait_for(lambda: len(got) > n_before + 10, 20)
    with lock:
        rows = list(got)
    flooded = [(t, m) for t, m in rows if m.twist.twist.linear.x > 1.0]
    t_first = time_msg_to_ns(flooded[0][1].header.stamp)
    t_last = time_msg_to_ns(flooded[-1][1].header.stamp)
    lo, hi = t_first + S // 2, t_last - S // 2
    window = [(t, m) for t, m in flooded if lo <= time_msg_to_ns(m.header.stamp) < hi]
    span_s = (hi - lo) * 1e-9
    ages = np.array([t - (base + m.twist.twist.linear.x) for t, m in window])
    stamps = np.array([time_msg_to_ns(m.header.stamp) for _, m in window])
    return {'sent': sent, 'send_rate_hz': sent / took, 'quiet_rate_hz': len(quiet) / 2.0,
            'flood_rate_hz': len(window) / span_s, 'window_s': span_s,
            'age_p50_s': float(np.median(ages)), 'age_p99_s': float(np.percentile(ages, 99)),
            'age_max_s': float(ages.max()), 'gap_max_s': float(np.diff(stamps).max()) * 1e-9,
            'sim_alive': sim.poll() is None}


def _check_flood(spawn, probe, duration_s: float, rate_hz: float) -> None:
    r = run_flood(spawn, probe, duration_s, rate_hz)
    assert r['sim_alive']
    # The odometry rate holds within 10 % of the 50 Hz it is configured for. Counted over a
    # window of >= 1 s of stamps, so one message more or less is 2 %; the rest is the slack
    # a loaded 2-core machine needs.
    assert r['flood_rate_hz'] == pytest.approx(50.0, rel=0.10), r
    # The latency stays bounded: every odometry message obeys a command sent less than 1 s
    # before it arrived (one 20 ms step plus DDS; the bound leaves room for scheduler stalls
    # of a loaded machine, and a queue that grew with the flood would exceed it at once).
    assert r['age_max_s'] < 1.0, r
    record('commands', f'cmd_vel flood from another process, {duration_s:g} s'
           + (f' paced at {rate_hz:g} Hz' if rate_hz else ' as fast as rclpy publishes'),
           f'{r["sent"]} commands at {r["send_rate_hz"]:.0f} Hz',
           f'odometry {r["flood_rate_hz"]:.1f} Hz under flood vs {r["quiet_rate_hz"]:.1f} '
           f'quiet (50 configured); command age p50 {r["age_p50_s"] * 1e3:.1f} ms, p99 '
           f'{r["age_p99_s"] * 1e3:.1f} ms, max {r["age_max_s"] * 1e3:.1f} ms', **r)


def test_cmd_vel_flood_keeps_the_odometry_rate_and_a_bounded_latency(spawn, probe):
    _check_flood(spawn, probe, 4.0, 0.0)


@pytest.mark.soak
@pytest.mark.timeout(900)
def test_soak_cmd_vel_flood_at_10_khz_for_10_s(spawn, probe):
    _check_flood(spawn, probe, max(10.0 * SCALE, 2.5), 10_000.0)
