"""``kin_ros topic|node|param list`` right after a simulator and a static publisher appear.

For each round a new ``diff_drive_sim`` and ``static_transform_publisher`` start (in a
namespace of their own); once this script's own node receives their ``odom`` and
``/tf_static`` ("they appear") the three lists are called at once, again and again, until the
round has its share of the calls, then both are stopped. Every answer is checked for
completeness (the two nodes, their topics, the simulator's parameters). Run quiet and beside a
CPU burner (test/tools/cpu_burn.py, one spinning process per core), with the graph daemon
warm; prints a Markdown section (calls complete, median and 95th percentile time per verb,
the load average). ``--diagnose`` also polls the daemon's graph every 20 ms and prints, per
round, when each expected name first showed there relative to "they appear", and for an
incomplete answer what it lacked and when the daemon's graph held it.

    bench/graph_lists.py [--calls 100] [--rounds 20] [--no-burn] [--diagnose]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import threading
import time

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from kin_ros.dds_env import BENCH_DOMAIN_IDS, local_ros_environment  # noqa: E402
from kin_ros.process_group import stop_process_groups  # noqa: E402

BIN = Path(sys.executable).parent


def kin_ros(*args: str) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.monotonic()
    out = subprocess.run([str(BIN / 'kin_ros'), *args], capture_output=True, text=True,
                         timeout=120)
    return time.monotonic() - t0, out


def expected(verb: str, ns: str) -> set[str]:
    """Return the words a complete answer of ``verb list`` holds."""
    if verb == 'topic':
        return {f'/{ns}/odom', f'/{ns}/cmd_vel', '/tf', '/tf_static'}
    if verb == 'node':
        return {f'/{ns}/sim', f'/static_{ns}'}
    return {f'/{ns}/sim:', f'/static_{ns}:', 'cmd_vel_timeout'}


def missing(verb: str, ns: str, out: subprocess.CompletedProcess) -> set[str]:
    """Return what a ``verb list`` answer lacks (everything when it failed)."""
    want = expected(verb, ns)
    return want if out.returncode != 0 else want - set(out.stdout.split())


def graph_missing(verb: str, ns: str, graph: dict) -> set[str]:
    """Return what the daemon's raw graph lacks for ``verb list`` (``param``: its nodes)."""
    nodes = {e['namespace'].rstrip('/') + '/' + e['name'] for e in graph['nodes']}
    if verb == 'topic':
        return expected(verb, ns) - {t for t, _ in graph['topics']}
    return expected('node', ns) - nodes


def trace(verb: str, ns: str, appeared: float) -> str:
    """Ask the daemon for its raw graph every 20 ms until it holds what ``verb list`` needs."""
    from kin_ros.commands.daemon import DaemonClient
    client = DaemonClient()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        graph = client.call('snapshot', False)
        if graph is not None and not graph_missing(verb, ns, graph):
            return f"the daemon's graph complete {time.monotonic() - appeared:.3f} s after"
        time.sleep(0.02)
    return "the daemon's graph still incomplete 10 s after"


class Watcher:
    """Polls the daemon's raw graph every 20 ms; notes when each expected name first shows."""

    def __init__(self, ns: str):
        from kin_ros.commands.daemon import DaemonClient
        self.client = DaemonClient()
        self.ns = ns
        self.first: dict[str, float] = {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        want = expected('topic', self.ns) | expected('node', self.ns)
        while not self.stop.is_set() and want - set(self.first):
            graph = self.client.call('snapshot', False)
            if graph is not None:
                now = time.monotonic()
                have = want - graph_missing('topic', self.ns, graph) - \
                    graph_missing('node', self.ns, graph)
                for name in have - set(self.first):
                    self.first[name] = now
            time.sleep(0.02)

    def report(self, appeared: float) -> str:
        self.stop.set()
        self.thread.join()
        return ', '.join(f'{n} {t - appeared:+.3f}' for n, t in
                         sorted(self.first.items(), key=lambda kv: kv[1]))


class Probe:
    """A node of this script that says when the simulator's odometry and /tf_static arrive."""

    def __init__(self):
        self.appeared = 0.0
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node('graph_lists_probe')
        self.seen: set[str] = set()
        self.latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def watch(self, ns: str) -> list:
        from nav_msgs.msg import Odometry
        from tf2_msgs.msg import TFMessage
        self.seen = set()
        self.appeared = 0.0

        def see(what: str) -> None:
            self.seen.add(what)
            if len(self.seen) == 2 and not self.appeared:
                self.appeared = time.monotonic()

        def tf(msg) -> None:
            if any(t.child_frame_id == f'{ns}/odom' for t in msg.transforms):
                see('tf_static')
        return [self.node.create_subscription(Odometry, f'/{ns}/odom',
                                              lambda m: see('odom'), 10),
                self.node.create_subscription(TFMessage, '/tf_static', tf, self.latched)]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def run(calls: int, rounds: int, probe: Probe,
        diagnose: bool) -> dict[str, tuple[int, list[float]]]:
    per_round = max(1, calls // rounds)
    results = {'topic': (0, []), 'node': (0, []), 'param': (0, [])}
    stamp = os.getpid()
    for r in range(rounds):
        ns = f'gl{stamp}_{r}'
        subs = probe.watch(ns)
        watcher = Watcher(ns) if diagnose else None
        procs = [subprocess.Popen([str(BIN / 'diff_drive_sim'), '--ros-args', '-r',
                                   f'__ns:=/{ns}', '-r', '__node:=sim'],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True),
                 subprocess.Popen([str(BIN / 'static_transform_publisher'), '--frame-id',
                                   f'{ns}/map', '--child-frame-id', f'{ns}/odom', '--ros-args',
                                   '-r', f'__node:=static_{ns}'], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)]
        try:
            deadline = time.monotonic() + 60
            while probe.seen != {'odom', 'tf_static'} and time.monotonic() < deadline:
                time.sleep(0.01)
            if probe.seen != {'odom', 'tf_static'}:
                print(f'round {r}: only {sorted(probe.seen)} arrived within 60 s',
                      file=sys.stderr)
            if watcher is not None:   # the probe's own graph when the messages came
                names = set(probe.node.get_fully_qualified_node_names())
                print(f'round {r}: the probe knows {sorted(names & expected("node", ns))}',
                      file=sys.stderr)
            for _ in range(per_round):
                for verb in results:
                    asked = time.monotonic() - probe.appeared
                    took, out = kin_ros(verb, 'list')
                    ok, times = results[verb]
                    lacks = missing(verb, ns, out)
                    if lacks:
                        print(f'round {r}: {verb} list asked {asked:.3f} s after they appeared '
                              f'(answered in {took:.3f} s) lacks {sorted(lacks)}; '
                              + (trace(verb, ns, probe.appeared) if diagnose else
                                 f'{out.stdout}{out.stderr}'), file=sys.stderr)
                    results[verb] = (ok + (not lacks), times + [took])
            if watcher is not None:
                print(f'round {r}: the daemon first showed (s after they appeared) '
                      f'{watcher.report(probe.appeared)}', file=sys.stderr)
        finally:
            stop_process_groups(procs)
            for s in subs:
                probe.node.destroy_subscription(s)
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--calls', type=int, default=100, help='calls of each list per run')
    parser.add_argument('--rounds', type=int, default=20,
                        help='new simulator + static publisher this many times per run')
    parser.add_argument('--no-burn', action='store_true', help='only the quiet run')
    parser.add_argument('--diagnose', action='store_true',
                        help='after an incomplete answer, ask the daemon for its graph every '
                             '20 ms and print how long after "appeared" it held everything')
    args = parser.parse_args()
    local_ros_environment(domain_range=BENCH_DOMAIN_IDS)
    subprocess.run([str(BIN / 'kin_ros'), 'daemon', 'start'], check=True,
                   capture_output=True)
    probe = Probe()
    rows = []
    loads: dict[str, tuple[float, float]] = {}
    try:
        for load in ('quiet',) + (() if args.no_burn else ('CPU burner',)):
            burner = None
            if load != 'quiet':
                burner = subprocess.Popen([sys.executable, str(REPO / 'test' / 'tools' /
                                                               'cpu_burn.py'),
                                           '--watch-pid', str(os.getpid())],
                                          start_new_session=True)
            try:
                load_before = os.getloadavg()[0]
                results = run(args.calls, args.rounds, probe, args.diagnose)
                loads[load] = (load_before, os.getloadavg()[0])
            finally:
                if burner is not None:
                    os.killpg(burner.pid, signal.SIGKILL)
                    burner.wait()
            for verb, (ok, times) in results.items():
                times.sort()
                p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
                rows.append(f'| {load} | `{verb} list` | {ok}/{len(times)} | '
                            f'{statistics.median(times):.3f} s | {p95:.3f} s |')
    finally:
        probe.close()
        subprocess.run([str(BIN / 'kin_ros'), 'daemon', 'stop'], capture_output=True)
    print('## Graph lists right after a simulator and a static publisher appear\n')
    print(f'{args.rounds} rounds of a new `diff_drive_sim` + `static_transform_publisher`; '
          'the lists are called as soon as their messages arrive; the graph daemon is warm.\n')
    print('| load | command | complete | median | 95th pct |\n|---|---|---|---|---|')
    print('\n'.join(rows))
    print('\nLoad average (1 min) before and after each part: ' + ', '.join(
        f'{load} {a:.2f} -> {b:.2f}' for load, (a, b) in loads.items()) + '.')
    return 0


if __name__ == '__main__':
    sys.exit(main())
