"""The demo's summary, read back from the recording (``kin_ros.bag``), and its pictures.

Distances come from each robot's ``<ns>/odom`` positions (metres, summed segment lengths);
final poses are ``T_world_<ns>/base_link`` from ``buffer_from_bag`` at the last common time.
``trajectories.png`` is ``kin_ros.bag.plot``'s picture; ``frames.png`` is
``kin_ros.tree.drawing``'s tree drawing of what the listener received.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ['RobotSummary', 'robot_summaries', 'tree_text', 'parents_of', 'write_pictures']


@dataclass(frozen=True)
class RobotSummary:
    """One robot over the recording: messages, distance (m), final pose in ``frame``."""

    name: str
    messages: int
    rate_hz: float
    distance_m: float
    frame: str
    x: float
    y: float
    yaw: float


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    """Return the length (m) of the polyline through the positions ``x``, ``y`` (m)."""
    if len(x) < 2:
        return 0.0
    return float(np.hypot(np.diff(x), np.diff(y)).sum())


def robot_summaries(bag: Path, robots: Sequence[str], world: str) -> list[RobotSummary]:
    """Summarise each robot namespace's odometry and final pose in ``world``."""
    from kin_ros.bag import buffer_from_bag, summary, trajectory
    from kin_ros.tree import TransformException

    info = summary(bag)
    buffer = buffer_from_bag(bag)
    out = []
    for robot in robots:
        topic = f'/{robot}/odom'
        stats = info.topics.get(topic)
        traj = trajectory(bag, topic) if stats is not None else None
        distance = path_length(traj.x, traj.y) if traj is not None else 0.0
        frame, x, y, yaw = world, math.nan, math.nan, math.nan
        try:
            x, y, yaw = buffer.lookup_transform(world, f'{robot}/base_link').transform.to_pose2d()
        except TransformException:
            if traj is not None and len(traj.t):   # not connected to the world: odom frame
                frame, x, y, yaw = f'{robot}/odom', traj.x[-1], traj.y[-1], traj.yaw[-1]
        out.append(RobotSummary(robot, stats.count if stats else 0,
                                stats.rate_hz if stats else 0.0, distance, frame,
                                float(x), float(y), float(yaw)))
    return out


def parents_of(bag: Path) -> dict[str, str]:
    """Return ``{child: parent}`` of every frame in the recording."""
    from kin_ros.bag import buffer_from_bag

    buffer = buffer_from_bag(bag)
    parents = {}
    for frame in buffer.frames():
        parent = buffer.parent_of(frame)
        if parent is not None:
            parents[frame] = parent
    return parents


def tree_text(parents: Mapping[str, str]) -> str:
    """Draw ``{child: parent}`` as an indented tree, roots first, children sorted.

    >>> print(tree_text({'b': 'a', 'c': 'b', 'd': 'a'}))
    a
    ├── b
    │   └── c
    └── d
    """
    children: dict[str, list[str]] = {}
    for child, parent in parents.items():
        children.setdefault(parent, []).append(child)
    roots = sorted(set(parents.values()) - set(parents))
    lines: list[str] = []

    def walk(frame: str, prefix: str, last: bool, depth: int, seen: set[str]) -> None:
        if depth:
            lines.append(prefix + ('└── ' if last else '├── ') + frame)
            prefix += '    ' if last else '│   '
        else:
            lines.append(frame)
        if frame in seen:
            return
        seen.add(frame)
        kids = sorted(children.get(frame, []))
        for i, kid in enumerate(kids):
            walk(kid, prefix, i == len(kids) - 1, depth + 1, seen)

    for root in roots:
        walk(root, '', True, 0, set())
    return '\n'.join(lines)


def write_pictures(bag: Path, edges: list, trajectories_png: Path,
                   frames_png: Path) -> list[Path]:
    """Write both pictures; return the paths written (a failing one is reported, not fatal)."""
    from kin_ros.bag.plot import plot_trajectories
    from kin_ros.tree.drawing import render_tree_png

    written = []
    plot_trajectories(bag, trajectories_png)
    written.append(trajectories_png)
    if edges:
        render_tree_png(edges, frames_png, title=f'demo: {len(edges)} transforms')
        written.append(frames_png)
    return written
