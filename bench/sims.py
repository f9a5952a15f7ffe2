"""Benchmark the vehicle models and simulators.

1. Integrator accuracy: position error after 100 s of a constant turn (v = 1 m/s,
   w = 0.5 rad/s) for ``exact``, ``rk2``, ``euler`` at 10, 50 and 200 Hz, against the
   closed-form arc.
2. Fleet stepping: one ``integrate_fleet`` step of 1e5 robots against a Python loop calling
   ``integrate`` on the same robots.
3. Publish rate: the highest ``publish_rate`` at which ``diff_drive_sim`` keeps the p99 error
   of its step period (from odometry stamps) under 10 %, beside a bare rclpy timer node that
   publishes an ``Odometry`` per tick (the floor), both running at the same time (same load);
   and the same p99 while ``cmd_vel`` is flooded, beside that timer node with a ``cmd_vel``
   callback (a plain rclpy node) receiving the same flood.
4. Latency: ``cmd_vel`` publication to the first ``odom`` that carries it, beside an rclpy
   echo node (Twist in, Twist out: the transport floor), in the same run.

Run: ``.venv/bin/python bench/sims.py`` (about 70 s). Prints a Markdown section.
"""

import math
from pathlib import Path
import random
import subprocess
import sys
import time

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402
from kin_ros.models import arc_pose, integrate, integrate_fleet  # noqa: E402
from kin_ros.process_group import stop_process_group  # noqa: E402

RATES = [50, 100, 200, 400, 800]
RATE_WINDOW_S = 2.5
LATENCY_SAMPLES = 25

FLOOR_TIMER = """
import sys, rclpy
from rclpy.executors import ExternalShutdownException
from nav_msgs.msg import Odometry
rclpy.init()
node = rclpy.create_node('bench_floor_timer')
pub = node.create_publisher(Odometry, 'floor_odom', 10)
def tick():
    m = Odometry()
    m.header.stamp = node.get_clock().now().to_msg()
    pub.publish(m)
node.create_timer(1.0 / float(sys.argv[1]), tick)
if len(sys.argv) > 2:  # also take cmd_vel, as a plain rclpy node does: one callback each
    from geometry_msgs.msg import Twist
    node.create_subscription(Twist, 'cmd_vel', lambda m: None, 10)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
"""

ECHO = """
import rclpy
from rclpy.executors import ExternalShutdownException
from geometry_msgs.msg import Twist
rclpy.init()
node = rclpy.create_node('bench_echo')
pub = node.create_publisher(Twist, 'echo_out', 10)
node.create_subscription(Twist, 'echo_in', pub.publish, 10)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
"""




def fmt(x: float, unit: str = '') -> str:
    """Format a figure with 3 significant digits."""
    if x == 0:
        return f'0 {unit}'.strip()
    if not math.isfinite(x):
        return str(x)
    return f'{x:.3g} {unit}'.strip()


# ---------------------------------------------------------------- pure models

def integrator_rows() -> list[list[str]]:
    """Position error after 100 s of a constant turn, per method and rate."""
    v, w, duration = 1.0, 0.5, 100.0
    ref = arc_pose((0.0, 0.0, 0.0), v, w, duration)
    rows = []
    errors = {}
    for hz in (10, 50, 200):
        n = int(duration * hz)
        for method in ('exact', 'rk2', 'euler'):
            pose = (0.0, 0.0, 0.0)
            for _ in range(n):
                pose = integrate(pose, v, w, 1.0 / hz, method)
            errors[method, hz] = math.hypot(pose[0] - ref.x, pose[1] - ref.y)
    for hz in (10, 50, 200):
        exact = errors['exact', hz]
        rows.append([f'position error, 100 s turn, exact @ {hz} Hz', fmt(exact, 'm'),
                     'closed-form arc: 0 m', '-', '< 1e-9 m'])
        for method in ('rk2', 'euler'):
            e = errors[method, hz]
            rows.append([f'position error, 100 s turn, {method} @ {hz} Hz', fmt(e, 'm'),
                         f'exact: {fmt(exact, "m")}', f'{e / max(exact, 1e-300):.2g}x',
                         'exact <= rk2 <= euler'])
    return rows


def fleet_rows() -> list[list[str]]:
    """One vectorised step of 1e5 robots against a Python loop over them."""
    n = 100_000
    rng = np.random.default_rng(0)
    poses = rng.uniform(-10, 10, (n, 3))
    v = rng.uniform(-1, 1, n)
    w = rng.uniform(-1, 1, n)
    out = np.empty_like(poses)
    times = []
    for _ in range(20):
        t0 = time.perf_counter()
        integrate_fleet(poses, v, w, 0.02, 'exact', out=out)
        times.append(time.perf_counter() - t0)
    fleet = float(np.median(times))
    vl, wl = v.tolist(), w.tolist()
    pl = poses.tolist()
    t0 = time.perf_counter()
    loop = [integrate(pl[i], vl[i], wl[i], 0.02) for i in range(n)]
    loop_t = time.perf_counter() - t0
    assert np.allclose(np.array(loop), out, atol=1e-12)
    return [['step 1e5 robots (exact, one step)', fmt(fleet * 1e3, 'ms'),
             f'Python loop: {fmt(loop_t * 1e3, "ms")}', f'{loop_t / fleet:.0f}x faster',
             '>= 50x faster'],
            ['robot-steps per second (fleet)', fmt(n / fleet, '/s'),
             f'loop: {fmt(n / loop_t, "/s")}', f'{loop_t / fleet:.0f}x', '-']]


# ---------------------------------------------------------------- ROS processes
# Every ROS participant runs in a process of its own (no shared GIL), with a single-threaded
# executor: the bench process only starts them and reads their JSON reports.

def _child_stamps(topic: str, seconds: float) -> None:
    """Record header stamps of ``topic`` (Odometry) for ``seconds`` after the first one."""
    import json

    from nav_msgs.msg import Odometry
    import rclpy
    rclpy.init()
    node = rclpy.create_node('bench_stamps')
    stamps: list[int] = []
    node.create_subscription(
        Odometry, topic,
        lambda m: stamps.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec),
        1000)
    while not stamps:
        rclpy.spin_once(node, timeout_sec=0.1)
    print('ready', flush=True)
    stamps.clear()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(stamps), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _child_flood(seconds: float) -> None:
    """Publish Twist on cmd_vel as fast as possible for ``seconds``; print the rate."""
    import json

    from geometry_msgs.msg import Twist
    import rclpy
    rclpy.init()
    node = rclpy.create_node('bench_flood')
    pub = node.create_publisher(Twist, 'cmd_vel', 10)
    msg = Twist()
    msg.linear.x = 0.1
    sent = 0
    start_t = time.monotonic()
    while time.monotonic() - start_t < seconds:
        pub.publish(msg)
        sent += 1
    print(json.dumps(sent / seconds), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _child_latency(out_topic: str, in_topic: str, kind: str) -> None:
    """Publish distinct Twists on ``in_topic``; print delays until each shows on out."""
    import json

    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    import rclpy
    rclpy.init()
    node = rclpy.create_node('bench_latency')
    pending: dict[float, float] = {}
    delays: list[float] = []

    def on_msg(m):
        now = time.perf_counter()
        value = m.twist.twist.linear.x if kind == 'odom' else m.linear.x
        sent = pending.pop(value, None)
        if sent is not None:
            delays.append(now - sent)

    sub = node.create_subscription(Odometry if kind == 'odom' else Twist, out_topic, on_msg,
                                   1000)
    pub = node.create_publisher(Twist, in_topic, 10)
    deadline = time.monotonic() + 30
    while (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0) \
            and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    for k in range(LATENCY_SAMPLES):
        msg = Twist()
        msg.linear.x = 0.01 + 0.001 * k
        pending[msg.linear.x] = time.perf_counter()
        pub.publish(msg)
        end = time.monotonic() + 0.1 + random.uniform(0.0, 0.02)
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.005)
    print(json.dumps(delays), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def start(args: list[str], stdout=subprocess.DEVNULL) -> subprocess.Popen:
    """Start a process in its own group."""
    return subprocess.Popen(args, stdout=stdout, stderr=subprocess.DEVNULL, text=True,
                            start_new_session=True)


def child(*args: str) -> list[str]:
    """Return the command line that runs this script's child ``args``."""
    return [sys.executable, str(Path(__file__).resolve()), '--child', *args]




def period_p99_error(stamps_ns: list[int], rate: float) -> float:
    """Return the p99 of |period - 1/rate| / (1/rate) over consecutive stamps."""
    if len(stamps_ns) < 10:
        return math.inf
    periods = np.diff(np.array(stamps_ns, dtype=np.int64)) * 1e-9
    return float(np.percentile(np.abs(periods * rate - 1.0), 99))


def measure_pair(rate: float, sim_args: list[str], floor_args: list[str],
                 flood: bool = False) -> tuple[float, float, float]:
    """Run the simulator and the floor node side by side (same load, same flood).

    Returns (sim p99 period error, floor p99 period error, flood msg/s).
    """
    import json
    procs = [start(sim_args), start(floor_args)]
    recs = [start(child('stamps', topic, str(RATE_WINDOW_S)), stdout=subprocess.PIPE)
            for topic in ('odom', 'floor_odom')]
    flood_rate = 0.0
    try:
        if any(r.stdout.readline().strip() != 'ready' for r in recs):
            return math.inf, math.inf, 0.0
        flooder = start(child('flood', str(RATE_WINDOW_S + 0.5)), stdout=subprocess.PIPE) \
            if flood else None
        stamps = [json.loads(r.stdout.readline() or '[]') for r in recs]
        if flooder is not None:
            flood_rate = float(json.loads(flooder.stdout.readline() or '0'))
            stop_process_group(flooder)
    finally:
        for proc in recs + procs:
            stop_process_group(proc)
    return period_p99_error(stamps[0], rate), period_p99_error(stamps[1], rate), flood_rate


def rate_rows() -> list[list[str]]:
    """Highest publish_rate held (p99 period error < 10 %): sim beside a bare timer node."""
    sim = str(Path(sys.executable).parent / 'diff_drive_sim')
    held_sim = held_floor = 0
    detail = []
    for rate in RATES:
        p_sim, p_floor, _ = measure_pair(
            rate, [sim, '--ros-args', '-p', f'publish_rate:={rate:.1f}'],
            [sys.executable, '-c', FLOOR_TIMER, str(rate)])
        detail.append((rate, p_sim, p_floor))
        if p_sim < 0.1:
            held_sim = rate
        if p_floor < 0.1:
            held_floor = rate
    rows = [[f'highest publish_rate of {RATES} with p99 period error < 10 %', f'{held_sim} Hz',
             f'rclpy timer node: {held_floor} Hz',
             f'{held_sim / held_floor:.2f}' if held_floor else '-', '>= 200 Hz']]
    for rate, p_sim, p_floor in detail:
        rows.append([f'p99 period error @ {rate} Hz', f'{p_sim * 100:.1f} %',
                     f'rclpy timer node: {p_floor * 100:.1f} %',
                     f'{p_sim / p_floor:.2f}' if p_floor > 0 else '-', '< 10 %'])
    p_sim, p_plain, flood_rate = measure_pair(
        50, [sim, '--ros-args'], [sys.executable, '-c', FLOOR_TIMER, '50', 'sub'], flood=True)
    rows.append([f'p99 period error @ 50 Hz under a cmd_vel flood ({flood_rate:.0f} msg/s)',
                 f'{p_sim * 100:.1f} %',
                 f'rclpy timer node with a cmd_vel callback, same flood: {p_plain * 100:.1f} %',
                 f'{p_sim / p_plain:.2f}' if p_plain > 0 else '-', '< 10 %'])
    return rows


def _latency(out_topic: str, in_topic: str, kind: str) -> list[float]:
    import json
    proc = start(child('latency', out_topic, in_topic, kind), stdout=subprocess.PIPE)
    try:
        return json.loads(proc.stdout.readline() or '[]')
    finally:
        stop_process_group(proc)


def latency_rows() -> list[list[str]]:
    """cmd_vel -> odom latency of the simulator beside an echo node, same run."""
    sim_path = str(Path(sys.executable).parent / 'diff_drive_sim')
    rows = []
    echo = start([sys.executable, '-c', ECHO])
    try:
        floor = _latency('echo_out', 'echo_in', 'twist')
    finally:
        stop_process_group(echo)
    for rate in (50, 500):
        sim = start([sim_path, '--ros-args', '-p', f'publish_rate:={rate:.1f}',
                     '-p', 'cmd_vel_timeout:=0.0'])
        try:
            got = _latency('odom', 'cmd_vel', 'odom')
        finally:
            stop_process_group(sim)
        if not got or not floor:
            rows.append([f'cmd_vel -> odom latency @ {rate} Hz', 'no data', '-', '-', '-'])
            continue
        med, p95 = np.median(got) * 1e3, np.percentile(got, 95) * 1e3
        fmed = np.median(floor) * 1e3
        rows.append([f'cmd_vel -> odom latency @ {rate} Hz (median, {len(got)} samples)',
                     fmt(med, 'ms'), f'rclpy echo node: {fmt(fmed, "ms")}',
                     f'{med / fmed:.1f}x', f'<= floor + 1/rate ({1e3 / rate:.0f} ms)'])
        rows.append([f'cmd_vel -> odom latency @ {rate} Hz (p95)', fmt(p95, 'ms'),
                     f'echo p95: {fmt(np.percentile(floor, 95) * 1e3, "ms")}', '-', '-'])
    return rows


def main() -> int:
    """Run every part and print the Markdown section."""
    if len(sys.argv) > 2 and sys.argv[1] == '--child':
        mode, args = sys.argv[2], sys.argv[3:]
        if mode == 'stamps':
            _child_stamps(args[0], float(args[1]))
        elif mode == 'flood':
            _child_flood(float(args[0]))
        else:
            _child_latency(*args)
        return 0
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    rows = integrator_rows() + fleet_rows()
    rows += rate_rows()
    rows += latency_rows()
    print('## Sims')
    print()
    print('Models: constant turn v = 1 m/s, w = 0.5 rad/s for 100 s; fleet of 1e5 random '
          'robots. Nodes: `diff_drive_sim` processes over loopback DDS (fastrtps), periods '
          "from odometry stamps (the simulator's measured steps), latency to the first "
          '`odom` carrying a new command.')
    print()
    print('| measure | kin_ros | peer or floor | ratio | goal |')
    print('|---|---|---|---|---|')
    for r in rows:
        print('| ' + ' | '.join(r) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
