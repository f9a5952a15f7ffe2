"""A time-aware transform tree with tf2's semantics, in pure Python (no rclpy).

``TransformBuffer`` keeps one cache of ``T_parent_child`` per child frame, stamped in integer
nanoseconds, and answers ``lookup_transform(target, source, time_ns)`` with ``T_target_source``
(interpolated between samples, tf2's errors outside them). See ``docs/tree.md``.
"""

from kin_ros.tree.buffer import QUATERNION_NORM_TOLERANCE, TransformBuffer
from kin_ros.tree.exceptions import (
    BackwardExtrapolationException,
    ConnectivityException,
    ExtrapolationException,
    ForwardExtrapolationException,
    InvalidArgumentException,
    LookupException,
    NoDataForExtrapolationException,
    TimeoutException,
    TransformException,
)
from kin_ros.tree.introspection import FrameInfo
from kin_ros.tree.rejection import Rejection, RejectionCode
from kin_ros.tree.stamped import LookupResult, StampedTransform
from kin_ros.tree.waiting import Waiter
from kin_ros.tree.walk import MAX_GRAPH_DEPTH

__all__ = [
    'BackwardExtrapolationException', 'ConnectivityException', 'ExtrapolationException',
    'ForwardExtrapolationException', 'FrameInfo', 'InvalidArgumentException',
    'LookupException', 'LookupResult', 'MAX_GRAPH_DEPTH', 'NoDataForExtrapolationException',
    'QUATERNION_NORM_TOLERANCE', 'Rejection', 'RejectionCode', 'StampedTransform',
    'TimeoutException', 'TransformBuffer', 'TransformException', 'Waiter',
]
