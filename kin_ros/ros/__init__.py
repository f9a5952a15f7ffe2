"""The rclpy layer of kin_ros: message conversion, broadcasters, listener, a tf2_ros Buffer.

Porting from tf2_ros is ``sed 's/tf2_ros/kin_ros.ros/g'``: the same names at the package level
(``from kin_ros.ros import Buffer, TransformListener, LookupException, ...``) and in tf2_ros's
modules (``kin_ros.ros.buffer``, ``.transform_listener``, ``.transform_broadcaster``,
``.static_transform_broadcaster``, ``.buffer_interface``). Transforms travel as
``tf2_msgs/msg/TFMessage`` on ``/tf`` and ``/tf_static`` with tf2_ros's QoS (see
``kin_ros.ros.qos``); message conversion lives in ``kin_ros.ros.conversions`` only.
"""

from kin_ros.ros.broadcasters import StaticTransformBroadcaster, TransformBroadcaster
from kin_ros.ros.buffer import Buffer, BufferInterface, NotImplementedException, TypeException
from kin_ros.ros.listener import TransformListener
from kin_ros.tree import (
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

__all__ = [
    'TransformBroadcaster', 'StaticTransformBroadcaster', 'TransformListener', 'Buffer',
    'BufferInterface', 'TransformException', 'LookupException', 'ConnectivityException',
    'ExtrapolationException', 'ForwardExtrapolationException',
    'BackwardExtrapolationException', 'NoDataForExtrapolationException',
    'InvalidArgumentException', 'TimeoutException', 'TypeException', 'NotImplementedException',
]
