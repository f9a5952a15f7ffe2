"""Drive diff_drive_sim with cmd_vel, record it with mcap_record, check the run offline."""

import math
import re
import signal
import threading

from geometry_msgs.msg import Twist, Vector3
from nav_msgs.msg import Odometry
import numpy as np
import pytest

from kin_ros.bag import buffer_from_bag, read_messages, summary, trajectory

from conftest import assert_receive_rate_follows_stamps, wait_for
from procs import executable

V_CMD = 0.4   # m/s
W_CMD = 0.5   # rad/s
TOPICS = ('/odom', '/tf', '/joint_states', '/cmd_vel')


def _count(output: str, topic: str) -> int:
    found = re.findall(rf'{re.escape(topic)} (\d+) msgs', output)
    return int(found[-1]) if found else 0


def _arc(v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Return the body-frame displacement (dx, dy, dyaw) of a constant twist over dt."""
    if abs(w) < 1e-12:
        return v * dt, 0.0, 0.0
    return v / w * math.sin(w * dt), v / w * (1 - math.cos(w * dt)), w * dt


def test_recorded_drive_matches_the_command(spawn, probe, tmp_path):
    bag = tmp_path / 'drive'
    cmd_pub = probe.node.create_publisher(Twist, '/cmd_vel', 10)
    # A command timeout well above a loaded machine's scheduling stalls of the commander thread:
    # the drive under the command must be one uninterrupted stretch.
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-p', 'cmd_vel_timeout:=3.0'],
                name='diff_drive_sim')
    rec = spawn([executable('mcap_record'), '-o', bag, *TOPICS], name='mcap_record')
    assert wait_for(lambda: all(f'subscribed {t} ' in spawn.output(rec) for t in TOPICS), 30), \
        spawn.output(rec) + spawn.output(sim)
    stop = threading.Event()

    def command():
        while not stop.is_set():
            cmd_pub.publish(Twist(linear=Vector3(x=V_CMD), angular=Vector3(z=W_CMD)))
            stop.wait(0.05)

    seen = probe.collect(Odometry, '/odom')
    commander = threading.Thread(target=command, daemon=True)
    commander.start()
    try:
        # Once the sim moves under the command, record 100 more odometry messages.
        assert wait_for(lambda: any(math.isclose(m.twist.twist.linear.x, V_CMD)
                                    for m in seen[-5:]), 30), spawn.output(sim)
        start = _count(spawn.output(rec), '/odom')
        assert wait_for(lambda: _count(spawn.output(rec), '/odom') >= start + 100, 40), \
            spawn.output(rec)
    finally:
        stop.set()
        commander.join()
    assert spawn.stop(rec, signal.SIGINT, timeout=20) == 0

    traj = trajectory(bag, '/odom')
    moving = np.flatnonzero(np.isclose(traj.v, V_CMD) & np.isclose(traj.w, W_CMD))
    assert len(moving) >= 50
    first, last = moving[0], moving[-1]
    assert np.all(np.diff(moving) == 1)  # one uninterrupted stretch under the command
    # Pose against the commanded motion: from the first to the last commanded sample the
    # robot moved along the arc of (V_CMD, W_CMD) for the elapsed stamp time.
    dt = traj.t[last] - traj.t[first]
    dx, dy, dyaw = _arc(V_CMD, W_CMD, dt)
    c, s = math.cos(traj.yaw[first]), math.sin(traj.yaw[first])
    assert traj.x[last] == pytest.approx(traj.x[first] + c * dx - s * dy, abs=1e-6)
    assert traj.y[last] == pytest.approx(traj.y[first] + s * dx + c * dy, abs=1e-6)
    assert math.remainder(traj.yaw[last] - traj.yaw[first] - dyaw, 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-6)
    # Rates: the receive-time rate equals the stamped rate; both near the sim's 50 Hz.
    info = summary(bag)
    assert_receive_rate_follows_stamps(bag, info, '/odom')
    stamped_rate = (len(traj.t) - 1) / (traj.t[-1] - traj.t[0])
    assert stamped_rate == pytest.approx(50.0, rel=0.3)
    assert info.topics['/cmd_vel'].count > 10
    # Transforms: offline lookups reproduce the odometry poses at their stamps.
    # The recorder stopped at an arbitrary moment: the transform of the last odometry stamp
    # travels on another topic and may not have been recorded. Look up the last one it holds.
    buf = buffer_from_bag(bag)
    newest_tf = buf.frame_info('base_link').latest_stamp_ns
    covered = [k for k in moving if traj.stamp_ns[k] <= newest_tf]
    assert covered and covered[0] == first and len(covered) >= 50
    for k in (first, (first + covered[-1]) // 2, covered[-1]):
        stamp_ns = int(traj.stamp_ns[k])
        T = buf.lookup_transform('odom', 'base_link', stamp_ns)
        assert T.translation_xyz[0] == pytest.approx(traj.x[k], abs=1e-6)
        assert T.translation_xyz[1] == pytest.approx(traj.y[k], abs=1e-6)
        assert math.remainder(T.transform.yaw - traj.yaw[k], 2 * math.pi) == pytest.approx(
            0.0, abs=1e-6)
    joints = [m for _, m, _ in read_messages(bag, ['/joint_states'])]
    assert joints and set(joints[-1].name) == {'left_wheel_joint', 'right_wheel_joint'}
