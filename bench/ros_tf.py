"""Benchmark the transform transport: listener throughput without loss, and send-to-lookup delay.

Processes (each its own rclpy context, so no GIL is shared): three broadcasters publishing 100
frames between them on ``/kin/tf``; one ``kin_ros`` ``TransformListener`` feeding a ``Buffer``;
one plain rclpy subscriber with the same QoS that does nothing (the floor). Both subscribers
run at the same time on the same traffic. Steps of increasing aggregate rate report what was
sent and what each received; the delay phase sends one frame at 200 Hz stamped with the
sender's clock, and each subscriber records ``now - stamp`` when the message is usable (for
kin_ros: ``buffer.can_transform(parent, child, stamp)`` is true right after the insert).

Run: ``.venv/bin/python bench/ros_tf.py`` (about 40 s). Prints a Markdown section.
"""

import json
import os
from pathlib import Path
import subprocess
import sys
import threading
import time

from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402

FRAMES = 100
BROADCASTERS = 3
STEP_S = 2.0
LOSSLESS = 0.999  # fraction received that counts as 'without loss'
RATES = [500, 1000, 1500, 2000, 3000, 4500, 6000, 9000]
LATENCY_HZ = 200
LATENCY_S = 3.0




# ---------------------------------------------------------------- child processes

def _subscriber(kind: str) -> None:
    """Count messages per run; record delays of latency frames; answer commands on stdin."""
    from geometry_msgs.msg import TransformStamped
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.time import Time

    from kin_ros.ros import Buffer, TransformListener
    from kin_ros.ros.conversions import time_msg_to_ns
    from kin_ros.ros.qos import tf_qos

    rclpy.init()
    node = rclpy.create_node(f'bench_{kind}')
    state = {'count': 0, 'delays': []}
    clock = node.get_clock()
    if kind == 'kin':
        buffer = Buffer(node=node)
        listener = TransformListener(buffer, node)

        def hook(msg, authority, static):
            state['count'] += 1
            if msg.child_frame_id == 'latency':
                stamp = time_msg_to_ns(msg.header.stamp)
                if buffer.can_transform(msg.header.frame_id, 'latency',
                                        Time(nanoseconds=stamp)):
                    state['delays'].append(clock.now().nanoseconds - stamp)
        listener.message_hooks.append(hook)
    else:
        def callback(msg):
            state['count'] += 1
            if msg.child_frame_id == 'latency':
                state['delays'].append(clock.now().nanoseconds - time_msg_to_ns(msg.header.stamp))
        node.create_subscription(TransformStamped, '/kin/tf', callback, tf_qos())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    print('ready', flush=True)
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == 'reset':
            state['count'], state['delays'] = 0, []
            print('ok', flush=True)
        elif cmd == 'report':
            print(json.dumps({'count': state['count'], 'delays': state['delays']}), flush=True)
        elif cmd == 'quit':
            break
    executor.shutdown(timeout_sec=1.0)
    rclpy.try_shutdown()


def _broadcaster(index: int) -> None:
    """Publish this process's share of the frames at the commanded rate for the given time."""
    import rclpy

    from kin_ros.geometry import Transform
    from kin_ros.ros import TransformBroadcaster
    from kin_ros.ros.conversions import ns_to_time_msg, to_transform_stamped

    rclpy.init()
    node = rclpy.create_node(f'bench_broadcaster_{index}')
    tf = TransformBroadcaster(node)
    mine = [i for i in range(FRAMES) if i % BROADCASTERS == index]
    msgs = [to_transform_stamped(Transform(None, [0.01 * i, 0.0, 0.0]), 'world', f'frame_{i}', 0)
            for i in mine]
    latency = to_transform_stamped(Transform(None, [1.0, 0.0, 0.0]), 'world', 'latency', 0)
    clock = node.get_clock()
    while tf.pub.get_subscription_count() < 2:
        time.sleep(0.05)
    print('ready', flush=True)
    for line in sys.stdin:
        parts = line.split()
        if not parts or parts[0] == 'quit':
            break
        mode, rate, duration = parts[0], float(parts[1]), float(parts[2])
        sent = 0
        start = time.perf_counter()
        while True:
            now = time.perf_counter()
            if now - start >= duration:
                break
            due = int((now - start) * rate) + 1
            while sent < due:
                msg = latency if mode == 'latency' else msgs[sent % len(msgs)]
                msg.header.stamp = ns_to_time_msg(clock.now().nanoseconds)
                tf.send_transform(msg)
                sent += 1
            ahead = (sent / rate) - (time.perf_counter() - start)
            if ahead > 0:
                time.sleep(min(ahead, 0.005))
        print(json.dumps({'sent': sent, 'seconds': time.perf_counter() - start}), flush=True)
    rclpy.try_shutdown()


# ---------------------------------------------------------------- orchestration

def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__] + args, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))


def _ask(proc: subprocess.Popen, command: str | None = None) -> str:
    if command is not None:
        proc.stdin.write(command + '\n')
        proc.stdin.flush()
    return proc.stdout.readline().strip()


def _percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))] if values else float('nan')


def main() -> int:
    """Run every phase and print the Markdown section."""
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    subs = {kind: _start(['sub', kind]) for kind in ('kin', 'floor')}
    pubs = []
    try:
        for proc in subs.values():
            assert _ask(proc) == 'ready'
        pubs = [_start(['pub', str(i)]) for i in range(BROADCASTERS)]
        for proc in pubs:
            assert _ask(proc) == 'ready'
        time.sleep(1.0)
        rows = []
        for rate in RATES:
            for proc in subs.values():
                _ask(proc, 'reset')
            for proc in pubs:
                proc.stdin.write(f'rate {rate / BROADCASTERS} {STEP_S}\n')
                proc.stdin.flush()
            sent = sum(json.loads(_ask(proc))['sent'] for proc in pubs)
            time.sleep(1.0)  # let queues drain
            got = {k: json.loads(_ask(p, 'report'))['count'] for k, p in subs.items()}
            rows.append((rate, sent, got['kin'], got['floor']))
        for proc in subs.values():
            _ask(proc, 'reset')
        pubs[0].stdin.write(f'latency {LATENCY_HZ} {LATENCY_S}\n')
        pubs[0].stdin.flush()
        _ask(pubs[0])
        time.sleep(0.5)
        delays = {k: json.loads(_ask(p, 'report'))['delays'] for k, p in subs.items()}
    finally:
        for proc in list(subs.values()) + pubs:
            try:
                proc.stdin.write('quit\n')
                proc.stdin.flush()
            except (BrokenPipeError, OSError):
                pass
        for proc in list(subs.values()) + pubs:
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, 9)

    def lossless(column: int) -> float:
        ok = [r[1] / STEP_S for r in rows if r[column] >= LOSSLESS * r[1]]
        return max(ok) if ok else 0.0

    print('## ROS transforms (kin_ros.ros)\n')
    print(f'{BROADCASTERS} broadcaster processes, {FRAMES} frames, one TransformStamped per '
          'message on /kin/tf (reliable, keep-last 100); both subscribers listen to the same '
          'traffic at the same time, each in its own process with a SingleThreadedExecutor. '
          'Floor: an rclpy subscriber whose callback only counts (one message per callback; '
          'the listener takes the queued burst in one callback, so it can beat the floor).\n')
    print('| measure | kin_ros | peer or floor | ratio | goal |')
    print('|---|---|---|---|---|')
    kin_ok, floor_ok = lossless(2), lossless(3)
    ratio = kin_ok / floor_ok if floor_ok else float('nan')
    print(f'| transforms/s received without loss (highest step, >= 99.9 %) | {kin_ok:.0f} | '
          f'{floor_ok:.0f} | {ratio:.2f} | >= 0.5 of the floor |')
    for rate, sent, kin, floor in rows:
        print(f'| step {rate}/s target: sent {sent / STEP_S:.0f}/s, received | '
              f'{100 * kin / sent:.1f} % | {100 * floor / sent:.1f} % | '
              f'{(kin / floor if floor else float("nan")):.2f} | 100 % |')
    for name, q in (('median', 0.5), ('p99', 0.99)):
        k = _percentile(delays['kin'], q) * 1e-6
        f = _percentile(delays['floor'], q) * 1e-6
        print(f'| delay send_transform -> can_transform, {name} (ms) | {k:.3f} | {f:.3f} '
              f'(callback) | {k / f if f else float("nan"):.2f} | < 2x the floor |')
    print(f'\nDelay samples: kin_ros {len(delays["kin"])}, floor {len(delays["floor"])} at '
          f'{LATENCY_HZ} Hz; machine load from other work inflates both columns alike.')
    return 0


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1] == 'sub':
        _subscriber(sys.argv[2])
    elif len(sys.argv) > 1 and sys.argv[1] == 'pub':
        _broadcaster(int(sys.argv[2]))
    else:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        sys.exit(main())
