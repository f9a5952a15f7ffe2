"""Asked live of a ``Buffer``: where is a point fixed in one frame, in another.

``LiveQuestion`` is an rclpy node with a ``kin_ros.ros.Buffer`` fed by a ``TransformListener``
(spinning in its own thread). ``ask()`` expresses a point fixed in the ``source`` frame in the
``target`` frame at the latest time all links of the path have (a ``PointStamped`` stamped 0
through ``Buffer.transform``), i.e. ``p_target = T_target_source p_source``. A
``FrameGraphRecorder`` hook keeps the tree as received, for the frames picture.
"""

from __future__ import annotations

from dataclasses import dataclass
import time
from typing import Callable, Sequence

from geometry_msgs.msg import PointStamped
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from kin_ros.ros import Buffer, TransformListener
from kin_ros.ros.conversions import point_from_msg, point_to_msg, time_msg_to_ns
from kin_ros.tree.frame_graph import EdgeStats, FrameGraphRecorder

__all__ = ['Answer', 'LiveQuestion']


@dataclass(frozen=True)
class Answer:
    """``point`` (m) in ``frame``, evaluated at ``stamp_ns`` (the latest common time, ns)."""

    stamp_ns: int
    frame: str
    point: tuple[float, float, float]


class LiveQuestion:
    """Listen to the transform topics and answer where a fixed point is in another frame."""

    def __init__(self, source: str, point: Sequence[float], target: str,
                 node_name: str = 'demo_question'):
        """Start rclpy in a private context (no signal handlers: the demo owns Ctrl-C)."""
        self.source = source
        self.point = tuple(float(v) for v in point)
        self.target = target
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(node_name, context=self.context)
        self.buffer = Buffer(node=self.node)
        self.listener = TransformListener(self.buffer, self.node, spin_thread=True)
        self.frames = FrameGraphRecorder()
        self.listener.message_hooks.append(self._record)

    def _record(self, msg, authority: str, static: bool) -> None:
        self.frames.add(msg, authority, static, time.time_ns())

    def ask(self) -> Answer:
        """Return the point in ``target`` now; raises a ``TransformException`` if unknown."""
        query = PointStamped()
        query.header.frame_id = self.source   # stamp 0: the latest common time
        query.point = point_to_msg(self.point)
        result = self.buffer.transform(query, self.target)
        x, y, z = (float(v) for v in point_from_msg(result.point))
        return Answer(time_msg_to_ns(result.header.stamp), result.header.frame_id, (x, y, z))

    def can_answer(self) -> bool:
        """Return True once the whole path from ``source`` to ``target`` is known."""
        return self.buffer.can_transform(self.target, self.source, Time())

    def wait_until(self, ready: Callable[[], bool], timeout: float,
                   alive: Callable[[], bool] = lambda: True, period: float = 0.05) -> bool:
        """Poll ``ready`` until true, ``timeout`` s pass or ``alive()`` turns false."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and alive():
            if ready():
                return True
            time.sleep(period)
        return bool(ready())

    def subscribed_by(self, topic: str, node_name: str) -> bool:
        """Return True once a node called ``node_name`` subscribes ``topic``."""
        return any(info.node_name == node_name
                   for info in self.node.get_subscriptions_info_by_topic(topic))

    def edges(self) -> list[EdgeStats]:
        """Return the frame tree as received (one ``EdgeStats`` per child frame)."""
        return self.frames.edges()

    def close(self) -> None:
        """Stop listening and shut the private context down."""
        try:
            self.listener.unregister()
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)



