"""Transform broadcasters: ``tf2_msgs/msg/TFMessage`` on ``/tf`` and ``/tf_static``.

Drop-ins for ``tf2_ros.TransformBroadcaster`` and ``StaticTransformBroadcaster`` (Jazzy's
constructors ``(node, qos=None)``, ``sendTransform`` alias), with tf2_ros's QoS (see ``qos``):

- ``TransformBroadcaster.send_transform(list)`` publishes the list as ONE ``TFMessage``;
- ``StaticTransformBroadcaster`` keeps every static transform it was given and publishes them
  all together in one message each time, on a transient-local topic of depth 1, so a late
  subscriber receives the whole set in that one latched message.

One difference on purpose: re-sending a static transform for a child the broadcaster already
holds replaces it (tf2_ros Jazzy keeps the first one and ignores the update, geometry2
#704/#705; later distributions replace it too).
"""

from __future__ import annotations

import threading
from typing import Iterable

from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from tf2_msgs.msg import TFMessage

from kin_ros.ros.qos import (
    TF_STATIC_BROADCASTER_DEPTH,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    tf_qos,
    tf_static_qos,
)

__all__ = ['TransformBroadcaster', 'StaticTransformBroadcaster']


def _as_list(transform: TransformStamped | Iterable[TransformStamped]) -> list[TransformStamped]:
    if isinstance(transform, TransformStamped):
        items = [transform]
    else:
        try:
            items = list(transform)
        except TypeError:
            raise TypeError('send_transform expects geometry_msgs.msg.TransformStamped or a '
                            f'list of them, got {type(transform).__name__}') from None
    for item in items:
        if not isinstance(item, TransformStamped):
            raise TypeError('send_transform expects geometry_msgs.msg.TransformStamped or a '
                            f'list of them, got {type(item).__name__}')
    return items


class TransformBroadcaster:
    """Publish dynamic transforms on ``/tf`` (reliable, volatile, keep last 100)."""

    def __init__(self, node: Node, qos: QoSProfile | int | None = None):
        """Create the ``/tf`` publisher on ``node``; ``qos`` is a profile or a keep-last depth."""
        if qos is None:
            qos = tf_qos()
        elif isinstance(qos, int) and not isinstance(qos, bool):
            qos = tf_qos(qos)
        elif not isinstance(qos, QoSProfile):
            raise TypeError(f'qos must be a QoSProfile or a depth, got {type(qos).__name__}')
        self.node = node
        self.pub_tf = node.create_publisher(TFMessage, TF_TOPIC, qos)

    def send_transform(self, transform: TransformStamped | Iterable[TransformStamped]) -> None:
        """Publish one ``TransformStamped``, or a list of them, as one ``TFMessage``."""
        self.pub_tf.publish(TFMessage(transforms=_as_list(transform)))

    sendTransform = send_transform  # noqa: N815 - tf2_ros's name

    def destroy(self) -> None:
        """Destroy the publisher."""
        self.node.destroy_publisher(self.pub_tf)


class StaticTransformBroadcaster:
    """Publish static transforms on ``/tf_static`` (reliable, transient local, keep last 1).

    Every call publishes one ``TFMessage`` with all the transforms held, one per child frame
    (in the order the children were first sent; a re-sent child is replaced in place). ``qos``
    is a profile, or a keep-last depth of the transient-local profile.
    """

    def __init__(self, node: Node, qos: QoSProfile | int | None = None):
        """Create the transient-local ``/tf_static`` publisher on ``node``."""
        if qos is None:
            qos = tf_static_qos(TF_STATIC_BROADCASTER_DEPTH)
        elif isinstance(qos, int) and not isinstance(qos, bool):
            qos = tf_static_qos(qos)
        elif not isinstance(qos, QoSProfile):
            raise TypeError(f'qos must be a QoSProfile or a depth, got {type(qos).__name__}')
        self.node = node
        self.net_message = TFMessage()
        self._index: dict[str, int] = {}
        self._lock = threading.Lock()
        self.pub_tf = node.create_publisher(TFMessage, TF_STATIC_TOPIC, qos)

    @property
    def transforms(self) -> list[TransformStamped]:
        """Every static transform currently held, one per child frame."""
        with self._lock:
            return list(self.net_message.transforms)

    def send_transform(self, transform: TransformStamped | Iterable[TransformStamped]) -> None:
        """Add or replace (by ``child_frame_id``) static transforms; publish all of them."""
        items = _as_list(transform)
        with self._lock:
            held = list(self.net_message.transforms)
            for msg in items:
                at = self._index.get(msg.child_frame_id)
                if at is None:
                    self._index[msg.child_frame_id] = len(held)
                    held.append(msg)
                else:
                    held[at] = msg
            self.net_message.transforms = held
            self.pub_tf.publish(self.net_message)

    sendTransform = send_transform  # noqa: N815 - tf2_ros's name

    def destroy(self) -> None:
        """Destroy the publisher."""
        self.node.destroy_publisher(self.pub_tf)
