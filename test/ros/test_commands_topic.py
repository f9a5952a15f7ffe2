"""``kin_ros topic`` against the simulators over loopback DDS.

echo's YAML is parsed back and compared with the message that was published, pub drives a
simulator, hz agrees with the publisher's own rate (its header stamps) within 5 %, bw with the
serialized size; unknown topics and types are one-line errors with exit status 1.
"""

import re
import signal
import subprocess
import time

from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
import yaml

from kin_ros.interfaces import message_from_yaml

from conftest import wait_for
from procs import executable

HZ_LINE = re.compile(r'average rate: (\d+\.\d{3})\n\tmin: \d+\.\d{3}s max: \d+\.\d{3}s '
                     r'std dev: \d+\.\d{5}s window: (\d+)\n')


def cli(*args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    """Run ``kin_ros ARGS`` to its end; stdout and stderr as text."""
    return subprocess.run([executable('kin_ros'), *args], capture_output=True, text=True,
                          timeout=timeout)


def ask_until(first: subprocess.CompletedProcess, args: list[str], shows,
              timeout: float = 60.0) -> subprocess.CompletedProcess:
    """Run ``kin_ros ARGS`` again until ``shows(result)`` or ``timeout`` s; return the last.

    Without a daemon a command sees what it discovered in its own second or two, and a loaded
    machine may not have shown it everything yet (a node before its endpoints).
    """
    result, deadline = first, time.monotonic() + timeout
    while not shows(result) and time.monotonic() < deadline:
        result = cli(*args)
    return result


def cli_all(*commands: list[str], timeout: float = 120.0) -> list[subprocess.CompletedProcess]:
    """Run several ``kin_ros`` commands at once (each discovers the graph by itself)."""
    procs = [subprocess.Popen([executable('kin_ros'), *args], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for args in commands]
    results = []
    try:
        for args, proc in zip(commands, procs):
            out, err = proc.communicate(timeout=timeout)
            results.append(subprocess.CompletedProcess([*args], proc.returncode, out, err))
    finally:   # a timeout or an interrupted test leaves none of them running
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return results


def start_sim(spawn, namespace: str, *params: str):
    """Start ``diff_drive_sim`` as ``/<namespace>/sim`` with ``-p`` settings ``params``."""
    args = [executable('diff_drive_sim'), '--ros-args', '-r', f'__ns:=/{namespace}',
            '-r', '__node:=sim']
    for p in params:
        args += ['-p', p]
    return spawn(args, name=f'sim_{namespace}')


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def documents(text: str) -> list[str]:
    """Split echo's output into the YAML documents before each ``---`` line."""
    return [d for d in text.split('---\n') if d.strip()]


def test_echo_yaml_is_the_published_message(spawn, probe):
    start_sim(spawn, 'cmd_echo', 'publish_rate:=20.0')
    odoms = probe.collect(Odometry, '/cmd_echo/odom')
    joints_pub = probe.node.create_publisher(JointState, '/cmd_echo/test_joints', 10)
    sent: list[JointState] = []

    def send() -> None:
        msg = JointState(name=['left', 'right'], position=[0.5 * len(sent), -1e-9],
                         velocity=[3.25, 1e17], effort=[])
        msg.header.frame_id = "it's base_link: 1"
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + len(sent), 999_999_999
        sent.append(msg)
        joints_pub.publish(msg)
    probe.node.create_timer(0.05, send)
    assert wait_for(lambda: odoms, 30.0), 'no odometry from the simulator'
    # The graph the commands see (the daemon's) has both topics: as a user would check first.
    ask_until(cli('topic', 'list'), ['topic', 'list'],
              lambda r: {'/cmd_echo/odom', '/cmd_echo/test_joints'} <= set(r.stdout.split()))

    out, joints, field, csv = cli_all(
        ['topic', 'echo', '/cmd_echo/odom', '--once'],
        ['topic', 'echo', 'cmd_echo/test_joints', '--once'],      # relative name, from /
        ['topic', 'echo', '/cmd_echo/test_joints', '--once', '--field', 'name'],
        ['topic', 'echo', '/cmd_echo/test_joints', 'sensor_msgs/msg/JointState', '--once',
         '--csv', '--qos-reliability', 'reliable'])
    assert out.returncode == 0, out.stderr
    assert out.stdout.endswith('\n---\n') and len(documents(out.stdout)) == 1
    echoed, _ = message_from_yaml(Odometry, documents(out.stdout)[0])
    same = [m for m in list(odoms) if stamp_ns(m) == stamp_ns(echoed)]
    assert same and echoed == same[0]
    assert yaml.safe_load(out.stdout.split('---')[0])['child_frame_id'] == 'cmd_echo/base_link'

    assert joints.returncode == 0, joints.stderr
    echoed, _ = message_from_yaml(JointState, documents(joints.stdout)[0])
    assert echoed == sent[echoed.header.stamp.sec - 1000]
    assert field.stdout == "['left', 'right']\n---\n"
    assert csv.returncode == 0, csv.stderr
    fields = csv.stdout.strip().split(',')
    assert fields[1:] == ['999999999', "it's base_link: 1", 'left', 'right',
                          str(0.5 * (int(fields[0]) - 1000)), '-1e-09', '3.25', '1e+17', '']


def test_echo_errors_are_one_line(spawn, probe):
    start_sim(spawn, 'cmd_err', 'publish_rate:=10.0')
    odoms = probe.collect(Odometry, '/cmd_err/odom')
    assert wait_for(lambda: odoms, 30.0)
    # The suggestions name what the graph holds: wait until it holds the simulator's topic.
    ask_until(cli('topic', 'list'), ['topic', 'list'], lambda r: '/cmd_err/odom' in r.stdout)
    cases = [
        (['topic', 'echo', '/cmd_err/odm', '--once'],
         "kin_ros topic: Could not determine the type for the passed topic '/cmd_err/odm' (did "
         'you mean /cmd_err/odom?)'),
        (['topic', 'echo', '/cmd_err/odom', 'nope_msgs/msg/Odometry', '--once'],
         "kin_ros topic: message type 'nope_msgs/msg/Odometry' is not installed: no Python "
         "package 'nope_msgs'"),
        (['topic', 'echo', '/cmd_err/odom', '--once', '--field', 'pose.pos'],
         "kin_ros topic: Invalid field 'pose.pos': 'PoseWithCovariance' object has no attribute "
         "'pos' (did you mean pose? fields: pose, covariance)"),
        (['topic', 'hz', '/cmd_err/odometry'],
         "kin_ros topic: Unknown topic '/cmd_err/odometry' (did you mean /cmd_err/odom?)"),
    ]
    quiet = ['topic', 'echo', '/cmd_err/quiet', 'std_msgs/msg/String', '--timeout', '1']
    *outs, silent = cli_all(*[args for args, _ in cases], quiet)
    for (args, line), out in zip(cases, outs):
        assert out.returncode == 1, (args, out.stdout, out.stderr)
        assert out.stderr.startswith(line) and out.stderr.count('\n') == 1, out.stderr
    # Nothing publishes on the last topic: --timeout ends echo silently, as ros2cli.
    assert (silent.returncode, silent.stdout, silent.stderr) == (0, '', '')


def test_pub_drives_the_simulator(spawn, probe):
    start_sim(spawn, 'cmd_pub', 'publish_rate:=50.0')
    odoms = probe.collect(Odometry, '/cmd_pub/odom')
    assert wait_for(lambda: odoms, 30.0)
    pub = spawn([executable('kin_ros'), 'topic', 'pub', '/cmd_pub/cmd_vel',
                 'geometry_msgs/msg/Twist', '{linear: {x: 0.4}, angular: {z: 0.2}}', '-r', '20',
                 '-p', '5'], name='pub')
    assert wait_for(lambda: odoms[-1].pose.pose.position.x > 0.2, 60.0), spawn.output(pub)
    twist = odoms[-1].twist.twist
    assert (twist.linear.x, twist.angular.z) == (0.4, 0.2)
    assert spawn.stop(pub, signal.SIGINT) == 2      # ros2cli's status after Ctrl-C
    log = spawn.output(pub)
    assert log.startswith('publisher: beginning loop\npublishing #5: geometry_msgs.msg.Twist('
                          'linear=geometry_msgs.msg.Vector3(x=0.4, y=0.0, z=0.0)'), log
    # The simulator's cmd_vel_timeout (0.5 s) stops the robot once the commands stop.
    assert wait_for(lambda: odoms[-1].twist.twist.linear.x == 0.0, 30.0)

    # -t 3 waits for the simulator's subscription, publishes three times and exits 0.
    start = len(odoms)
    out = cli('topic', 'pub', '/cmd_pub/cmd_vel', 'geometry_msgs/msg/Twist',
              '{linear: {x: -0.3}}', '-t', '3', '-r', '10')
    assert out.returncode == 0, out.stderr
    assert out.stdout.count('publishing #') == 3
    assert wait_for(lambda: any(m.twist.twist.linear.x == -0.3 for m in odoms[start:]), 10.0)

    out = cli('topic', 'pub', '/cmd_pub/cmd_vel', 'geometry_msgs/msg/Twist',
              '{linear: {x: 0.2, yy: 1}}', '--once')
    assert out.returncode == 1
    assert out.stderr == ("kin_ros topic: field 'linear.yy': geometry_msgs/msg/Vector3 has no "
                          "such field (did you mean 'y'? fields: x, y, z)\n")


def test_hz_bw_list_and_info(spawn, probe):
    start_sim(spawn, 'cmd_hz', 'publish_rate:=50.0')
    odoms = probe.collect(Odometry, '/cmd_hz/odom', depth=10000)
    assert wait_for(lambda: odoms, 30.0)
    hz = spawn([executable('kin_ros'), 'topic', 'hz', '/cmd_hz/odom', '--window', '200'],
               name='hz')
    bw = spawn([executable('kin_ros'), 'topic', 'bw', '/cmd_hz/odom'], name='bw')

    # Note the publisher's latest message the moment a report over a full window of 200
    # intervals appears, 3 reports (s) after the first full one, so that the window no longer
    # holds hz's start (while two tools start at once, hz's first messages can arrive together,
    # 0.33 s late): the publisher's own rate over as many intervals ending there is what hz
    # must show.
    seen = 0
    full = 0
    report = None
    deadline = time.monotonic() + 90.0
    while report is None and time.monotonic() < deadline:
        lines = HZ_LINE.findall(spawn.output(hz))
        if len(lines) > seen:
            seen = len(lines)
            full += int(lines[-1][1]) == 200
            if full > 3:
                report = (float(lines[-1][0]), int(lines[-1][1]), len(odoms) - 1)
        time.sleep(0.01)
    assert report is not None, spawn.output(hz)
    rate, n, last = report
    stamps = [stamp_ns(m) for m in odoms]
    publisher_rate = n / ((stamps[last] - stamps[last - n]) * 1e-9)
    assert abs(rate - publisher_rate) < 0.05 * publisher_rate, (rate, publisher_rate)
    assert spawn.stop(hz, signal.SIGINT) == 2

    # bw, like ros2cli's, divides the window's bytes by the time since its oldest message: the
    # first reports can hold a burst of messages that arrived together while the tool started
    # (one CI run: 11 messages in 0.11 s, 70.95 KB/s), so the rate is asserted on the first
    # report over a full window of 100 messages (about 2 s of the topic).
    size = len(serialize_message(odoms[-1]))
    bw_line = re.compile(r'(\d+\.\d\d) KB/s from (\d+) messages\n\tMessage size mean: (\S+) KB '
                         r'min: (\S+) KB max: (\S+) KB')
    assert wait_for(lambda: any(m.group(2) == '100' for m in bw_line.finditer(spawn.output(bw))),
                    30.0), spawn.output(bw)
    text = spawn.output(bw)
    assert text.startswith('Subscribed to [/cmd_hz/odom]\n')
    match = next(m for m in bw_line.finditer(text) if m.group(2) == '100')
    assert match.group(3) == match.group(4) == match.group(5) == f'{size / 1000:.2f}'
    assert 0.85 * size * 50 < float(match.group(1)) * 1000 < 1.15 * size * 50, text

    listed, info, verbose = cli_all(['topic', 'list', '-t'], ['topic', 'info', '/cmd_hz/odom'],
                                    ['topic', 'info', '/cmd_hz/odom', '-v'])
    # Asked again until discovery shows what is asserted on (see ask_until).
    wanted = ['/cmd_hz/cmd_vel [geometry_msgs/msg/Twist]', '/cmd_hz/odom [nav_msgs/msg/Odometry]',
              '/cmd_hz/joint_states [sensor_msgs/msg/JointState]']
    listed = ask_until(listed, ['topic', 'list', '-t'],
                       lambda r: set(wanted) <= set(r.stdout.splitlines()))
    assert set(wanted) <= set(listed.stdout.splitlines()), listed.stdout
    expected_info = ('Type: nav_msgs/msg/Odometry\nPublisher count: 1\n'
                     'Subscription count: 2\n')   # subscribed: the probe and bw
    info = ask_until(info, ['topic', 'info', '/cmd_hz/odom'],
                     lambda r: r.stdout == expected_info)
    assert info.stdout == expected_info, info.stdout
    verbose = ask_until(verbose, ['topic', 'info', '/cmd_hz/odom', '-v'],
                        lambda r: 'Endpoint type: PUBLISHER\n' in r.stdout)
    publisher = verbose.stdout.split('\n\n')[2]
    assert publisher.startswith('Node name: sim\nNode namespace: /cmd_hz\n'
                                'Topic type: nav_msgs/msg/Odometry\n'), verbose.stdout
    assert 'Endpoint type: PUBLISHER\n' in publisher
    assert '  Reliability: RELIABLE\n' in publisher
