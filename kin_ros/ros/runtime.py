"""``kin_ros.nodes.runtime`` under the name it had in ``ros/``, for ``nodes/mcap_replay.py`` only.

The start-up of the executables lives in ``kin_ros.nodes.runtime``; this module re-exports it
until ``mcap_replay`` imports it from there, then goes (``test_import_isolation``'s
``RE_EXPORTS`` names it as the one arrow up the table).
"""

from kin_ros.nodes.runtime import *  # noqa: F401, F403
from kin_ros.nodes.runtime import __all__  # noqa: F401
