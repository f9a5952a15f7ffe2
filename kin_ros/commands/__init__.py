"""The everyday ``ros2`` commands under ``kin_ros``: ``topic``, ``node`` and ``param``.

ros2cli is not on PyPI; these give its spelling, flags and output for the verbs a person uses
every day. The parsers import no rclpy (``kin_ros bag ...`` stays fast); each verb imports it
when it runs.
"""

from kin_ros.commands.node import add_node_parser
from kin_ros.commands.param import add_param_parser
from kin_ros.commands.topic import add_topic_parser

__all__ = ['add_topic_parser', 'add_node_parser', 'add_param_parser']
