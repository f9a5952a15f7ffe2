"""``view_frames``: listen for a while, then write the transform tree as YAML, DOT and PNG.

Files (``PREFIX`` defaults to ``frames_<date>_<time>``, as tf2's view_frames names them):

- ``PREFIX.yaml``: tf2's frames YAML (parent, broadcaster, rate, most recent, oldest, ...).
- ``PREFIX.gv``: Graphviz DOT of the tree with the same facts on each edge.
- ``PREFIX.png``: the tree drawn with matplotlib (no Graphviz needed).
- ``PREFIX_3d.png`` with ``--3d FRAME``: every frame's axes at its pose in FRAME.
"""

from __future__ import annotations

import argparse
from datetime import datetime
from pathlib import Path
import sys
import time
from typing import Sequence

from rclpy.node import Node

from kin_ros.nodes.runtime import ArgumentParser, Ending, Spin, UsageError, run
from kin_ros.ros.buffer import Buffer
from kin_ros.ros.listener import TransformListener
from kin_ros.tree.drawing import frame_poses_in, plot_frames, render_tree_png
from kin_ros.tree.frame_graph import FrameGraphRecorder, frames_dot, frames_yaml

__all__ = ['ViewFrames', 'write_outputs', 'main']


class ViewFrames(Node):
    """Record the transforms seen on the graph for a ``view_frames`` report."""

    def __init__(self):
        """Subscribe the transform topics through a listener with a recording hook."""
        super().__init__('view_frames')
        self.buffer = Buffer(node=self)
        self.listener = TransformListener(self.buffer, self)
        self.recorder = FrameGraphRecorder()
        self.listener.message_hooks.append(self._record)

    def _record(self, msg, authority: str, static: bool) -> None:
        self.recorder.add(msg, authority, static, self.get_clock().now().nanoseconds)


def write_outputs(node: ViewFrames, prefix: str, frame_3d: str | None = None) -> list[Path]:
    """Write the YAML, DOT and PNG files (and the 3D picture); return their paths."""
    edges = node.recorder.edges()
    now_ns = node.get_clock().now().nanoseconds
    base = Path(prefix)
    if base.parent != Path('.'):
        base.parent.mkdir(parents=True, exist_ok=True)
    paths = [base.with_name(base.name + '.yaml'), base.with_name(base.name + '.gv'),
             base.with_name(base.name + '.png')]
    paths[0].write_text(frames_yaml(edges))
    paths[1].write_text(frames_dot(edges, now_ns))
    render_tree_png(edges, paths[2], title=f'view_frames: {len(edges)} transforms, recorded at '
                    f'{now_ns * 1e-9:.3f}')
    if frame_3d:
        poses = frame_poses_in(node.buffer, frame_3d)
        fig = plot_frames(poses, frame_3d)
        path = base.with_name(base.name + '_3d.png')
        fig.savefig(path, dpi=110)
        paths.append(path)
    return paths


def main(args: Sequence[str] | None = None) -> int:
    """Run ``view_frames``: listen ``-t`` seconds (or until Ctrl-C), write the files."""
    return run('view_frames', args, _start, parse=_parse)


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = ArgumentParser(
        prog='view_frames', description='Listen to /tf and /tf_static, then write the '
        'frame tree as YAML, Graphviz DOT (.gv) and PNG.')
    parser.add_argument('-t', '--time', type=float, default=5.0,
                        help='seconds to listen (default 5)')
    parser.add_argument('-o', '--output', default=None,
                        help='file prefix (default frames_<date>_<time>)')
    parser.add_argument('--3d', dest='frame_3d', metavar='FRAME', default=None,
                        help="also draw every frame's axes at its pose in FRAME")
    a = parser.parse_args(argv)
    if not a.time >= 0:
        raise UsageError('-t must be >= 0')
    a.output = a.output or datetime.now().strftime('frames_%Y-%m-%d_%H.%M.%S')
    return a


def _start(a: argparse.Namespace) -> Spin:
    """Listen until ``a.time`` s have passed or Ctrl-C, then write what was seen."""
    node = ViewFrames()
    print(f'Listening to /tf and /tf_static for {a.time:g} seconds', flush=True)
    deadline = time.monotonic() + a.time

    def write(ending: Ending) -> int:
        if ending.interrupted:
            print('view_frames: interrupted: writing what was received so far', flush=True)
        paths = write_outputs(node, a.output, a.frame_3d)
        edges = node.recorder.edges()
        if not edges:
            print('view_frames: no transforms received', file=sys.stderr, flush=True)
        print(f'Generated {len(edges)} transforms: ' + ', '.join(map(str, paths)), flush=True)
        return 0
    return Spin([node], threads=1, until=lambda: time.monotonic() >= deadline, on_exit=write,
                wake=max(0.0, min(0.1, a.time)))


if __name__ == '__main__':
    raise SystemExit(main())
