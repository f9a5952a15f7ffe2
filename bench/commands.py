"""Benchmark ``kin_ros topic echo`` and ``kin_ros topic hz`` at 1 kHz of Odometry.

One publisher process sends ``nav_msgs/Odometry`` (reliable, keep-last 100) at 1000 msg/s for
a few seconds, then 20 more at 10 Hz and a last one 1.2 s later (so that ``hz`` prints a last
report that covers every message). At the same time, on the same topic:

- ``kin_ros topic echo`` (its own process; stdout read here, one YAML document per message);
- ``kin_ros topic hz`` (its own process; its last ``window`` counts the intervals it saw);
- a bare rclpy subscriber (its own process, ``rclpy.spin``, one executor wake-up per message)
  with echo's QoS (the floor: reliable, keep-last 5).

Messages are counted against the publisher's; "lag" is how long after the publisher's last
message each consumer printed (or received) its last one: a consumer that falls behind piles
up lag or loses messages from its keep-last queue. Prints a Markdown section; nothing is
asserted.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import re
import subprocess
import sys
import textwrap
import threading
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402
from kin_ros.process_group import stop_process_group  # noqa: E402

TOPIC = '/bench/cmd_odom'
RATE = 1000.0
FAST = 5000
SLOW = 20
SLOW_RATE = 10.0
BIN = Path(sys.executable).parent

PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    topic, rate, fast, slow, slow_rate, subs = sys.argv[1:7]
    rate, fast, slow = float(rate), int(fast), int(slow)
    slow_rate, subs = float(slow_rate), int(subs)
    rclpy.init()
    node = rclpy.create_node('bench_commands_publisher')
    pub = node.create_publisher(Odometry, topic, QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE))
    while pub.get_subscription_count() < subs:
        time.sleep(0.01)
    print('matched', flush=True)
    sys.stdin.readline()
    msg = Odometry()
    msg.header.frame_id = 'robot1/odom'
    msg.child_frame_id = 'robot1/base_link'
    start = time.perf_counter()
    dues = [k / rate for k in range(fast)]
    dues += [fast / rate + (j + 1) / slow_rate for j in range(slow)]
    dues.append(dues[-1] + 1.2)   # a last one more than a second later: hz reports it
    for k, due in enumerate(dues):
        due += start
        delay = due - time.perf_counter()
        if delay > 0.0005:
            time.sleep(delay)
        msg.pose.pose.position.x = float(k)
        now = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        pub.publish(msg)
        if k == fast - 1:
            print(f'fast {time.perf_counter() - start:.6f} {time.time_ns()}', flush=True)
    print(f'done {time.time_ns()}', flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()
""")

FLOOR = textwrap.dedent("""
    import json, sys, threading, time
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    rclpy.init()
    node = rclpy.create_node('bench_commands_floor')
    times = []
    node.create_subscription(Odometry, sys.argv[1], lambda m: times.append(time.time_ns()),
                             QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
    threading.Thread(target=rclpy.spin, args=(node,), daemon=True).start()
    sys.stdin.readline()
    print(json.dumps(times), flush=True)
""")

HZ = re.compile(r'average rate: (\d+\.\d+)\n\tmin: \S+ max: \S+ std dev: \S+ window: (\d+)')


class Reader(threading.Thread):
    """Read a child's stdout in large chunks; note when each ``---`` line arrived (echo)."""

    def __init__(self, proc: subprocess.Popen, keep_text: bool):
        super().__init__(daemon=True)
        self.proc = proc
        self.keep_text = keep_text
        self.chunks: list[bytes] = []
        self.docs: list[int] = []

    def run(self) -> None:
        fd = self.proc.stdout.fileno()
        tail = b''
        while True:
            data = os.read(fd, 1 << 20)
            if not data:
                return
            now = time.time_ns()
            text = tail + data
            self.docs += [now] * text.count(b'\n---\n')
            tail = text[-4:]
            if self.keep_text:
                self.chunks.append(data)


def _cpu_seconds(pid: int) -> float:
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return float('nan')


def _spawn(args: list[str], text: bool = True) -> subprocess.Popen:
    return subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=text, start_new_session=True,
                            env=dict(os.environ, PYTHONUNBUFFERED='1'))


def run() -> dict:
    pub = _spawn([sys.executable, '-c', PUBLISHER, TOPIC, str(RATE), str(FAST), str(SLOW),
                  str(SLOW_RATE), '3'])
    procs = [pub]
    try:
        floor = _spawn([sys.executable, '-c', FLOOR, TOPIC])
        echo = _spawn([str(BIN / 'kin_ros'), 'topic', 'echo', TOPIC, '--no-lost-messages'],
                      text=False)
        hz = _spawn([str(BIN / 'kin_ros'), 'topic', 'hz', TOPIC], text=False)
        procs += [floor, echo, hz]
        readers = {'echo': Reader(echo, keep_text=False), 'hz': Reader(hz, keep_text=True)}
        for r in readers.values():
            r.start()
        # The publisher waits for three subscriptions (floor, echo, hz).
        line = pub.stdout.readline()
        while line and line.strip() != 'matched':
            line = pub.stdout.readline()
        time.sleep(1.0)
        consumers = (('echo', echo), ('hz', hz), ('floor', floor))
        cpu0 = {name: _cpu_seconds(p.pid) for name, p in consumers}
        pub.stdin.write('go\n')
        pub.stdin.flush()
        fast_line = pub.stdout.readline().split()
        done_line = pub.stdout.readline().split()
        fast_seconds, fast_end_ns = float(fast_line[1]), int(fast_line[2])
        done_ns = int(done_line[1])
        time.sleep(2.0)   # let every consumer drain
        cpu = {name: _cpu_seconds(p.pid) - cpu0[name] for name, p in consumers}
        floor.stdin.write('stop\n')
        floor.stdin.flush()
        floor_times = json.loads(floor.stdout.readline())
    finally:
        for p in reversed(procs):
            stop_process_group(p)
    hz_text = b''.join(readers['hz'].chunks).decode(errors='replace')
    return {'fast_seconds': fast_seconds, 'fast_end_ns': fast_end_ns, 'done_ns': done_ns,
            'echo': readers['echo'].docs, 'floor': floor_times, 'hz': HZ.findall(hz_text),
            'cpu': cpu}


def main() -> int:
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    r = run()
    total = FAST + SLOW + 1
    published_rate = FAST / r['fast_seconds']
    rows = []

    def lag_ms(times: list[int]) -> str:
        return f'{(times[-1] - r["done_ns"]) / 1e6:.1f}' if times else 'n/a'

    def fast_rate(times: list[int]) -> str:
        fast = [t for t in times if t <= r['fast_end_ns'] + 50_000_000]
        if len(fast) < 2:
            return 'n/a'
        return f'{(len(fast) - 1) / ((fast[-1] - fast[0]) * 1e-9):.0f}'

    def cpu(name: str, received: int) -> str:
        per = f'{r["cpu"][name] / received * 1e3:.2f}' if received else 'n/a'
        return f'{r["cpu"][name]:.2f} | {per}'

    echo_n, floor_n = len(r['echo']), len(r['floor'])
    rows.append(f'| `kin_ros topic echo` (YAML to a pipe) | {echo_n}/{total} '
                f'| {fast_rate(r["echo"])} | {lag_ms(r["echo"])} | {cpu("echo", echo_n)} |')
    if r['hz']:
        during = [float(rate) for rate, window in r['hz'] if int(window) < FAST - 100]
        seen = int(r['hz'][-1][1]) + 1
        shown = f'{max(during):.0f} (printed)' if during else 'n/a'
        rows.append(f'| `kin_ros topic hz` | {seen}/{total} | {shown} | '
                    f'| {cpu("hz", seen)} |')
    else:
        rows.append(f'| `kin_ros topic hz` | no report | | | {cpu("hz", 0)} |')
    rows.append(f'| bare rclpy subscriber (floor, same QoS as echo) | {floor_n}/{total} '
                f'| {fast_rate(r["floor"])} | {lag_ms(r["floor"])} | {cpu("floor", floor_n)} |')
    print('## Commands\n')
    print(f'One publisher process sends `nav_msgs/Odometry` at {RATE:.0f} msg/s '
          f'({FAST} messages, sent in {r["fast_seconds"]:.2f} s = {published_rate:.0f} msg/s), '
          f'then {SLOW + 1} slower ones; `kin_ros topic echo`, `kin_ros topic hz` and a '
          'bare rclpy subscriber listen at the same time. Received counts against the '
          "publisher's; lag = last output after the publisher's last message. Under 1 ms of "
          'CPU per message a consumer keeps up with 1 kHz on a core of its own; on a loaded '
          "machine the keep-last 5 queues of ros2cli's QoS overflow while it waits for one.\n")
    print('| consumer | messages received / published | rate seen during the 1 kHz phase '
          '(msg/s) | lag (ms) | CPU during the run (s) | CPU per message (ms) |')
    print('|---|---|---|---|---|---|')
    for row in rows:
        print(row)
    print()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
