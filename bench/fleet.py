"""Fleet benchmark: kin_ros's fleet against the floor, N = 1, 10, 100, 500, 1000 robots.

For each N, interleaved in one run: the floor (one bare rclpy process publishing what N robots
publish, an ``Odometry`` and a ``JointState`` per robot and one ``TFMessage`` of N transforms,
messages built once and reused, from a plain 50 Hz loop, no executor), then
``bringup`` of a fleet of N diff-drive robots (default parameters, ``publish_rate`` 50, the
robots' parameters served by the fleet's node unless ``--parameter-services``; N >
``--shard-above`` split over two shard processes). This process drives every robot's
``cmd_vel`` at 10 Hz and counts the odometry of 50 robots spread over the fleet and every
``/tf`` message (each carries every robot's transform of its step; see ``Harness``).

Columns: CPU of the measured processes (cores, over the window), the slowest and the median
robot's odometry rate, RSS (MB), start-up (s from the start to every robot's first odometry),
and whether every robot moved as commanded (its last odometry's twist equals the command).

    .venv/bin/python bench/fleet.py [--sizes 1,10,100,500,1000] [--window 10]

Writes bench/fleet.png (CPU against N) when matplotlib is installed.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
ENV = {'AMENT_PREFIX_PATH': str(ROOT / '.venv'), 'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
       'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PYTHONDONTWRITEBYTECODE': '1'}
for _k, _v in ENV.items():
    os.environ.setdefault(_k, _v)
sys.path.insert(0, str(ROOT))
from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402
from kin_ros.process_group import stop_process_groups  # noqa: E402

FLOOR = r"""
import sys, time, rclpy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from geometry_msgs.msg import TransformStamped
n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node('floor')
odom, joints, tfs = [], [], []
for i in range(n):
    o = Odometry(); o.header.frame_id = f'r{i}/odom'; o.child_frame_id = f'r{i}/base_link'
    j = JointState(name=[f'r{i}/left_wheel_joint', f'r{i}/right_wheel_joint'],
                   position=[0.0, 0.0], velocity=[0.0, 0.0])
    t = TransformStamped(); t.header.frame_id = o.header.frame_id
    t.child_frame_id = o.child_frame_id; t.transform.rotation.w = 1.0
    odom.append((node.create_publisher(Odometry, f'/r{i}/odom', 10), o))
    joints.append((node.create_publisher(JointState, f'/r{i}/joint_states', 10), j))
    tfs.append(t)
tf_pub = node.create_publisher(TFMessage, '/tf', 100)
tf = TFMessage(transforms=tfs)
due = time.monotonic()
while rclpy.ok():
    for pub, msg in odom:
        pub.publish(msg)
    for pub, msg in joints:
        pub.publish(msg)
    tf_pub.publish(tf)
    due += 0.02
    d = due - time.monotonic()
    if d > 0:
        time.sleep(d)
"""


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return 0.0


def _fleet_yaml(n: int, path: Path, services: bool) -> None:
    path.write_text('fleets:\n  - name: fleet_sim\n    parameters: {publish_rate: 50}\n'
                    f'    parameter_services: {str(services).lower()}\n'
                    f'    robots:\n      - {{type: diff_drive_sim, count: {n}, prefix: r}}\n')


class Harness:
    """Drives every /r{i}/cmd_vel at 10 Hz; counts /tf and the odometry of sampled robots.

    Receiving every robot's odometry in one Python process costs more than publishing it
    (25,000 messages/s at N = 500): on two cores the counter, not the publisher, would set the
    rate. So the odometry of ``sample`` robots spread over the fleet is counted (raw takes
    through one wait set), and every ``/tf`` message, which carries every robot's transform
    of that step (checked: the last one holds N transforms).
    """

    def __init__(self, n: int, sample: int) -> None:
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        import rclpy
        from rclpy.qos import QoSProfile
        from rclpy.serialization import serialize_message
        from tf2_msgs.msg import TFMessage

        from kin_ros.ros.rclpy_internals import SubscriptionPoller, drain, raw_publisher
        self.rclpy, self._drain = rclpy, drain
        from rclpy.signals import SignalHandlerOptions
        self.ctx = rclpy.Context()
        # Ctrl-C raises KeyboardInterrupt here (and the finally of measure() ends the runs).
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f'fleet_bench_{n}', context=self.ctx,
                                      start_parameter_services=False)
        self.n = n
        self.watched = sorted({i * n // min(n, sample) for i in range(min(n, sample))})
        k = len(self.watched) + 1        # the last slot counts /tf
        self.counts = [0] * k
        self.first = [0.0] * k
        self.last: list[bytes | None] = [None] * k
        self.subs = []
        qos = QoSProfile(depth=100)
        topics = [(Odometry, f'/r{i}/odom') for i in self.watched] + [(TFMessage, '/tf')]
        for slot, (msg_type, topic) in enumerate(topics):
            sub = self.node.create_subscription(msg_type, topic, lambda m: None, qos,
                                                raw=True)
            sub.slot = slot
            self.subs.append(sub)
        self.poller = SubscriptionPoller(self.subs, self.ctx)
        self.pubs = [raw_publisher(self.node.create_publisher(Twist, f'/r{i}/cmd_vel', 10))
                     for i in range(n)]
        twist = Twist()
        twist.linear.x, twist.angular.z = 0.2, 0.1
        self.command = twist
        self.cmd_raw = serialize_message(twist)
        self.Odometry, self.TFMessage = Odometry, TFMessage

    def pump(self, seconds: float, count: bool = True) -> None:
        """Publish commands at 10 Hz and take what arrives for ``seconds``."""
        end = time.monotonic() + seconds
        next_cmd = 0.0
        while True:
            now = time.monotonic()
            if now >= end:
                return
            if now >= next_cmd:
                for send in self.pubs:
                    send(self.cmd_raw)
                next_cmd = now + 0.1
            for sub in self.poller.ready(20_000_000):
                slot = sub.slot

                def take(raw, info, slot=slot):
                    if count:
                        self.counts[slot] += 1
                    if not self.first[slot]:
                        self.first[slot] = time.monotonic()
                    self.last[slot] = raw
                self._drain(sub, take, 1000, context=self.ctx)

    def all_seen(self) -> bool:
        return all(self.first)

    def tf_robots(self) -> int:
        """Return how many transforms the last /tf message held."""
        from rclpy.serialization import deserialize_message
        raw = self.last[-1]
        return 0 if raw is None else len(deserialize_message(raw, self.TFMessage).transforms)

    def moved(self) -> int:
        """Return how many watched robots' last odometry twist is the command."""
        from rclpy.serialization import deserialize_message
        ok = 0
        for raw in self.last[:-1]:
            if raw is None:
                continue
            t = deserialize_message(raw, self.Odometry).twist.twist
            ok += (t.linear.x == self.command.linear.x
                   and t.angular.z == self.command.angular.z)
        return ok

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def measure(kind: str, n: int, window: float, shards: int, tmp: Path,
            services: bool = False, sample: int = 50) -> dict:
    """Start ``kind`` ('floor' or 'kin_ros') for N robots, measure, stop; return the row."""
    harness = Harness(n, sample)
    if kind == 'floor':
        cmds = [[sys.executable, '-c', FLOOR, str(n)]]
    else:
        config = tmp / f'fleet_{n}.yaml'
        _fleet_yaml(n, config, services)
        cmds = [[sys.executable, '-m', 'kin_ros.nodes.bringup', str(config), '--shard',
                 f'{k}/{shards}'] for k in range(1, shards + 1)]
    t0 = time.monotonic()
    procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True) for c in cmds]
    row = {'kind': kind, 'n': n, 'shards': len(procs)}
    try:
        deadline = t0 + 120.0
        while not harness.all_seen() and time.monotonic() < deadline:
            harness.pump(0.2, count=False)
        seen = [f for f in harness.first if f]
        row['startup'] = (max(seen) - t0) if harness.all_seen() else float('nan')
        harness.pump(2.0, count=False)
        harness.counts = [0] * len(harness.counts)
        cpu0 = sum(_cpu_s(p.pid) for p in procs)
        w0 = time.monotonic()
        harness.pump(window)
        elapsed = time.monotonic() - w0
        cpu1 = sum(_cpu_s(p.pid) for p in procs)
        rates = [c / elapsed for c in harness.counts[:-1]]
        row.update(cores=(cpu1 - cpu0) / elapsed, min=min(rates),
                   median=statistics.median(rates), tf=harness.counts[-1] / elapsed,
                   tf_robots=harness.tf_robots(), watched=len(rates),
                   rss=sum(_rss_mb(p.pid) for p in procs),
                   moved=harness.moved() if kind == 'kin_ros' else None)
    finally:
        stop_process_groups(procs)
        harness.close()
    return row


def _per_step_us(row: dict) -> float:
    """Return the CPU (us) per robot-step: cores over robots times the /tf rate per shard."""
    steps = row['n'] * row['tf'] / row['shards']
    return 1e6 * row['cores'] / steps if steps else float('nan')


def _table(rows: list[dict]) -> str:
    lines = ['| N | kin_ros cores | floor cores | ratio | kin_ros odom min / median Hz | '
             'kin_ros /tf Hz per shard (robots each) | floor odom min / median Hz | '
             'floor /tf Hz | '
             'kin_ros / floor CPU per robot-step us | kin_ros RSS MB | floor RSS MB | '
             'kin_ros start-up s | moved as commanded |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    by = {(r['kind'], r['n']): r for r in rows}
    for n in sorted({r['n'] for r in rows}):
        k, f = by.get(('kin_ros', n)), by.get(('floor', n))
        if not k or not f:
            continue
        shards = f' ({k["shards"]} shards)' if k['shards'] > 1 else ''
        lines.append(
            f'| {n}{shards} | {k["cores"]:.3f} | {f["cores"]:.3f} | '
            f'{k["cores"] / max(f["cores"], 1e-9):.2f} | {k["min"]:.1f} / {k["median"]:.1f} | '
            f'{k["tf"] / k["shards"]:.1f} ({k["tf_robots"]}) | '
            f'{f["min"]:.1f} / {f["median"]:.1f} | '
            f'{f["tf"]:.1f} | {_per_step_us(k):.1f} / {_per_step_us(f):.1f} | '
            f'{k["rss"]:.0f} | {f["rss"]:.0f} | {k["startup"]:.1f} | '
            f'{k["moved"]}/{k["watched"]} |')
    return '\n'.join(lines)


def _plot(rows: list[dict], path: Path) -> None:
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        print('(matplotlib not installed: no plot)')
        return
    fig, (ax, per) = plt.subplots(1, 2, figsize=(10, 4))
    for kind, style in (('kin_ros', 'o-'), ('floor', 's--')):
        mine = sorted((r for r in rows if r['kind'] == kind), key=lambda r: r['n'])
        ax.plot([r['n'] for r in mine], [r['cores'] for r in mine], style, label=kind)
        per.plot([r['n'] for r in mine], [_per_step_us(r) for r in mine], style, label=kind)
    ax.set_xscale('log')
    ax.set_xlabel('robots (50 Hz asked)')
    ax.set_ylabel('CPU (cores)')
    ax.set_title('CPU of the publishing process(es)')
    per.set_xscale('log')
    per.set_xlabel('robots (50 Hz asked)')
    per.set_ylabel('CPU per robot-step (us)')
    per.set_title('per robot and step (rates differ when starved)')
    for a in (ax, per):
        a.grid(True, alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    print(f'wrote {path}')


def _from_log(path: str) -> list[dict]:
    """Return the rows a run printed (one dict per line), to re-render its table."""
    import ast
    return [ast.literal_eval(line.replace('nan', 'None')) for line in
            Path(path).read_text().splitlines() if line.startswith("{'kind'")]


def main() -> int:
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--sizes', default='1,10,100,500,1000')
    parser.add_argument('--window', type=float, default=10.0, help='measurement (s)')
    parser.add_argument('--sample', type=int, default=50,
                        help="robots whose odometry is counted (and /tf, with every robot's)")
    parser.add_argument('--parameter-services', action='store_true',
                        help="per-robot parameter services (default: the fleet node's)")
    parser.add_argument('--shard-above', type=int, default=500,
                        help='split a fleet larger than this over two shard processes')
    parser.add_argument('--table-from', metavar='LOG', help='re-render the table (and plot) '
                        'of a run from its printed rows, without measuring')
    opts = parser.parse_args()
    if opts.table_from:
        rows = _from_log(opts.table_from)
        print(_table(rows))
        _plot(rows, ROOT / 'bench' / 'fleet.png')
        return 0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(v) for v in opts.sizes.split(',')):
            for kind in ('floor', 'kin_ros'):
                shards = 2 if kind == 'kin_ros' and n > opts.shard_above else 1
                row = measure(kind, n, opts.window, shards, Path(tmp),
                              opts.parameter_services, opts.sample)
                print(row, flush=True)
                rows.append(row)
    print(_table(rows))
    _plot(rows, ROOT / 'bench' / 'fleet.png')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
