"""tf2_ros's module name for ``StaticTransformBroadcaster``.

The class lives in :mod:`kin_ros.ros.broadcasters`.
"""

from kin_ros.ros.broadcasters import StaticTransformBroadcaster

__all__ = ['StaticTransformBroadcaster']
