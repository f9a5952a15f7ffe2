"""Benchmark kin_ros.ros against tf2_ros: Buffer calls, and listener throughput on ``/tf``.

1. **Buffer**: the 7-frame tree ``A->B->C, A->D->E, A->F->G``,
   six dynamic edges at 100 Hz for 2 s of stamps; ``lookup_transform('E', 'C', t)`` between
   samples (4 edges, interpolated), ``can_transform`` of the same, ``set_transform`` of a
   pre-built message with a new stamp. Best of 5 repeats, microseconds per call.
2. **Listener**: two publisher processes send ``tf2_msgs/TFMessage`` of 1, 10 and 100
   transforms on ``/tf`` (tf2_ros's QoS) at rising rates; subscriber processes listen to the
   same traffic at the same time, each with a SingleThreadedExecutor: kin_ros's
   ``TransformListener``, tf2_ros's (in the peer interpreter) and a plain rclpy subscriber that
   only counts (the floor). Reported: the highest step each received without loss
   (>= 99.9 % of the transforms sent).

The same workload runs on the real tf2_ros when a peer interpreter has it: a full Jazzy install
(``python3 -c 'import tf2_ros'``), or the venv ``../shared/peers/tf2/build.sh`` makes
(``/tmp/kin_ros-tf2-peer/venv``); then every row has a ratio, else the floor alone.
Run: ``.venv/bin/python bench/ros_tf.py`` (about 90 s). Prints a Markdown section.
"""

import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import threading
import time
import timeit

EDGES = [('A', 'B'), ('B', 'C'), ('A', 'D'), ('D', 'E'), ('A', 'F'), ('F', 'G')]
T0_NS = 1_000 * 10**9
RATE_HZ = 100
SPAN_S = 2.0
REPEAT = 5
NUMBER = 5000

BATCHES = [1, 10, 100]                                   # transforms per TFMessage
TARGETS = [1000, 2000, 4000, 8000, 16000, 32000]         # transforms/s, all publishers
PUBLISHERS = 2
FRAMES = 100
STEP_S = 2.0
LOSSLESS = 0.999
PEER_VENV = Path('/tmp/kin_ros-tf2-peer/venv')


# ---------------------------------------------------------------- 1. Buffer calls

def _make_tf(msg_type, parent: str, child: str, stamp_ns: int, k: int, phase: float):
    """Return a TransformStamped of a smooth motion (the peer bench's ``make_tf``)."""
    t = stamp_ns * 1e-9
    msg = msg_type()
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.header.stamp.sec = stamp_ns // 10**9
    msg.header.stamp.nanosec = stamp_ns % 10**9
    msg.transform.translation.x = 1.0 + 0.1 * math.sin(t + phase)
    msg.transform.translation.y = 0.5 * k
    msg.transform.translation.z = 0.2 * math.cos(2 * t + phase)
    ang = 0.3 * t + phase
    s = math.sin(ang / 2)
    msg.transform.rotation.x = 0.0
    msg.transform.rotation.y = math.sin(phase) * s
    msg.transform.rotation.z = math.cos(phase) * s
    msg.transform.rotation.w = math.cos(ang / 2)
    return msg


def filled_buffer(Buffer) -> tuple:  # noqa: N803 - a class
    """Return ``(buffer, samples per edge)``: ``Buffer()`` holding SPAN_S of every edge."""
    from geometry_msgs.msg import TransformStamped

    buf = Buffer()
    step = 10**9 // RATE_HZ
    n = int(SPAN_S * RATE_HZ) + 1
    for i in range(n):
        for k, (p, c) in enumerate(EDGES):
            buf.set_transform(_make_tf(TransformStamped, p, c, T0_NS + i * step, k, 0.4 * k),
                              'bench')
    return buf, n


def buffer_workload(package: str) -> dict:
    """Time the Buffer calls of ``package`` (``kin_ros.ros`` or ``tf2_ros``), us per call."""
    import importlib

    from geometry_msgs.msg import TransformStamped
    from rclpy.time import Time

    buf, n = filled_buffer(importlib.import_module(package).Buffer)
    step = 10**9 // RATE_HZ
    t_interp = Time(nanoseconds=T0_NS + 1_005_000_000)

    def best(fn) -> float:
        # CPU time of this process: on a shared machine wall time measures the others too.
        return min(timeit.repeat(fn, number=NUMBER, repeat=REPEAT,
                                 timer=time.process_time)) / NUMBER * 1e6
    out = {}
    sample = buf.lookup_transform('E', 'C', t_interp)
    r, tr = sample.transform.rotation, sample.transform.translation
    out['sample'] = [tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w]
    out['lookup_transform'] = best(lambda: buf.lookup_transform('E', 'C', t_interp))
    out['lookup_transform (latest)'] = best(lambda: buf.lookup_transform('E', 'C', Time()))
    out['can_transform'] = best(lambda: buf.can_transform('E', 'C', t_interp))
    msgs = iter([_make_tf(TransformStamped, 'D', 'E', T0_NS + (n + i) * step, 3, 1.2)
                 for i in range(NUMBER * REPEAT)])
    out['set_transform'] = best(lambda: buf.set_transform(next(msgs), 'bench'))
    out['make TransformStamped'] = best(
        lambda: _make_tf(TransformStamped, 'D', 'E', T0_NS, 3, 1.2))
    return out


# ---------------------------------------------------------------- 2. listener throughput

def _subscriber(kind: str) -> None:
    """Count transforms received; answer ``reset``/``report``/``quit`` on stdin."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from tf2_msgs.msg import TFMessage

    rclpy.init()
    node = rclpy.create_node(f'bench_tf_{kind}')
    state = {'count': 0}
    if kind == 'kin':
        from kin_ros.ros import Buffer, TransformListener
        buffer = Buffer()
        TransformListener(buffer, node)
        counted = buffer.core   # accepted inserts, no hook in the path

        def count() -> int:
            return counted.change_count
    elif kind == 'tf2':
        from tf2_ros import Buffer, TransformListener
        buffer = Buffer()
        TransformListener(buffer, node)

        def on_new() -> None:
            state['count'] += 1
        buffer._new_data_callbacks.append(on_new)  # tf2_ros calls these on every insert

        def count() -> int:
            return state['count']
    else:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile

        def callback(msg: TFMessage) -> None:
            state['count'] += len(msg.transforms)
        node.create_subscription(TFMessage, '/tf', callback, QoSProfile(
            depth=100, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST))

        def count() -> int:
            return state['count']
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    print('ready', flush=True)
    base = count()
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == 'reset':
            base = count()
            print('ok', flush=True)
        elif cmd == 'report':
            print(json.dumps({'count': count() - base}), flush=True)
        elif cmd == 'quit':
            break
    executor.shutdown(timeout_sec=1.0)
    rclpy.try_shutdown()


def _publisher(index: int, subscribers: int) -> None:
    """Publish TFMessages of the commanded size and rate, stamped now, for the given time."""
    from builtin_interfaces.msg import Time as TimeMsg
    from geometry_msgs.msg import TransformStamped
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile
    from tf2_msgs.msg import TFMessage

    rclpy.init()
    node = rclpy.create_node(f'bench_tf_pub_{index}')
    pub = node.create_publisher(TFMessage, '/tf', QoSProfile(
        depth=100, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST))
    stamp = TimeMsg()
    frames = [_make_tf(TransformStamped, 'world', f'f{index}_{i}', T0_NS, i, 0.1 * i)
              for i in range(FRAMES)]
    for f in frames:
        f.header.stamp = stamp        # one shared stamp object: set once per message
    while pub.get_subscription_count() < subscribers:
        time.sleep(0.05)
    print('ready', flush=True)
    clock = node.get_clock()
    for line in sys.stdin:
        parts = line.split()
        if not parts or parts[0] == 'quit':
            break
        batch, rate, duration = int(parts[0]), float(parts[1]), float(parts[2])
        msgs = [TFMessage(transforms=frames[j:j + batch]) for j in range(0, FRAMES, batch)]
        sent = 0
        start = time.perf_counter()
        while True:
            now = time.perf_counter()
            if now - start >= duration:
                break
            due = int((now - start) * rate) + 1
            while sent < due:
                stamp.sec, stamp.nanosec = divmod(clock.now().nanoseconds, 10**9)
                pub.publish(msgs[sent % len(msgs)])
                sent += 1
            ahead = sent / rate - (time.perf_counter() - start)
            if ahead > 0:
                time.sleep(min(ahead, 0.002))
        print(json.dumps({'sent': sent * batch, 'seconds': time.perf_counter() - start}),
              flush=True)
    rclpy.try_shutdown()


# ---------------------------------------------------------------- orchestration

def peer_python() -> tuple[str, dict] | None:
    """Return ``(interpreter, env)`` of a Python where tf2_ros imports, or None."""
    candidates = []
    if (PEER_VENV / 'bin' / 'python').exists():
        candidates.append((str(PEER_VENV / 'bin' / 'python'),
                           {'AMENT_PREFIX_PATH': str(PEER_VENV)}))
    system = shutil.which('python3')
    if system and os.environ.get('ROS_DISTRO'):
        candidates.append((system, {}))
    for exe, extra in candidates:
        env = dict(os.environ, **extra)
        # The wheels' start-up re-execs with its own library path once; the peer needs its.
        for var in ('PYTHONPATH', 'LD_LIBRARY_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE'):
            env.pop(var, None)
        try:
            ok = subprocess.run([exe, '-c', 'import tf2_ros, tf2_msgs.msg'], env=env,
                                capture_output=True, timeout=60).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        if ok:
            return exe, env
    return None


def _start(exe: str, env: dict, args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([exe, __file__] + args, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            start_new_session=True, env=dict(env, PYTHONUNBUFFERED='1'))


def _ask(proc: subprocess.Popen, command: str | None = None) -> str:
    if command is not None:
        proc.stdin.write(command + '\n')
        proc.stdin.flush()
    return proc.stdout.readline().strip()


def _run_json(exe: str, env: dict, args: list[str]) -> dict:
    out = subprocess.run([exe, __file__] + args, env=env, capture_output=True, text=True,
                         timeout=600)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def _settled(subs: dict) -> dict:
    """Report the counts once none has grown for 1.5 s (the queues drained), at most 20 s."""
    deadline = time.monotonic() + 20.0
    history: list[dict] = []
    while True:
        got = {k: json.loads(_ask(p, 'report'))['count'] for k, p in subs.items()}
        history.append(got)
        if history[-4:] == [got] * 4 or time.monotonic() > deadline:
            return got
        time.sleep(0.5)


def listener_rows(peer: tuple[str, dict] | None) -> tuple[list, list[str]]:
    """Run the throughput steps; return rows ``(batch, target, sent, {kind: received})``."""
    own = dict(os.environ)
    kinds = ['kin', 'floor'] + (['tf2'] if peer else [])
    subs = {k: _start(*(peer if k == 'tf2' else (sys.executable, own)), ['sub', k])
            for k in kinds}
    pubs: list[subprocess.Popen] = []
    rows = []
    try:
        for proc in subs.values():
            assert _ask(proc) == 'ready'
        pubs = [_start(sys.executable, own, ['pub', str(i), str(len(subs))])
                for i in range(PUBLISHERS)]
        for proc in pubs:
            assert _ask(proc) == 'ready'
        time.sleep(1.0)
        for batch in BATCHES:
            for target in TARGETS:
                for proc in subs.values():
                    _ask(proc, 'reset')
                for proc in pubs:
                    proc.stdin.write(f'{batch} {target / batch / PUBLISHERS} {STEP_S}\n')
                    proc.stdin.flush()
                sent = sum(json.loads(_ask(proc))['sent'] for proc in pubs)
                got = _settled(subs)
                rows.append((batch, target, sent, got))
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
                proc.wait(timeout=5)
    return rows, kinds


def main() -> int:
    """Run both parts and print the Markdown section."""
    from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    peer = peer_python()
    if peer is not None:
        peer = (peer[0], dict(peer[1], ROS_DOMAIN_ID=os.environ['ROS_DOMAIN_ID']))
    kin = _run_json(sys.executable, dict(os.environ), ['buffer', 'kin_ros.ros'])
    tf2 = _run_json(*peer, ['buffer', 'tf2_ros']) if peer else None

    print('## ROS transforms (kin_ros.ros)\n')
    print('Buffer calls on the 7-frame tree (six dynamic edges at 100 Hz, 2 s of '
          'stamps; a 4-edge lookup between samples), best of 5, each Buffer in its own process. '
          + ('Peer: the real tf2_ros (C++ BufferCore under its Python Buffer), '
             f'{peer[0]}.\n' if peer else 'No tf2_ros found: floors only.\n'))
    print('| measure | kin_ros | tf2_ros | ratio (kin/tf2) | goal |')
    print('|---|---|---|---|---|')
    for key in ('lookup_transform', 'lookup_transform (latest)', 'can_transform',
                'set_transform', 'make TransformStamped'):
        k = kin[key]
        goal = 'reference' if key.startswith('make') else '<= 1.0'
        if tf2:
            print(f'| `{key}` (us) | {k:.2f} | {tf2[key]:.2f} | {k / tf2[key]:.2f} | {goal} |')
        else:
            print(f'| `{key}` (us) | {k:.2f} | - | - | {goal} |')
    if tf2:
        diff = max(abs(a - b) for a, b in zip(kin['sample'], tf2['sample']))
        print(f'\nSame lookup, same answer: max component difference {diff:.1e} '
              "(translation and quaternion, tf2's sign).")

    rows, kinds = listener_rows(peer)
    names = {'kin': 'kin_ros', 'tf2': 'tf2_ros', 'floor': 'floor'}
    print(f'\nListener throughput: {PUBLISHERS} publisher processes, {FRAMES} frames each, '
          'TFMessage of N transforms on /tf (reliable, volatile, keep last 100), steps of '
          f'{STEP_S:g} s; all subscribers on the same traffic at the same time, each in its '
          'own process with a SingleThreadedExecutor. Floor: an rclpy subscriber that only '
          'counts. Cell: received / sent.\n')
    print('| transforms per message | target (transforms/s) | sent/s | '
          + ' | '.join(names[k] for k in kinds) + ' |')
    print('|---|---|---|' + '---|' * len(kinds))
    for batch, target, sent, got in rows:
        cells = ' | '.join(f'{100 * got[k] / sent:.1f} %' if sent else '-' for k in kinds)
        print(f'| {batch} | {target} | {sent / STEP_S:.0f} | {cells} |')
    print('\n| transforms per message | highest lossless step (transforms/s): '
          + ' | '.join(names[k] for k in kinds) + ' | ratio kin/tf2 | goal |')
    print('|---|' + '---|' * len(kinds) + '---|---|')
    for batch in BATCHES:
        best = {}
        for k in kinds:
            ok = [sent / STEP_S for b, _, sent, got in rows
                  if b == batch and got[k] >= LOSSLESS * sent]
            best[k] = max(ok) if ok else 0.0
        if 'tf2' not in best:
            ratio = '-'
        elif best['tf2']:
            ratio = f'{best["kin"] / best["tf2"]:.2f}'
        else:
            ratio = '> 1 (tf2_ros lost data at every step)' if best['kin'] else '-'
        print(f'| {batch} | ' + ' | '.join(f'{best[k]:.0f}' for k in kinds)
              + f' | {ratio} | >= 1.0 (no loss) |')
    print('\nThe machine is shared (2 cores, other work running); the ratios are from the '
          'same run.')
    return 0


if __name__ == '__main__':
    if len(sys.argv) > 2 and sys.argv[1] == 'buffer':
        if sys.argv[2] != 'tf2_ros':
            sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        print(json.dumps(buffer_workload(sys.argv[2])))
    elif len(sys.argv) > 2 and sys.argv[1] == 'sub':
        if sys.argv[2] != 'tf2':
            sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        _subscriber(sys.argv[2])
    elif len(sys.argv) > 3 and sys.argv[1] == 'pub':
        _publisher(int(sys.argv[2]), int(sys.argv[3]))
    else:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        sys.exit(main())
