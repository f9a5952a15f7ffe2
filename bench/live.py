"""Benchmark the live view: foxglove_bridge beside a bare rclpy subscriber, in the same run.

Pipelines, each fed by the same publisher script in its own process (``nav_msgs/Odometry``,
reliable, stamped with the wall clock just before ``publish``):

- kin_ros: publisher -> ``foxglove_bridge`` (its own process, raw subscription) -> a Foxglove
  WebSocket client in this process (``kin_ros.live.ws_client``);
- floor: publisher -> a bare rclpy subscriber in this process (the same QoS).

Measured: the delay from publication to arrival (median and p99, 50 Hz for a few seconds), and
the highest rate in a ladder (100 .. 10000 msg/s, about one second each) at which every message
arrives. Prints a Markdown section; timings are printed, never asserted.
"""

from __future__ import annotations

import os
from pathlib import Path
import socket
import subprocess
import sys
import textwrap
import threading
import time

from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402
from kin_ros.process_group import stop_process_group  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

TOPIC = '/bench/live_odom'
LATENCY_RATE = 50.0
LATENCY_SECONDS = 3.0
RATES = [100, 500, 1000, 2000, 5000, 10000]
RATE_SECONDS = 1.0

PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    rclpy.init()
    node = rclpy.create_node('bench_live_publisher')
    pub = node.create_publisher(Odometry, sys.argv[1], QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE))
    # Phases from argv: rate:count ... ; start on a line on stdin once a subscriber matched;
    # a quiet second after each phase.
    while pub.get_subscription_count() < 1:
        time.sleep(0.01)
    print('matched', flush=True)
    sys.stdin.readline()
    for phase, spec in enumerate(sys.argv[2:]):
        rate, count = float(spec.split(':')[0]), int(spec.split(':')[1])
        while pub.get_subscription_count() < 1:
            time.sleep(0.01)
        print(f'phase {phase} start', flush=True)
        msg = Odometry()
        msg.header.frame_id = 'odom'
        msg.child_frame_id = 'base_link'
        msg.pose.pose.position.x = float(phase)
        start = time.perf_counter()
        for k in range(count):
            due = start + k / rate
            delay = due - time.perf_counter()
            if delay > 0.0005:
                time.sleep(delay)
            msg.pose.pose.position.y = float(k)
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
            pub.publish(msg)
        print(f'phase {phase} sent {count} in {time.perf_counter() - start:.3f} s', flush=True)
        time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()
""")




def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def _spawn(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True,
                            env=dict(os.environ, PYTHONUNBUFFERED='1'))


def _start_publisher(phases) -> subprocess.Popen:
    args = [sys.executable, '-c', PUBLISHER, TOPIC] + [f'{r}:{n}' for r, n in phases]
    return _spawn(args)


def _go_and_wait(pub: subprocess.Popen, phases) -> None:
    """Tell the publisher to start; wait until it ran every phase."""
    pub.stdin.write('go\n')
    pub.stdin.flush()
    deadline = time.monotonic() + 20 + sum(n / r + 1.5 for r, n in phases)
    while pub.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)




def _phases() -> list[tuple[float, int]]:
    phases = [(LATENCY_RATE, int(LATENCY_RATE * LATENCY_SECONDS))]
    phases += [(float(rate), max(100, int(rate * RATE_SECONDS))) for rate in RATES]
    return phases


class Arrivals:
    """(phase, index) -> delay in ns, from decoded Odometry messages."""

    def __init__(self):
        self.delays: dict[tuple[int, int], int] = {}
        self.lock = threading.Lock()

    def add(self, msg, arrived_ns: int) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        key = (int(msg.pose.pose.position.x), int(msg.pose.pose.position.y))
        with self.lock:
            self.delays[key] = arrived_ns - stamp

    def phase(self, phase: int) -> list[int]:
        with self.lock:
            return [d for (p, _), d in self.delays.items() if p == phase]


def measure_floor(phases) -> Arrivals:
    """Measure publisher -> bare rclpy subscriber in this process (deserialising, as nodes do)."""
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    arrivals = Arrivals()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_live_floor', context=context)
    node.create_subscription(Odometry, TOPIC, lambda m: arrivals.add(m, time.time_ns()),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    pub = _start_publisher(phases)
    try:
        time.sleep(1.0)  # let discovery match the subscriber before the publisher's check
        _go_and_wait(pub, phases)
        time.sleep(0.5)
    finally:
        stop_process_group(pub)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return arrivals


def measure_bridge(phases) -> Arrivals:
    """Measure publisher -> foxglove_bridge process -> WebSocket client in this process."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from kin_ros.live.ws_client import FoxgloveClient

    arrivals = Arrivals()
    port = _free_port()
    bridge = _spawn([str(Path(sys.executable).parent / 'foxglove_bridge'), '--ros-args',
                     '-p', f'port:={port}', '-p', f'topics:=[{TOPIC}]'])
    client = None
    try:
        deadline = time.monotonic() + 30
        while client is None:
            try:
                client = FoxgloveClient(f'ws://127.0.0.1:{port}')
            except OSError:
                if time.monotonic() > deadline or bridge.poll() is not None:
                    raise
                time.sleep(0.1)
        pub = _start_publisher(phases)
        client.subscribe(TOPIC, timeout=30.0)
        time.sleep(0.5)  # the server registers the subscription
        # Decode on arrival in the reader thread's wake: poll the received list.
        done = threading.Event()
        seen = [0]

        def decode_loop():
            while not done.is_set():
                messages = client.messages(TOPIC)
                for received in messages[seen[0]:]:
                    arrivals.add(deserialize_message(received.payload, Odometry),
                                 received.received_ns)
                seen[0] = len(messages)
                time.sleep(0.02)

        decoder = threading.Thread(target=decode_loop, daemon=True)
        decoder.start()
        try:
            _go_and_wait(pub, phases)
        finally:
            stop_process_group(pub)
        time.sleep(0.5)
        done.set()
        decoder.join()
    finally:
        if client is not None:
            client.close()
        stop_process_group(bridge)
    return arrivals


def _ms(ns: float) -> str:
    return f'{ns / 1e6:.2f}'


def _percentile(values: list[int], q: float) -> float:
    ordered = sorted(values)
    return float(ordered[min(len(ordered) - 1, int(q * len(ordered)))])


def _lossless_rate(arrivals: Arrivals, phases) -> tuple[float, str]:
    best = 0.0
    notes = []
    for phase, (rate, count) in enumerate(phases[1:], start=1):
        got = len(arrivals.phase(phase))
        notes.append(f'{rate:.0f}: {got}/{count}')
        if got == count:
            best = rate
    return best, ', '.join(notes)


def main() -> int:
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    phases = _phases()
    floor = measure_floor(phases)
    bridge = measure_bridge(phases)
    rows = []
    lat_b, lat_f = bridge.phase(0), floor.phase(0)
    n = phases[0][1]
    for name, q in (('median', 0.5), ('p99', 0.99)):
        b, f = _percentile(lat_b, q), _percentile(lat_f, q)
        rows.append(f'| delay publication -> arrival, {name} (ms, {LATENCY_RATE:.0f} Hz) '
                    f'| {_ms(b)} | {_ms(f)} | {b / f:.1f}x | < 1000 ms (issue) |')
    rows.append(f'| messages arrived in the delay run | {len(lat_b)}/{n} | {len(lat_f)}/{n} '
                f'| | all |')
    rate_b, notes_b = _lossless_rate(bridge, phases)
    rate_f, notes_f = _lossless_rate(floor, phases)
    ratio = f'{rate_b / rate_f:.2f}x' if rate_f else 'n/a'
    rows.append(f'| highest rate with no loss (msg/s, ladder {RATES[0]}..{RATES[-1]}) '
                f'| {rate_b:.0f} | {rate_f:.0f} | {ratio} | >= 1000 (20 robots at 50 Hz) |')
    print('## Live\n')
    print('`foxglove_bridge` (raw subscription -> Foxglove WebSocket, client in the bench '
          'process) beside a bare rclpy subscriber (the floor) fed by the same publisher '
          'process: `nav_msgs/Odometry`, reliable, keep-last 100.\n')
    print('| measure | kin_ros | peer or floor | ratio | goal |')
    print('|---|---|---|---|---|')
    for row in rows:
        print(row)
    print(f'\nArrived per rate (msg/s: got/sent): bridge {notes_b}; floor {notes_f}.\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
