"""tf2_ros's module name: ``from kin_ros.ros.transform_broadcaster import TransformBroadcaster``.

The class lives in :mod:`kin_ros.ros.broadcasters`.
"""

from kin_ros.ros.broadcasters import TransformBroadcaster

__all__ = ['TransformBroadcaster']
