"""The transform tree as observed on the wire: per-edge statistics, tf2's YAML and DOT.

``FrameGraphRecorder`` counts the transform messages of each child frame (parent,
broadcaster, rate, oldest and most recent stamp, receive delays). ``frame_infos`` turns its
edges into :class:`~kin_ros.tree.introspection.FrameInfo`, so ``frames_yaml`` and
``frames_dot`` are the buffer's writers (tf2's ``allFramesAsYAML`` fields and rate rule);
``kin_ros.tree.drawing.render_tree_png`` draws the same edges.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import threading
from typing import Any

from kin_ros.tree.introspection import FrameInfo, frames_as_dot, frames_as_yaml
from kin_ros.units import rate_hz

__all__ = ['EdgeStats', 'FrameGraphRecorder', 'frame_infos', 'frames_yaml', 'frames_dot']


@dataclass
class EdgeStats:
    """What was received for one child frame (stamps in integer ns)."""

    parent: str
    child: str
    broadcaster: str
    static: bool
    count: int = 0
    oldest_ns: int = 0
    newest_ns: int = 0
    first_receive_ns: int = 0
    last_receive_ns: int = 0
    delays_s: list[float] = field(default_factory=list)

    @property
    def rate_hz(self) -> float:
        """tf2's rate (Hz): messages over the span of their stamps, at least 100 us.

        A static edge reads as tf2 shows one: one sample over the floor, 10000 Hz.
        """
        if self.static:
            return rate_hz(1, 0)
        return rate_hz(self.count, self.newest_ns - self.oldest_ns)

    @property
    def buffer_length_s(self) -> float:
        """Seconds between the oldest and most recent stamp (0 for a static edge)."""
        return 0.0 if self.static else (self.newest_ns - self.oldest_ns) * 1e-9

    def info(self) -> FrameInfo:
        """Return the edge as the buffer's ``FrameInfo`` of its child frame."""
        return FrameInfo(frame=self.child, parent=self.parent, authority=self.broadcaster,
                         static=self.static, samples=self.count,
                         latest_stamp_ns=self.newest_ns, oldest_stamp_ns=self.oldest_ns,
                         rate_hz=0.0 if self.static else self.rate_hz)


class FrameGraphRecorder:
    """Collect ``EdgeStats`` from transform messages (thread-safe)."""

    def __init__(self, keep_delays: int = 1000):
        """Keep at most ``keep_delays`` receive delays per edge (for ``tf_monitor``)."""
        self.keep_delays = keep_delays
        self._edges: dict[str, EdgeStats] = {}
        self._lock = threading.Lock()

    def add(self, msg: Any, authority: str, static: bool, now_ns: int) -> None:
        """Record one message received at ``now_ns`` (the node clock, ns).

        ``msg`` has ``geometry_msgs/TransformStamped``'s fields (``header.stamp.sec``,
        ``.nanosec``, ``header.frame_id``, ``child_frame_id``).
        """
        stamp = msg.header.stamp
        stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        parent, child = msg.header.frame_id, msg.child_frame_id
        with self._lock:
            edge = self._edges.get(child)
            if edge is None or edge.parent != parent or edge.static != static:
                edge = EdgeStats(parent, child, authority, static, oldest_ns=stamp_ns,
                                 newest_ns=stamp_ns, first_receive_ns=now_ns)
                self._edges[child] = edge
            edge.count += 1
            edge.broadcaster = authority
            edge.oldest_ns = min(edge.oldest_ns, stamp_ns)
            edge.newest_ns = max(edge.newest_ns, stamp_ns)
            edge.last_receive_ns = now_ns
            if not static:
                edge.delays_s.append((now_ns - stamp_ns) * 1e-9)
                if len(edge.delays_s) > self.keep_delays:
                    del edge.delays_s[:len(edge.delays_s) - self.keep_delays]

    def edges(self) -> list[EdgeStats]:
        """Return a snapshot of every edge, sorted by child frame."""
        with self._lock:
            return [EdgeStats(**{**e.__dict__, 'delays_s': list(e.delays_s)})
                    for _, e in sorted(self._edges.items())]

    def reset(self) -> None:
        """Forget everything recorded."""
        with self._lock:
            self._edges.clear()


def frame_infos(edges: list[EdgeStats]) -> dict[str, FrameInfo]:
    """Return the buffer's ``FrameInfo`` of each edge's child frame, by frame id."""
    return {e.child: e.info() for e in edges}


def frames_yaml(edges: list[EdgeStats]) -> str:
    """Return tf2's frames YAML of the edges, each entry with a ``static`` key added.

    The buffer's ``all_frames_as_yaml`` text (tf2's fields, rate rule and quoting: a static
    frame shows rate 10000 and stamps 0) with ``static: true|false`` last in each entry.
    """
    return frames_as_yaml(frame_infos(edges), mark_static=True)


def frames_dot(edges: list[EdgeStats], now_ns: int = 0) -> str:
    """Return the edges as Graphviz DOT, as the buffer's ``to_dot`` writes its frames."""
    return frames_as_dot(frame_infos(edges), now_ns)
