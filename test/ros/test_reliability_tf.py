"""Reliability of the transform transport: bad messages, dying publishers, clocks jumping back.

The subjects are real processes with a ``TransformListener`` (``tf_echo``) beside a listener in
the test process: every bad message on ``/tf`` must be refused and logged with its reason,
the process must keep running, and what the listeners hold must be exactly the good data.
"""

import math
import re
import signal
import sys
import time

from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from kin_ros.ros import Buffer, TransformListener
from kin_ros.ros.conversions import ns_to_time_msg, time_msg_to_ns
from kin_ros.ros.qos import TF_STATIC_TOPIC, TF_TOPIC, tf_qos, tf_static_qos

from conftest import wait_for
from procs import executable
from reliability_log import S, record


def msg(parent: str, child: str, stamp_ns: int, xyz=(0.0, 0.0, 0.0),
        wxyz=(1.0, 0.0, 0.0, 0.0)) -> TransformStamped:
    """Build a raw ``TransformStamped`` (no validation: bad values go out as they are)."""
    m = TransformStamped()
    m.header.frame_id, m.child_frame_id = parent, child
    m.header.stamp = ns_to_time_msg(stamp_ns)
    t, r = m.transform.translation, m.transform.rotation
    t.x, t.y, t.z = (float(v) for v in xyz)
    r.w, r.x, r.y, r.z = (float(v) for v in wxyz)
    return m


class TfPublisher:
    """Publish each ``TransformStamped`` as a one-transform ``TFMessage`` on ``topic``."""

    def __init__(self, node, topic: str, qos):
        self.pub = node.create_publisher(TFMessage, topic, qos)

    def publish(self, m: TransformStamped) -> None:
        self.pub.publish(TFMessage(transforms=[m]))

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()


def last_echo(text: str) -> tuple[str, list[float]] | None:
    """Return the last ``At time`` line of tf_echo's output and its translation."""
    blocks = re.findall(r'At time (\S+)\n- Translation: \[([^\]]*)\]', text)
    if not blocks:
        return None
    stamp, xyz = blocks[-1]
    return stamp, [float(v) for v in xyz.split(',')]


# (what, message, code the listener logs)
def bad_messages(t0: int) -> list[tuple[str, TransformStamped, str]]:
    """Return every kind of bad transform, each newer than the good data at ``t0``."""
    t = t0 + 5 * S
    return [
        ('NaN translation', msg('odom', 'base_link', t, (math.nan, 0, 0)), 'TF_NAN_INPUT'),
        ('+inf translation', msg('odom', 'base_link', t, (0, math.inf, 0)), 'TF_NAN_INPUT'),
        ('-inf rotation', msg('odom', 'base_link', t, wxyz=(1, 0, -math.inf, 0)),
         'TF_NAN_INPUT'),
        ('NaN rotation', msg('odom', 'base_link', t, wxyz=(math.nan, 0, 0, 0)),
         'TF_NAN_INPUT'),
        ('zero quaternion', msg('odom', 'base_link', t, wxyz=(0, 0, 0, 0)),
         'TF_DENORMALIZED_QUATERNION'),
        ('quaternion of norm 2', msg('odom', 'base_link', t, wxyz=(2, 0, 0, 0)),
         'TF_DENORMALIZED_QUATERNION'),
        ('quaternion of norm 1e300', msg('odom', 'base_link', t, wxyz=(1e300, 0, 0, 0)),
         'TF_DENORMALIZED_QUATERNION'),
        ('empty child_frame_id', msg('odom', '', t), 'TF_NO_CHILD_FRAME_ID'),
        ('empty frame_id', msg('', 'base_link', t), 'TF_NO_FRAME_ID'),
        ("frame_id '/'", msg('/', 'laser', t), 'TF_NO_FRAME_ID'),
        ('self-transform', msg('base_link', 'base_link', t), 'TF_SELF_TRANSFORM'),
        ("'/'-prefixed self-transform", msg('/odom', 'odom', t), 'TF_SELF_TRANSFORM'),
        ('cycle base_link -> odom', msg('base_link', 'odom', t), 'TF_CYCLE'),
        ('stamp at the end of builtin_interfaces/Time',
         msg('odom', 'base_link', (2**31 - 1) * S + 999_999_999, (9, 9, 9)), 'TF_FUTURE_DATA'),
        ('stamp 1 s after 1970', msg('odom', 'base_link', S, (9, 9, 9)), 'TF_OLD_DATA'),
        ('stamp before 1970', msg('odom', 'base_link', -5 * S, (9, 9, 9)), 'TF_BAD_STAMP'),
    ]


def test_bad_transforms_are_refused_logged_and_change_nothing(spawn, probe):
    node = probe.node
    buffer = Buffer(node=node)
    TransformListener(buffer, node)
    echo = spawn([executable('tf_echo'), 'odom', 'laser', '--rate', '20'])
    pub = TfPublisher(node, TF_TOPIC, tf_qos())
    static_pub = TfPublisher(node, TF_STATIC_TOPIC, tf_static_qos())
    assert wait_for(lambda: pub.get_subscription_count() >= 2, 30), spawn.output(echo)
    t0 = time.time_ns()
    static_pub.publish(msg('base_link', 'laser', 0, (0.0, 0.0, 0.5)))
    good = {}
    # Good data, out of order, with one stamp twice (the second replaces the first) and with
    # '/'-prefixed ids (stripped, the same frames).
    for k, x in ((0, 0.0), (2, 2.0), (1, 1.0), (3, 3.0), (3, 3.5), (4, 4.0)):
        stamp = t0 + k * S // 10
        good[stamp] = x
        pub.publish(msg('/odom' if k == 2 else 'odom', '/base_link' if k == 1 else 'base_link',
                        stamp, (x, 0.0, 0.0)))
    newest = t0 + 4 * S // 10
    assert wait_for(lambda: buffer.can_transform('odom', 'laser', Time(nanoseconds=newest)), 20)
    assert wait_for(lambda: (last_echo(spawn.output(echo)) or ('', [0]))[1][0] == 4.0, 30), \
        spawn.output(echo)

    bad = bad_messages(t0)
    for _, m, _ in bad:
        pub.publish(m)
    static_pub.publish(msg('odom', 'base_link', 0, (7.0, 7.0, 7.0)))   # dynamic -> static
    pub.publish(msg('base_link', 'laser', t0 + S, (7.0, 7.0, 7.0)))    # static -> dynamic
    final = t0 + 6 * S
    pub.publish(msg('odom', 'base_link', final, (6.0, 0.0, 0.0)))      # then good data again
    good[final] = 6.0
    assert wait_for(lambda: buffer.can_transform('odom', 'base_link', Time(nanoseconds=final)),
                    20)
    assert wait_for(lambda: (last_echo(spawn.output(echo)) or ('', [0]))[1][0] == 6.0, 30), \
        spawn.output(echo)

    # The process kept running and logged every reason (the static topic is another
    # writer: its message may arrive after the final dynamic one).
    codes = {code for _, _, code in bad} | {'TF_KIND_SWITCH'}
    assert wait_for(lambda: all(c in spawn.output(echo) for c in codes), 20), \
        [c for c in sorted(codes) if c not in spawn.output(echo)]
    assert echo.poll() is None
    out = spawn.output(echo)
    assert 'Traceback' not in out
    # tf_echo printed only good data: every translation it printed is one we sent.
    printed = {float(x.split(',')[0]) for x in re.findall(r'Translation: \[([^\]]*)\]', out)}
    assert printed <= set(good.values()), printed
    # The listener in this process holds exactly the good data.
    core = buffer.core
    assert core.frames() == ['base_link', 'laser', 'odom']
    info = core.frame_info('base_link')
    assert info.samples == len(good) and info.parent == 'odom' and not info.static
    assert core.frame_info('laser').static and core.parent_of('odom') is None
    for stamp, x in good.items():
        assert core.lookup_transform('odom', 'laser', stamp).translation_xyz == (x, 0.0, 0.5)
    assert wait_for(lambda: sum(core.rejection_counts.values()) == len(bad) + 2, 20), \
        core.rejection_counts
    record('transforms', 'bad TransformStamped on /tf into tf_echo and a listener: '
           'NaN/inf, zero/norm-2/norm-1e300 quaternions, empty and "/" ids, self, cycle, '
           'stamps in 2038, 1970 and before 1970, static<->dynamic switch; out-of-order, '
           'duplicate and "/"-prefixed good data',
           f'{len(bad) + 2} bad, {len(good) + 1} good messages',
           'none (all bad refused with their tf2 code, all good kept)')


def test_ten_thousand_frames_through_the_listener(probe):
    node = probe.node
    buffer = Buffer(node=node)
    TransformListener(buffer, node)
    pub = TfPublisher(node, TF_TOPIC, tf_qos())
    assert wait_for(lambda: pub.get_subscription_count() >= 1, 30)
    n, t0 = 10_000, time.time_ns()
    # Batches no bigger than the subscription's keep-last depth, so that none is overwritten.
    # The next batch waits for every frame of this one: the listener's callbacks run in two
    # threads, so a message taken before the batch's last one may be inserted after it.
    started = time.monotonic()
    for first in range(0, n, 100):
        batch = [f'frame_{i}' for i in range(first, first + 100)]
        for i, frame in enumerate(batch, first):
            pub.publish(msg('world', frame, t0, (i * 0.001, 0.0, 0.0)))
        assert wait_for(lambda b=batch: all(map(buffer.core.has_frame, b)), 30), \
            sorted(set(batch) - set(buffer.core.frames()))
    elapsed = time.monotonic() - started
    assert len(buffer.core.frames()) == n + 1
    for i in (0, 1234, 9999):
        got = buffer.core.lookup_transform('frame_0', f'frame_{i}', t0).translation_xyz
        assert got == pytest.approx((i * 0.001, 0.0, 0.0), abs=1e-12)
    record('transforms', '10,000 distinct frames through /tf into one listener',
           f'{n} messages in {elapsed:.1f} s', 'none')


SIM_ARGS = ['--ros-args', '-p', 'publish_rate:=50.0', '-p', 'cmd_vel_timeout:=0.0']
CMD = r"""
import sys, rclpy
from geometry_msgs.msg import Twist
rclpy.init()
node = rclpy.create_node('cmd_publisher')
pub = node.create_publisher(Twist, 'cmd_vel', 10)
msg = Twist()
msg.linear.x = float(sys.argv[1])
node.create_timer(0.05, lambda: pub.publish(msg))
print('publishing', flush=True)
rclpy.spin(node)
"""


def test_publishers_that_die_and_restart(spawn, probe):
    """SIGKILL the simulator and the command publisher, restart them: everyone carries on."""
    node = probe.node
    buffer = Buffer(node=node)
    TransformListener(buffer, node)
    odom = probe.collect(Odometry, 'odom')
    echo = spawn([executable('tf_echo'), 'odom', 'base_link', '--rate', '10'])
    sim = spawn([executable('diff_drive_sim'), *SIM_ARGS], name='sim_1')
    cmd = spawn([sys.executable, '-c', CMD, '0.2'], name='cmd_1')
    assert wait_for(lambda: odom and odom[-1].twist.twist.linear.x == 0.2, 40), \
        spawn.output(sim) + spawn.output(cmd)
    # The command publisher dies: the simulator keeps the last command (timeout off) and
    # follows the new publisher's command when one starts.
    spawn.stop(cmd, signal.SIGKILL)
    n = len(odom)
    assert wait_for(lambda: len(odom) > n + 25, 20)
    assert odom[-1].twist.twist.linear.x == 0.2 and sim.poll() is None
    cmd = spawn([sys.executable, '-c', CMD, '-0.3'], name='cmd_2')
    assert wait_for(lambda: odom[-1].twist.twist.linear.x == -0.3, 40), spawn.output(cmd)
    # The simulator dies: the listeners keep their data; a new simulator starts from its
    # initial pose and they follow it (its stamps are newer).
    before_kill = time_msg_to_ns(odom[-1].header.stamp)
    spawn.stop(sim, signal.SIGKILL)
    assert buffer.can_transform('odom', 'base_link', Time(nanoseconds=before_kill))
    sim = spawn([executable('diff_drive_sim'), *SIM_ARGS], name='sim_2')
    assert wait_for(lambda: time_msg_to_ns(odom[-1].header.stamp) > before_kill + S // 2
                    and odom[-1].twist.twist.linear.x == -0.3, 40), spawn.output(sim)
    # The transform at one odometry stamp (the list grows meanwhile: compare with that message).
    last = odom[-1]
    newest = time_msg_to_ns(last.header.stamp)
    assert wait_for(lambda: buffer.can_transform('odom', 'base_link', Time(nanoseconds=newest)),
                    20)
    x = buffer.core.lookup_transform('odom', 'base_link', newest).translation_xyz[0]
    assert x == pytest.approx(last.pose.pose.position.x, abs=1e-12) and x < 0.0
    # tf_echo followed the restarted simulator too, without a traceback.
    assert wait_for(lambda: (last_echo(spawn.output(echo)) or ('', [1.0]))[1][0] < 0.0, 30), \
        spawn.output(echo)
    assert echo.poll() is None and 'Traceback' not in spawn.output(echo)
    record('faults', 'SIGKILL and restart of the simulator and of the cmd_vel publisher',
           '1 + 1 restarts', 'none (listener, tf_echo and simulator carried on)')


def test_clock_jump_back_clears_the_dynamic_buffer_of_a_running_node(spawn, probe):
    node = probe.node
    clock = node.create_publisher(Clock, '/clock', 10)
    pub = TfPublisher(node, TF_TOPIC, tf_qos())
    static_pub = TfPublisher(node, TF_STATIC_TOPIC, tf_static_qos())
    echo = spawn([executable('tf_echo'), 'odom', 'laser', '--rate', '10', '--ros-args',
                  '-p', 'use_sim_time:=true'])
    assert wait_for(lambda: pub.get_subscription_count() >= 1
                    and clock.get_subscription_count() >= 1, 30), spawn.output(echo)
    static_pub.publish(msg('base_link', 'laser', 0, (0.0, 0.0, 0.5)))

    ticks = [0]

    def run(at_s: float, x: float) -> bool:
        # tf_echo's timer runs on the sim clock: advance it 50 ms per call.
        ticks[0] += 1
        stamp = int(at_s * S) + ticks[0] * S // 20
        clock.publish(Clock(clock=ns_to_time_msg(stamp)))
        pub.publish(msg('odom', 'base_link', stamp, (x, 0.0, 0.0)))
        got = last_echo(spawn.output(echo))
        return got is not None and got[1][0] == x

    assert wait_for(lambda: run(100.0, 1.0), 30), spawn.output(echo)
    # Let the old timeline's last transform arrive before the clock jumps (see the report:
    # one that arrives after the jump is kept and makes the new timeline "old data").
    ticks[0] += 1
    last = 100 * S + ticks[0] * S // 20
    pub.publish(msg('odom', 'base_link', last, (1.0, 0.0, 0.0)))

    def printed_last() -> bool:
        ticks[0] += 1      # the clock moves on (tf_echo's timer needs it), no new transforms
        clock.publish(Clock(clock=ns_to_time_msg(100 * S + ticks[0] * S // 20)))
        return (last_echo(spawn.output(echo)) or ('',))[0] == f'{last // S}.{last % S:09d}'
    assert wait_for(printed_last, 30), spawn.output(echo)
    # The simulation restarts at 5 s: without clearing, 5 s would be "old data" for ever.
    assert wait_for(lambda: run(5.0, 2.0), 30), spawn.output(echo)
    out = spawn.output(echo)
    assert re.search(r'jump back in time of 9\d\.\d{3} s: clearing', out), out
    assert 'TF_OLD_DATA' not in out and echo.poll() is None
    assert last_echo(out)[1] == [2.0, 0.0, 0.5]    # the static transform was kept
    record('faults', 'sim clock jumps back 95 s under a running tf_echo', '1 jump',
           'none (dynamic buffer cleared, static kept, new data accepted)')


def test_old_transforms_arriving_after_the_clock_jumped_back_do_not_block(spawn, probe):
    """Transforms of the old timeline still in flight when the clock jumps back.

    Before the fix one of them, inserted after the jump's clear, made every transform of the
    new timeline TF_OLD_DATA until the clock caught up with it (95 s here).
    """
    node = probe.node
    clock = node.create_publisher(Clock, '/clock', 10)
    pub = TfPublisher(node, TF_TOPIC, tf_qos())
    echo = spawn([executable('tf_echo'), 'odom', 'base_link', '--rate', '10', '--ros-args',
                  '-p', 'use_sim_time:=true'])
    assert wait_for(lambda: pub.get_subscription_count() >= 1
                    and clock.get_subscription_count() >= 1, 30), spawn.output(echo)
    ticks = [0]

    def run(at_s: float, x: float) -> bool:
        ticks[0] += 1
        stamp = int(at_s * S) + ticks[0] * S // 20
        clock.publish(Clock(clock=ns_to_time_msg(stamp)))    # the clock, then a transform
        pub.publish(msg('odom', 'base_link', stamp, (x, 0.0, 0.0)))
        got = last_echo(spawn.output(echo))
        return got is not None and got[1][0] == x

    assert wait_for(lambda: run(100.0, 1.0), 30), spawn.output(echo)
    assert wait_for(lambda: run(5.0, 2.0), 30), spawn.output(echo)[-2000:]
    assert echo.poll() is None and 'Traceback' not in spawn.output(echo)
    record('faults', 'sim clock jumps back while transforms of the old timeline are in flight',
           '1 jump', 'none (the late old transforms are cleared too)')


def test_tf_monitor_reports_only_the_accepted_transforms(spawn, probe):
    """tf_monitor's report lists base_link alone, at its real rate, among bad transforms.

    Before the fix, refused transforms reached its statistics: frames '' and 'laser' (parent
    '/') were listed, and base_link's rate (0 Hz) and delays (1.8e9 s) came from garbage stamps.
    """
    pub = TfPublisher(probe.node, TF_TOPIC, tf_qos())
    mon = spawn([executable('tf_monitor'), '-t', '4'])
    assert wait_for(lambda: pub.get_subscription_count() >= 1, 30), spawn.output(mon)
    t0 = time.time_ns()
    k = 0
    started = time.monotonic()
    while mon.poll() is None and time.monotonic() - started < 60:
        pub.publish(msg('odom', 'base_link', t0 + k * S // 50, (k * 0.01, 0, 0)))
        if k % 10 == 5:
            for _, m, _ in bad_messages(t0):
                pub.publish(m)
        k += 1
        time.sleep(0.02)   # the publisher's 50 Hz period, not a wait for a condition
    out = spawn.output(mon)
    frames = re.findall(r'Frame: (\S*), parent (\S*), .* rate ([\d.]+) Hz, Average Delay: '
                        r'(\S+), Max Delay: (\S+)', out)
    assert [(f, p) for f, p, *_ in frames] == [('base_link', 'odom')], out
    rate, worst = float(frames[0][2]), float(frames[0][4])
    assert 20.0 < rate < 80.0 and worst < 5.0, out   # 50 Hz sent; delays of a loaded machine
