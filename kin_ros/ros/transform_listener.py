"""tf2_ros's module name: ``from kin_ros.ros.transform_listener import TransformListener``.

The class lives in :mod:`kin_ros.ros.listener`.
"""

from kin_ros.ros.listener import TransformListener

__all__ = ['TransformListener']
