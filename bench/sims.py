"""Benchmark the vehicle models and simulators.

1. Integrator accuracy: position error after 100 s of a constant turn (v = 1 m/s,
   w = 0.5 rad/s) for ``exact``, ``rk2``, ``euler`` at 10, 50 and 200 Hz, against the
   closed-form arc.
2. Fleet stepping: one ``integrate_fleet`` step of 1e5 robots against a Python loop calling
   ``integrate`` on the same robots.
3. The pure step: ``DiffDriveSimulator.step`` and the node's whole step (simulate, build and
   publish odometry, transform and joint states), per call, in this process.
4. Step timing: the p99 error of the step period (from odometry stamps) of ``diff_drive_sim``
   beside a bare rclpy timer node that publishes an ``Odometry`` per tick (the floor), at 50,
   100, 200 and 400 Hz, quiet and under a ``cmd_vel`` flood (the timer node then has a plain
   ``cmd_vel`` callback receiving the same flood). One shared machine swings from run to run,
   so the two are interleaved: both processes run, and the one not measured is stopped
   (SIGSTOP) while the other is measured. A run is four windows of ``PERIODS / 2`` periods in
   the order sim, floor, floor, sim (the next run floor, sim, sim, floor), so a drift of the
   machine within the run weighs on both alike; the run's ratio is the p99 of the sim's
   ``PERIODS`` periods over the floor's, and the figure is the median of the per-run ratios
   over ``RUNS`` runs (``--runs N``). A second set of rows (50, 100 and 200 Hz) runs the
   simulator with ``realtime_priority`` ``REALTIME_PRIORITY`` (``--realtime-priority P``; 0
   skips the set), its stepping thread under SCHED_FIFO, the timer node as before;
   ``--equal-priority`` prints only the flood rows with both at SCHED_FIFO P, and
   ``--timing-only`` only the first set (normal scheduling, about 24 minutes).
5. Latency: ``cmd_vel`` publication to the first ``odom`` that carries it, beside an rclpy
   echo node (Twist in, Twist out: the transport floor), in the same run.

Run: ``.venv/bin/python bench/sims.py [--runs N] [--realtime-priority P] [--equal-priority |
--timing-only]``
(about 50 minutes with 9 runs; SCHED_FIFO needs root or ``ulimit -r``). Prints a Markdown
section.
"""

import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402
from kin_ros.models import arc_pose, integrate, integrate_fleet  # noqa: E402
from kin_ros.process_group import lower_session_priority, stop_process_group  # noqa: E402

#: Rates (Hz) of the step-timing rows, quiet and under the flood.
QUIET_RATES = (50, 100, 200, 400)
FLOOD_RATES = (50, 100, 200)
#: Interleaved runs per rate and condition (the median of their ratios is the figure).
RUNS = 9
#: Periods per side and run (the p99 of 1000 periods is their tenth-largest error; with 250 it
#: was the third-largest, and one scheduler stall in a window decided the run).
PERIODS = 1000
#: Seconds a resumed process runs before its window starts (its first step is a long one).
SETTLE_S = 0.4
LATENCY_SAMPLES = 25
#: The simulator's ``realtime_priority`` in the second set of timing rows (0: no second set);
#: ros2_control's controller_manager steps at 50 by default.
REALTIME_PRIORITY = 50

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
if int(sys.argv[2]):   # SCHED_FIFO for the spinning (main) thread, as the simulator's option
    import os
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(sys.argv[2])))
# Also take cmd_vel, as a plain rclpy node does: one callback per message (none when quiet).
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

def _child_stamps(*topics: str) -> None:
    """Record (topic index, header stamp ns) of Odometry ``topics`` until stdin closes.

    Prints 'ready' once every topic has delivered, then the JSON list of records; a message
    the middleware reports lost (this recorder fell behind) is a record (-1 - index, wall ns).
    """
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.event_handler import SubscriptionEventCallbacks
    rclpy.init()
    node = rclpy.create_node('bench_stamps')
    records: list[tuple[int, int]] = []
    for k, topic in enumerate(topics):
        lost = SubscriptionEventCallbacks(
            message_lost=lambda info, k=k: records.append((-1 - k, time.time_ns())))
        node.create_subscription(
            Odometry, topic,
            lambda m, k=k: records.append(
                (k, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)), 1000,
            event_callbacks=lost)
    while len({k for k, _ in records}) < len(topics):
        rclpy.spin_once(node, timeout_sec=0.1)
    print('ready', flush=True)
    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    while not done.is_set():
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(records), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _child_flood(seconds: float) -> None:
    """Publish Twist on cmd_vel as fast as possible for ``seconds``; print the rate.

    At nice 10, its session too, as the reliability test's flooder: the figure is how the nodes
    cope with the flood they receive, not how much CPU the flooder takes from them.
    """
    lower_session_priority(10)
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


def start(args: list[str], stdout=subprocess.DEVNULL, stdin=None) -> subprocess.Popen:
    """Start a process in its own group."""
    return subprocess.Popen(args, stdin=stdin, stdout=stdout, stderr=subprocess.DEVNULL,
                            text=True, start_new_session=True)


def child(*args: str) -> list[str]:
    """Return the command line that runs this script's child ``args``."""
    return [sys.executable, str(Path(__file__).resolve()), '--child', *args]




def period_p99_error(windows_ns: list[list[int]], rate: float) -> float:
    """Return the p99 of |period - 1/rate| / (1/rate) over the periods inside each window.

    ``windows_ns`` holds the sorted stamps (ns) of each window; no period spans two windows.
    """
    periods = [np.diff(np.array(w, dtype=np.int64)) * 1e-9 for w in windows_ns if len(w) > 1]
    if sum(len(p) for p in periods) < 10:
        return math.inf
    return float(np.percentile(np.abs(np.concatenate(periods) * rate - 1.0), 99))


def _pause(proc: subprocess.Popen, stop: bool) -> None:
    """Stop (SIGSTOP) or continue (SIGCONT) a child's whole process group."""
    try:
        os.killpg(proc.pid, signal.SIGSTOP if stop else signal.SIGCONT)
    except ProcessLookupError:
        pass


def interleaved(rate: float, flood: bool, runs: int, sim_priority: int = 0,
                floor_priority: int = 0) -> dict:
    """Measure the simulator and the floor node in alternating windows at ``rate`` Hz.

    ``sim_priority`` is the simulator's ``realtime_priority``, ``floor_priority`` the same for
    the floor node (0: normal scheduling). Returns per-run p99 errors of both, their ratios,
    and the flood's rate (msg/s).
    """
    sim_exe = str(Path(sys.executable).parent / 'diff_drive_sim')
    sim = start([sim_exe, '--ros-args', '-p', f'publish_rate:={rate:.1f}',
                 '-p', 'cmd_vel_timeout:=0.0', '-p', f'realtime_priority:={sim_priority}'])
    floor = start([sys.executable, '-c', FLOOR_TIMER, str(rate), str(floor_priority)])
    rec = start(child('stamps', 'odom', 'floor_odom'), stdout=subprocess.PIPE,
                stdin=subprocess.PIPE)
    window_s = PERIODS / 2 / rate
    flooder = None
    windows: list[tuple[int, int, int, int]] = []   # (run, 0 = sim / 1 = floor, t0, t1 ns)
    try:
        if rec.stdout.readline().strip() != 'ready':
            return {}
        if flood:
            seconds = runs * 4 * (window_s + SETTLE_S) + 3.0
            flooder = start(child('flood', f'{seconds:.1f}'), stdout=subprocess.PIPE)
            time.sleep(1.0)   # the flood reaches both subscribers
        procs = (sim, floor)
        for run in range(runs):
            for who in ((0, 1, 1, 0) if run % 2 == 0 else (1, 0, 0, 1)):
                _pause(procs[1 - who], True)
                _pause(procs[who], False)
                time.sleep(SETTLE_S)
                t0 = time.time_ns()
                time.sleep(window_s)
                windows.append((run, who, t0, time.time_ns()))
        for proc in procs:
            _pause(proc, False)
        flood_rate = 0.0
        if flooder is not None:
            flood_rate = float(json.loads(flooder.stdout.readline() or '0'))
        rec.stdin.close()
        records = json.loads(rec.stdout.readline() or '[]')
    finally:
        for proc in (sim, floor):
            _pause(proc, False)
        for proc in [p for p in (flooder, rec, sim, floor) if p is not None]:
            stop_process_group(proc)
    # A window counts when the recorder saw it whole: no message reported lost until 1 s after
    # it, and at least half the periods (else the recorder, not the node, was starved). A run
    # counts when all four of its windows do.
    stamps: dict[tuple[int, int], list[list[int]]] = {}
    broken: set[int] = set()
    for run, who, t0, t1 in windows:
        got = sorted(t for k, t in records if k == who and t0 <= t <= t1)
        lost = any(k == -1 - who and t0 <= t <= t1 + 1_000_000_000 for k, t in records)
        if lost or len(got) < 0.5 * (t1 - t0) * 1e-9 * rate:
            broken.add(run)
        stamps.setdefault((run, who), []).append(got)
    errors: list[list[float]] = [[], []]
    for run in sorted({run for run, _ in stamps} - broken):
        for who in (0, 1):
            errors[who].append(period_p99_error(stamps[run, who], rate))
    ratios = [a / b for a, b in zip(*errors) if b > 0]
    return {'sim': errors[0], 'floor': errors[1], 'ratios': ratios, 'flood': flood_rate,
            'runs': runs}


def timing_rows(runs: int, sim_priority: int = 0, floor_priority: int = 0,
                quiet_rates: tuple[int, ...] = QUIET_RATES) -> list[list[str]]:
    """P99 period error of the simulator beside the bare timer node, interleaved runs.

    ``sim_priority``/``floor_priority``: SCHED_FIFO priority of each (0: normal scheduling).
    """
    rows = []
    held = {0: 0, 1: 0}
    sim_name = f'diff_drive_sim, realtime_priority {sim_priority}: ' if sim_priority else ''
    floor_fifo = f' at SCHED_FIFO {floor_priority}' if floor_priority else ''
    for flood, rates in ((False, quiet_rates), (True, FLOOD_RATES)):
        for rate in rates:
            got = interleaved(rate, flood, runs, sim_priority, floor_priority)
            if not got or not got['ratios']:
                rows.append([f'p99 period error @ {rate} Hz' + (' (flood)' if flood else ''),
                             'no data', '-', '-', '-'])
                continue
            sim, floor = float(np.median(got['sim'])), float(np.median(got['floor']))
            ratio = float(np.median(got['ratios']))
            if not flood:
                held[0] = rate if sim < 0.1 else held[0]
                held[1] = rate if floor < 0.1 else held[1]
            where = (f' under a cmd_vel flood ({got["flood"]:.0f} msg/s)' if flood else '')
            peer = ('rclpy timer node with a cmd_vel callback, same flood' if flood
                    else 'rclpy timer node') + floor_fifo
            rows.append([f'{sim_name}p99 period error @ {rate} Hz{where}, median of '
                         f'{len(got["ratios"])} interleaved runs', f'{sim * 100:.1f} %',
                         f'{peer}: {floor * 100:.1f} %',
                         f'{ratio:.2f} (runs {min(got["ratios"]):.2f}..'
                         f'{max(got["ratios"]):.2f})', '<= 1.5'])
    if sim_priority or floor_priority or quiet_rates != QUIET_RATES:
        return rows
    rows.insert(0, [f'highest publish_rate of {list(QUIET_RATES)} with median p99 period '
                    'error < 10 %', f'{held[0]} Hz', f'rclpy timer node: {held[1]} Hz',
                    f'{held[0] / held[1]:.2f}' if held[1] else '-', '>= 200 Hz'])
    return rows


def step_rows() -> list[list[str]]:
    """Cost of one pure simulator step and of the node's whole step, in this process."""
    from kin_ros.models import DiffDrive, DiffDriveSimulator, MotionConfig, VelocityCommand
    sim = DiffDriveSimulator(DiffDrive(0.05, 0.15), MotionConfig(cmd_vel_timeout=0.0))
    sim.step(VelocityCommand(0.2, 0.1), 0.02)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        sim.step(None, 0.02)
    pure = (time.perf_counter() - t0) / n
    import rclpy

    from kin_ros.nodes.diff_drive_sim import DiffDriveSim
    rclpy.init()
    node = DiffDriveSim()
    try:
        node._step_once()
        n = 3000
        t0 = time.perf_counter()
        for _ in range(n):
            node._step_once()
        whole = (time.perf_counter() - t0) / n
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return [['DiffDriveSimulator.step (pure, no ROS)', fmt(pure * 1e6, 'µs'), '-', '-', '-'],
            ['node step: simulate + odom, /tf, joint_states built and published',
             fmt(whole * 1e6, 'µs'), f'one 200 Hz period: {fmt(5000.0, "µs")}',
             f'{whole / 0.005 * 100:.1f} % of it', '-']]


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
            _child_stamps(*args)
        elif mode == 'flood':
            _child_flood(float(args[0]))
        else:
            _child_latency(*args)
        return 0
    def option(name: str, default: int) -> int:
        return int(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default

    runs = option('--runs', RUNS)
    priority = option('--realtime-priority', REALTIME_PRIORITY)
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    if '--equal-priority' in sys.argv:
        # Only the flood rows with both the simulator and the timer node at SCHED_FIFO.
        rows = timing_rows(runs, priority, priority, quiet_rates=())
    elif '--timing-only' in sys.argv:
        # Only the timing rows at normal scheduling (quiet and flood, about 24 minutes).
        rows = timing_rows(runs)
    else:
        rows = integrator_rows() + fleet_rows() + step_rows()
        rows += timing_rows(runs)
        if priority:
            rows += timing_rows(runs, priority, quiet_rates=QUIET_RATES[:3])
        rows += latency_rows()
    print('## Sims')
    print()
    print('Models: constant turn v = 1 m/s, w = 0.5 rad/s for 100 s; fleet of 1e5 random '
          'robots. Nodes: `diff_drive_sim` processes over loopback DDS (fastrtps), periods '
          "from odometry stamps (the simulator's measured steps); each run measures "
          f'{PERIODS} periods of each in four windows (sim, timer node, timer node, sim; the '
          'other one stopped), and the figure is the median of the per-run ratios; latency '
          'to the first `odom` carrying a new command.')
    print()
    print('| measure | kin_ros | peer or floor | ratio | goal |')
    print('|---|---|---|---|---|')
    for r in rows:
        print('| ' + ' | '.join(r) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
