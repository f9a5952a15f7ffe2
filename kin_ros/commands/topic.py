"""``kin_ros topic list|info|echo|hz|bw|pub``: ros2cli's ``ros2 topic`` on a pip-only ROS.

Same verbs, flags and output as ``ros2 topic`` in Jazzy: ``echo`` prints each message as YAML
followed by ``---`` (``--csv``, ``--field a.b``, ``--once``, ``--qos-*``), ``hz`` prints
``average rate: ...`` about once a second, ``bw`` the bandwidth from the serialized sizes,
``pub`` publishes a message given as YAML (``"{linear: {x: 0.2}}"``) at ``-r`` Hz, ``--once``
or ``-t`` times. Message types are found from the graph. Errors are one line on stderr and
exit status 1; Ctrl-C ends a command with status 2 (``signal.SIGINT``), as ros2cli does.

The verbs live by family: ``topic_graph`` (list, info, type, find), ``topic_echo``,
``topic_pub`` and ``topic_rates`` (hz, bw, delay); this module assembles the parser.
"""

from __future__ import annotations

import argparse

from kin_ros.commands import topic_echo, topic_graph, topic_pub, topic_rates

__all__ = ['add_topic_parser']


def add_topic_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros topic ...`` (ros2cli's ``ros2 topic`` verbs and flags)."""
    topic = sub.add_parser('topic', help='list, inspect, echo, measure and publish topics '
                                         '(ros2 topic)')
    verbs = topic.add_subparsers(dest='verb', required=True, metavar='VERB')
    for add in (topic_graph.add_list_parser, topic_graph.add_type_parser,
                topic_graph.add_find_parser, topic_rates.add_delay_parser,
                topic_graph.add_info_parser, topic_echo.add_echo_parser,
                topic_rates.add_hz_parser, topic_rates.add_bw_parser,
                topic_pub.add_pub_parser):
        add(verbs)
