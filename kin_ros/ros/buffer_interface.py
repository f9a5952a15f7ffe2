"""tf2_ros's module name: ``BufferInterface`` and the exceptions tf2_ros defines beside it.

The classes live in :mod:`kin_ros.ros.buffer`.
"""

from kin_ros.ros.buffer import BufferInterface, NotImplementedException, TypeException

__all__ = ['BufferInterface', 'NotImplementedException', 'TypeException']
