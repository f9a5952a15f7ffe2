"""``tf_echo SOURCE TARGET``: print the transform of TARGET in SOURCE, as tf2_echo does.

It prints ``T_source_target`` (``lookup_transform(SOURCE, TARGET)``) at the latest common
time, ``--rate`` times per second::

    At time 12.500000000
    - Translation: [1.000, 0.000, 0.000]
    - Rotation: in Quaternion (xyzw) [0.000, 0.000, 0.247, 0.969]
    - Rotation: in RPY (radian) [0.000, -0.000, 0.500]
    - Rotation: in RPY (degree) [0.000, -0.000, 28.648]
    - Matrix:
      0.878 -0.479  0.000  1.000
      ...

(the layout of tf2_echo; the nanoseconds are zero-padded to 9 digits)

While the frames are unknown or unconnected it prints the reason and the known frames and
keeps trying. ``--once`` prints one transform and exits 0, or exits 1 after ``--timeout``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Sequence
import warnings

import numpy as np
from rclpy.node import Node

from kin_ros.nodes.runtime import ArgumentParser, Ending, Spin, run
from kin_ros.ros.buffer import Buffer
from kin_ros.ros.listener import TransformListener
from kin_ros.tree import TransformException

__all__ = ['TfEcho', 'format_transform', 'main']

EXIT_OK = 0
EXIT_TIMEOUT = 1
EXIT_USAGE = 2


def _vec(values, precision: int) -> str:
    return '[' + ', '.join(f'{float(v):.{precision}f}' for v in values) + ']'


def format_transform(stamped, precision: int = 3) -> str:
    """Format a core ``LookupResult`` in tf2_echo's layout (angles in rad and deg)."""
    T = stamped.transform
    q = T.rotation
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # gimbal lock: one valid solution is fine here
        rpy = q.to_rpy()
    sec, nanosec = divmod(stamped.stamp_ns, 1_000_000_000)
    lines = [
        # tf2_echo prints 'At time 0.0' for an all-static path.
        f'At time {sec}.{nanosec:09d}' if stamped.stamp_ns else 'At time 0.0',
        f'- Translation: {_vec(T.translation, precision)}',
        f'- Rotation: in Quaternion (xyzw) {_vec(q.xyzw, precision)}',
        f'- Rotation: in RPY (radian) {_vec(rpy[:3], precision)}',
        f'- Rotation: in RPY (degree) {_vec([math.degrees(a) for a in rpy[:3]], precision)}',
        '- Matrix:',
    ]
    M = np.asarray(T.matrix())
    width = precision + 3
    for row in M:
        lines.append('  ' + ' '.join(f'{v:{width}.{precision}f}' for v in row))
    return '\n'.join(lines)


class TfEcho(Node):
    """Look up ``T_source_target`` periodically and print it."""

    def __init__(self, source: str, target: str, rate_hz: float = 1.0, precision: int = 3,
                 once: bool = False, timeout_s: float = 5.0):
        """Subscribe the transform topics and start the print timer."""
        super().__init__('tf_echo')
        self.source, self.target = source, target
        self.precision = precision
        self.once = once
        self.exit_code: int | None = None
        self.buffer = Buffer(node=self)
        self.listener = TransformListener(self.buffer, self)
        self._last_reason = ''
        self._start = time.monotonic()
        self.timeout_s = timeout_s
        period = 0.05 if once else 1.0 / rate_hz
        self.timer = self.create_timer(period, self.tick)

    def tick(self) -> None:
        """Print the transform, or why it is not available."""
        try:
            stamped = self.buffer.core.lookup_transform(self.source, self.target, 0)
        except TransformException as err:
            reason = str(err)
            if reason != self._last_reason or not self.once:
                known = ', '.join(self.buffer.core.frames()) or '(none yet)'
                text = f'Waiting for transform {self.source} ->  {self.target}: {reason}'
                if 'Known frames' not in reason:
                    text += f'\nKnown frames: [{known}]'
                print(text, flush=True)
                self._last_reason = reason
            if self.once:
                if time.monotonic() - self._start > self.timeout_s:
                    print(f'tf_echo: no transform {self.source} -> {self.target} within '
                          f'{self.timeout_s:g} s: {reason}', file=sys.stderr, flush=True)
                    self.exit_code = EXIT_TIMEOUT
            return
        print(format_transform(stamped, self.precision), flush=True)
        if self.once:
            self.exit_code = EXIT_OK


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = ArgumentParser(
        prog='tf_echo', description='Print the transform of TARGET in SOURCE '
        '(lookup_transform(SOURCE, TARGET)) from /tf and /tf_static.')
    parser.add_argument('source', help='source frame: the frame the result is expressed in')
    parser.add_argument('target', help='target frame: the frame whose pose is printed')
    parser.add_argument('rate_positional', nargs='?', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=float, default=None, help='prints per second (1.0)')
    parser.add_argument('--precision', '-p', type=int, default=3, help='decimals (3)')
    parser.add_argument('--once', action='store_true',
                        help='print one transform and exit 0 (1 after --timeout)')
    parser.add_argument('--timeout', type=float, default=5.0,
                        help='seconds --once waits for the transform (5)')
    a = parser.parse_args(argv)
    a.rate = a.rate if a.rate is not None else (a.rate_positional or 1.0)
    if a.rate <= 0 or not math.isfinite(a.rate):
        parser.error('--rate must be a positive number of Hz')
    if not 0 <= a.precision <= 12:
        parser.error('--precision must be 0..12')
    return a


def main(args: Sequence[str] | None = None) -> int:
    """Run ``tf_echo``; with ``--once`` the exit status says whether it found the transform."""
    return run('tf_echo', args, _start, parse=_parse)


def _start(a: argparse.Namespace) -> Spin:
    node = TfEcho(a.source, a.target, a.rate, a.precision, a.once, a.timeout)

    def status(ending: Ending) -> int:
        return EXIT_OK if node.exit_code is None else node.exit_code
    return Spin([node], threads=1, until=lambda: node.exit_code is not None, on_exit=status)


if __name__ == '__main__':
    raise SystemExit(main())
