"""``tf_monitor [FRAME_A FRAME_B]``: publishing rate and delay per frame, net delay of a chain.

Delay is "now minus stamp" on the node's clock, per received message. For a chain
``FRAME_A -> FRAME_B`` the net delay is now minus the stamp of
``lookup_transform(FRAME_A, FRAME_B)`` at the latest common time, sampled on every message.
Reports every second; ``-t SECONDS`` or ``--once`` prints one report after that long and exits.
"""

from __future__ import annotations

import argparse
import time
from typing import Sequence

from rclpy.node import Node

from kin_ros.nodes.runtime import ArgumentParser, Ending, Spin, UsageError, run
from kin_ros.ros.buffer import Buffer
from kin_ros.ros.listener import TransformListener
from kin_ros.tree import TransformException
from kin_ros.tree.frame_graph import EdgeStats, FrameGraphRecorder

__all__ = ['TfMonitor', 'format_report', 'main']


class TfMonitor(Node):
    """Collect per-frame statistics and, for a chain, the net delay."""

    def __init__(self, frame_a: str | None = None, frame_b: str | None = None):
        """Subscribe the transform topics through a listener with a recording hook."""
        super().__init__('tf_monitor')
        self.frame_a, self.frame_b = frame_a, frame_b
        self.buffer = Buffer(node=self)
        self.listener = TransformListener(self.buffer, self)
        self.recorder = FrameGraphRecorder()
        self.chain_delays: list[float] = []
        self.chain_error = ''
        self.listener.message_hooks.append(self._record)

    def _record(self, msg, authority: str, static: bool) -> None:
        now_ns = self.get_clock().now().nanoseconds
        self.recorder.add(msg, authority, static, now_ns)
        if self.frame_a and self.frame_b:
            try:
                st = self.buffer.core.lookup_transform(self.frame_a, self.frame_b, 0)
            except TransformException as err:
                self.chain_error = str(err)
                return
            self.chain_error = ''
            if st.stamp_ns:  # an all-static chain has no delay
                self.chain_delays.append((now_ns - st.stamp_ns) * 1e-9)
                if len(self.chain_delays) > 10000:
                    del self.chain_delays[:5000]

    def chain(self) -> list[str]:
        """Return the frames from FRAME_A up to the common ancestor and down to FRAME_B."""
        core = self.buffer.core

        def up(frame: str) -> list[str]:
            path = [frame]
            while len(path) < 1000:
                try:
                    parent = core.parent_of(path[-1])
                except TransformException:
                    break
                if parent is None:
                    break
                path.append(parent)
            return path
        a, b = up(self.frame_a), up(self.frame_b)
        common = next((f for f in a if f in b), None)
        if common is None:
            return []
        return a[:a.index(common) + 1] + list(reversed(b[:b.index(common)]))


def _stats(values: list[float]) -> tuple[float, float]:
    return (sum(values) / len(values), max(values)) if values else (0.0, 0.0)


def format_report(node: TfMonitor) -> str:
    """Return tf2_monitor's report: the chain (if any), each frame, each broadcaster."""
    edges: list[EdgeStats] = node.recorder.edges()
    lines = []
    if node.frame_a and node.frame_b:
        lines.append(f'RESULTS: for {node.frame_a} to {node.frame_b}')
        chain = node.chain()
        lines.append('Chain is: ' + (' -> '.join(chain) if chain else
                                     f'(not connected: {node.chain_error or "no data"})'))
        avg, worst = _stats(node.chain_delays)
        lines.append(f'Net delay     avg = {avg:.6f}: max = {worst:.6f}')
    else:
        lines.append('RESULTS: for all Frames')
    lines.append('')
    lines.append('Frames:')
    for e in edges:
        avg, worst = _stats(e.delays_s)
        rate = 'static' if e.static else f'{e.rate_hz:.3f} Hz'
        lines.append(f'Frame: {e.child}, parent {e.parent}, published by {e.broadcaster}, '
                     f'rate {rate}, Average Delay: {avg:.6f}, Max Delay: {worst:.6f}')
    lines.append('')
    lines.append('All Broadcasters:')
    by_node: dict[str, list[EdgeStats]] = {}
    for e in edges:
        by_node.setdefault(e.broadcaster, []).append(e)
    for name, group in sorted(by_node.items()):
        delays = [d for e in group for d in e.delays_s]
        avg, worst = _stats(delays)
        rate = sum(e.rate_hz for e in group if not e.static)
        lines.append(f'Node: {name} {rate:.3f} Hz, Average Delay: {avg:.6f} Max Delay: '
                     f'{worst:.6f}')
    return '\n'.join(lines)


def main(args: Sequence[str] | None = None) -> int:
    """Run ``tf_monitor``; with ``-t``/``--once`` print one report and exit (1 if no data)."""
    return run('tf_monitor', args, _start, parse=_parse)


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = ArgumentParser(
        prog='tf_monitor', description='Per-frame rate and delay of /tf and /tf_static; '
        'with two frames also the net delay of the chain between them.')
    parser.add_argument('frames', nargs='*', metavar='FRAME', help='FRAME_A FRAME_B (optional)')
    parser.add_argument('-t', '--time', type=float, default=None,
                        help='listen this many seconds, print one report, exit')
    parser.add_argument('--once', action='store_true',
                        help='print one report after -t seconds (default 3) and exit')
    a = parser.parse_args(argv)
    if len(a.frames) not in (0, 2):
        raise UsageError('give no frames or two (FRAME_A FRAME_B)')
    a.duration = a.time if a.time is not None else (3.0 if a.once else None)
    return a


def _start(a: argparse.Namespace) -> Spin:
    """Report every second, or once after ``a.duration`` seconds (status 1 without data)."""
    node = TfMonitor(*(a.frames or [None, None]))
    start = time.monotonic()
    state = {'next': start + 1.0, 'done': False}

    def step() -> None:
        now = time.monotonic()
        if a.duration is None and now >= state['next']:
            state['next'] = now + 1.0
            print(format_report(node) + '\n', flush=True)
        elif a.duration is not None and now - start >= a.duration:
            state['done'] = True

    def finish(ending: Ending) -> int:
        if not state['done']:
            return 0
        print(format_report(node), flush=True)
        return 0 if node.recorder.edges() else 1
    return Spin([node], threads=1, after_step=step, until=lambda: state['done'],
                on_exit=finish, wake=0.05)


if __name__ == '__main__':
    raise SystemExit(main())
