"""``TransformListener``: subscribe ``/tf`` and ``/tf_static`` (``tf2_msgs/TFMessage``).

tf2_ros Jazzy's listener: ``TransformListener(buffer, node, *, spin_thread=False, qos=None,
static_qos=None)`` with its QoS (``/tf`` reliable, volatile, keep last 100; ``/tf_static``
reliable, transient local, keep last 100) and each message's transforms inserted in order, so
kin_ros hears every tf2 broadcaster of the graph and tf2 hears kin_ros's. Its subscriptions
live in a reentrant callback group, so under a ``MultiThreadedExecutor`` a callback may block
in ``buffer.lookup_transform(..., timeout=...)`` while transforms keep arriving.

Beyond tf2_ros's:

- with ``spin_thread=True`` only the listener's subscriptions are spun, on a private node in
  its own thread (tf2_ros spins the whole node there);
- where no other thread would deliver (a single-threaded executor, or none), a blocking wait
  of the buffer takes the queued messages itself: the listener is a feeder of the core's wait
  (``TransformBuffer.add_feeder``); reassigning ``listener.buffer`` moves it;
- the authority of a transform is the publishing node when it is the topic's only publisher
  (tf2_ros says ``default_authority``); ``message_hooks`` see every accepted transform;
- when the node's clock jumps back (sim time restarted, a bag looped) the dynamic transforms
  are cleared (static ones stay) and a warning says so; extra keywords ``topic``,
  ``static_topic`` and ``jump_back_threshold``.
"""

from __future__ import annotations

import threading
import time as _time
from typing import Any, Callable

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import ClockChange, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from tf2_msgs.msg import TFMessage

from kin_ros.ros.buffer import Buffer
from kin_ros.ros.qos import TF_STATIC_TOPIC, TF_TOPIC, tf_qos, tf_static_qos
from kin_ros.ros.rclpy_internals import drain
from kin_ros.tree import Rejection, RejectionCode

__all__ = ['TransformListener', 'UNKNOWN_AUTHORITY']

UNKNOWN_AUTHORITY = 'unknown'
_AUTHORITY_REFRESH_S = 1.0
#: Messages one callback takes from its queue beyond the one it was called with.
DRAIN_LIMIT = 1000
#: Longest a drain keeps the executor (s): under a flood the node's timers still run
#: (``tf_echo`` printed 2 lines in 12 s while 50,000 transforms/s arrived on a loaded machine).
DRAIN_BUDGET_S = 0.01
#: A backward clock jump larger than this clears the dynamic transforms.
DEFAULT_JUMP_BACK = Duration(nanoseconds=1_000_000)


class _Authority:
    """Name the publisher of a topic cheaply: the node when it is the topic's only publisher.

    rclpy's message info carries no publisher id in Jazzy, so with several publishers on one
    topic the authority is ``'unknown'``. The graph is queried at most once per second.
    """

    def __init__(self, node: Node, topic: str):
        self.node = node
        self.topic = topic
        self.name = UNKNOWN_AUTHORITY
        self._checked = -1e9

    def get(self) -> str:
        now = _time.monotonic()
        if now - self._checked >= _AUTHORITY_REFRESH_S:
            self._checked = now
            try:
                infos = self.node.get_publishers_info_by_topic(self.topic)
            except Exception:  # noqa: BLE001 - the node may be shutting down
                infos = []
            if len(infos) == 1:
                ns = infos[0].node_namespace.rstrip('/')
                self.name = f'{ns}/{infos[0].node_name}'
            else:
                self.name = UNKNOWN_AUTHORITY
        return self.name


def _profile(qos: QoSProfile | int | None, default: Callable[..., QoSProfile],
             what: str) -> QoSProfile:
    if qos is None:
        return default()
    if isinstance(qos, int) and not isinstance(qos, bool):
        return default(qos)
    if not isinstance(qos, QoSProfile):
        raise TypeError(f'{what} must be a QoSProfile or a history depth, got '
                        f'{type(qos).__name__}')
    return qos


class TransformListener:
    """Feed ``buffer`` from the ``/tf`` and ``/tf_static`` topics of ``node``'s graph."""

    def __init__(self, buffer: Buffer, node: Node, *, spin_thread: bool = False,
                 qos: QoSProfile | int | None = None,
                 static_qos: QoSProfile | int | None = None,
                 topic: str = TF_TOPIC, static_topic: str = TF_STATIC_TOPIC,
                 jump_back_threshold: Duration | None = None) -> None:
        """Subscribe both topics and register the clock-jump handler on ``node``'s clock.

        ``qos``/``static_qos``: a profile or a keep-last depth (tf2_ros's defaults above).
        """
        if jump_back_threshold is None:
            jump_back_threshold = DEFAULT_JUMP_BACK
        qos = _profile(qos, tf_qos, 'qos')
        static_qos = _profile(static_qos, tf_static_qos, 'static_qos')
        self.node = node
        self.spin_thread = spin_thread
        self.jumps_back = 0
        self.executor: SingleThreadedExecutor | None = None
        self._thread: threading.Thread | None = None
        self._buffer: Buffer | None = None
        #: ``hook(transform, authority, static)`` for every transform the buffer accepted
        #: (tools use it; refused ones are logged by the buffer).
        self.message_hooks: list[Callable[[Any, str, bool], None]] = []
        if spin_thread:
            # A private node in the same context, spun by its own executor and thread.
            self._sub_node = rclpy.create_node(
                f'{node.get_name()}_tf_listener', namespace=node.get_namespace(),
                context=node.context, start_parameter_services=False, enable_rosout=False)
        else:
            self._sub_node = node
        # Default callback group is mutually exclusive, which would prevent waiting for
        # transforms from another callback in the same group (as tf2_ros says).
        self.group = ReentrantCallbackGroup()
        self.tf_sub = self._sub_node.create_subscription(
            TFMessage, topic, self.callback, qos, callback_group=self.group)
        self.tf_static_sub = self._sub_node.create_subscription(
            TFMessage, static_topic, self.static_callback, static_qos,
            callback_group=self.group)
        # The resolved names (after remapping) are what the graph knows.
        self._authority = _Authority(self._sub_node, self.tf_sub.topic_name)
        self._static_authority = _Authority(self._sub_node, self.tf_static_sub.topic_name)
        self.buffer = buffer
        self._jump_handle = node.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(
                nanoseconds=-abs(jump_back_threshold.nanoseconds)), on_clock_change=True),
            post_callback=self._on_jump)
        if spin_thread:
            self.executor = SingleThreadedExecutor(context=node.context)
            self.executor.add_node(self._sub_node)
            self._thread = threading.Thread(target=self._spin, name='kin_ros_tf_listener',
                                            daemon=True)
            self._thread.start()

    # tf2_ros's attribute names of the subscriptions, and kin_ros's older ones.
    @property
    def sub(self):  # noqa: D102 - alias
        return self.tf_sub

    @property
    def sub_static(self):  # noqa: D102 - alias
        return self.tf_static_sub

    @property
    def buffer(self) -> Buffer:
        """The buffer fed (assignable, as in tf2_ros; the feeder moves with it)."""
        return self._buffer

    @buffer.setter
    def buffer(self, buffer: Buffer) -> None:
        old = self._buffer
        if isinstance(old, Buffer):
            old.core.remove_feeder(self._feed)
        self._buffer = buffer
        if not self.spin_thread and isinstance(buffer, Buffer):
            buffer.core.add_feeder(self._feed)

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except (ExternalShutdownException, rclpy.executors.ShutdownException):
            pass
        except Exception:  # noqa: BLE001 - the context is shutting down
            pass

    # -- callbacks -----------------------------------------------------------------------

    def callback(self, data: TFMessage) -> None:
        """Insert the transforms of a ``/tf`` message, then of any others already waiting."""
        self._insert_all(data, False)
        self._drain(self.tf_sub, False)

    def static_callback(self, data: TFMessage) -> None:
        """Insert the transforms of a ``/tf_static`` message, then of any others waiting."""
        self._insert_all(data, True)
        self._drain(self.tf_static_sub, True)

    def _insert_all(self, data: TFMessage, static: bool) -> None:
        authority = (self._static_authority if static else self._authority).get()
        buffer = self._buffer
        insert = buffer.insert_transform if isinstance(buffer, Buffer) else None
        hooks = self.message_hooks
        for transform in data.transforms:
            if insert is None:  # another BufferInterface: tf2_ros's calls, nothing returned
                (buffer.set_transform_static if static else buffer.set_transform)(
                    transform, authority)
                ok = True
            else:
                rejection = insert(transform, authority, static)
                if (rejection is not None and not static
                        and self._ahead_of_clock(transform, rejection)):
                    buffer.clear()
                    rejection = insert(transform, authority, static)
                ok = rejection is None
            if ok and hooks:
                for hook in hooks:
                    hook(transform, authority, static)

    def _drain(self, sub, static: bool, limit: int = DRAIN_LIMIT) -> int:
        """Take up to ``limit`` queued messages of ``sub`` directly and insert them.

        rclpy's executors rebuild their wait set for every callback; taking a burst in one
        callback keeps the listener ahead of its queue (see bench/ros_tf.py).
        """
        insert = self._insert_all
        return drain(sub, lambda msg, info: insert(msg, static), limit,
                     context=self._sub_node.context, budget_s=DRAIN_BUDGET_S)

    def _ahead_of_clock(self, msg: Any, rejection: Rejection) -> bool:
        """Say whether ``msg`` was refused because its frame holds data from before a jump.

        After the clock jumped back, a transform of the old timeline still in flight can
        arrive after the buffer was cleared; its frame then refuses the whole new timeline as
        old data. Such data is more than the cache window ahead of the node's clock.
        """
        if rejection.code is not RejectionCode.OLD_DATA:
            return False
        core = self._buffer.core
        latest = core.latest_stamp_ns(msg.child_frame_id.lstrip('/') or '?')
        now = self.node.get_clock().now().nanoseconds
        if latest is None or now <= 0 or latest <= now + core.cache_time_ns:
            return False
        self.node.get_logger().warning(
            f'transforms of {msg.child_frame_id} are stamped {(latest - now) * 1e-9:.3f} s ahead '
            'of the clock (sent before it jumped back): clearing the transform buffer '
            '(dynamic transforms; static ones kept)')
        return True

    def _on_jump(self, jump: TimeJump) -> None:
        switched = jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED,
                                         ClockChange.ROS_TIME_DEACTIVATED)
        if jump.delta.nanoseconds >= 0 and not switched:
            return
        what = 'the clock source changed' if switched else (
            f'detected jump back in time of {-jump.delta.nanoseconds * 1e-9:.3f} s')
        self.node.get_logger().warning(
            f'{what[0].upper()}{what[1:]}: clearing the transform buffer (dynamic transforms; '
            'static ones kept)')
        self._buffer.clear()
        self.jumps_back += 1   # last: a reader that sees the count sees the jump handled

    def _feed(self) -> bool:
        """Take waiting messages in a blocked waiter's thread when no other thread would.

        A blocking wait in a callback of a single-threaded executor (``rclpy.spin(node)``),
        or on a node no executor spins, would otherwise hold the only thread that delivers
        transforms. Returns False when other threads deliver (multi-threaded executor).
        """
        executor = self._sub_node.executor
        if executor is not None and not isinstance(executor, SingleThreadedExecutor):
            return False
        self._drain(self.tf_sub, False)
        self._drain(self.tf_static_sub, True)
        return True

    # -- teardown ------------------------------------------------------------------------

    def unregister(self) -> None:
        """Destroy the subscriptions (and the private node and thread, if any)."""
        try:
            self._jump_handle.unregister()
        except Exception:  # noqa: BLE001
            pass
        if isinstance(self._buffer, Buffer):
            self._buffer.core.remove_feeder(self._feed)
        self._sub_node.destroy_subscription(self.tf_sub)
        self._sub_node.destroy_subscription(self.tf_static_sub)
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=2.0)
            if self._thread is not None:
                self._thread.join(timeout=2.0)
            self._sub_node.destroy_node()
            self.executor = None

    destroy = unregister
