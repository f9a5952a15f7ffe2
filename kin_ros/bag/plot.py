"""Plot every odometry topic's path (``kin_ros bag plot PATH -o trajectories.png``).

Each ``nav_msgs/Odometry`` topic is drawn in its ``header.frame_id``; when the recorded transforms
connect those frames, all paths are drawn in one common frame instead (``map`` if present, else
the root of the first path's frame), each position mapped through ``lookup_transform`` at its
stamp. Heading arrows every few samples, the start marked with a circle, the end with a cross.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from kin_ros.bag.errors import BagError
from kin_ros.bag.offline import buffer_from_bag, odometry_topics, trajectory
from kin_ros.bag.reader import read_messages

ARROWS_PER_PATH = 20


def _frame_of(path, topic: str) -> str:
    for _, msg, _ in read_messages(path, [topic]):
        return msg.header.frame_id
    return ''


def _common_frame(buffer, frames: list[str]) -> str | None:
    """Return a frame every odometry frame connects to, preferring ``map`` and roots."""
    known = set(buffer.frames())
    roots_first = sorted(known, key=lambda f: (buffer.parent_of(f) is not None, f))
    candidates = (['map'] if 'map' in known else []) + roots_first
    for frame in candidates:
        if all(f == frame or buffer.can_transform(frame, f, 0) for f in frames):
            return frame
    return None


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (N, 3) by unit quaternions ``q`` (N, 4, scalar first)."""
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _in_frame(buffer, target: str, source: str, stamps_ns: np.ndarray, x: np.ndarray,
              y: np.ndarray, yaw: np.ndarray):
    """Map positions and headings in ``source`` at stamps (int ns) into ``target``.

    Stamps outside the transform data use the latest transform instead.
    """
    if target == source:
        return x, y, yaw
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    try:
        quats, trans = buffer.lookup_transforms(target, source, stamps)
    except Exception:  # noqa: BLE001 - some stamps outside the data: one at a time
        rows = []
        for stamp in stamps:
            try:
                rows.append(buffer.lookup_transform(target, source, int(stamp)).as_tuple())
            except Exception:  # noqa: BLE001 - fall back to the latest transform
                rows.append(buffer.lookup_transform(target, source, 0).as_tuple())
        pose = np.array(rows, dtype=float).reshape(-1, 7)
        quats, trans = pose[:, :4], pose[:, 4:]
    zeros = np.zeros_like(np.asarray(x, dtype=float))
    points = _rotate(quats, np.column_stack([x, y, zeros])) + trans
    heading = _rotate(quats, np.column_stack([np.cos(yaw), np.sin(yaw), zeros]))
    return points[:, 0], points[:, 1], np.arctan2(heading[:, 1], heading[:, 0])


def plot_trajectories(path: str | os.PathLike, output: str | os.PathLike = 'trajectories.png',
                      topics: list[str] | None = None) -> Path:
    """Draw the odometry paths of a recording to ``output`` (PNG, SVG or PDF by extension)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    topics = topics or odometry_topics(path)
    if not topics:
        raise BagError('no nav_msgs/msg/Odometry topic to plot', path)
    frames = {topic: _frame_of(path, topic) for topic in topics}
    buffer = buffer_from_bag(path)
    common = _common_frame(buffer, sorted(set(frames.values()))) if len(
        set(frames.values())) > 1 else None
    paths = {topic: trajectory(path, topic) for topic in topics}
    if not any(len(traj.t) for traj in paths.values()):
        raise BagError(f'no odometry message of {", ".join(topics)} could be read: nothing to '
                       'plot', path)
    fig, ax = plt.subplots(figsize=(8, 8))
    for topic, traj in paths.items():
        if len(traj.t) == 0:
            continue
        x, y, yaw = traj.x, traj.y, traj.yaw
        frame = frames[topic]
        if common is not None:
            x, y, yaw = _in_frame(buffer, common, frame, traj.stamp_ns, x, y, yaw)
        line, = ax.plot(x, y, label=f'{topic} ({common or frame})')
        color = line.get_color()
        step = max(1, len(x) // ARROWS_PER_PATH)
        ax.quiver(x[::step], y[::step], np.cos(yaw[::step]), np.sin(yaw[::step]),
                  color=color, angles='xy', scale_units='xy', scale=None, width=0.004,
                  alpha=0.7)
        ax.plot(x[0], y[0], 'o', color=color, markersize=9, label=f'{topic} start')
        ax.plot(x[-1], y[-1], 'X', color=color, markersize=10, label=f'{topic} end')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize='small')
    ax.set_title(f'{Path(path).name}: odometry' + (f' in {common}' if common else ''))
    output = Path(output)
    fig.savefig(output, dpi=120, bbox_inches='tight')
    plt.close(fig)
    return output
