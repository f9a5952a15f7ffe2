"""``kin_ros topic list|info|echo|hz|bw|pub``: ros2cli's ``ros2 topic`` on a pip-only ROS.

Same verbs, flags and output as ``ros2 topic`` in Jazzy: ``echo`` prints each message as YAML
followed by ``---`` (``--csv``, ``--field a.b``, ``--once``, ``--qos-*``), ``hz`` prints
``average rate: ...`` about once a second, ``bw`` the bandwidth from the serialized sizes,
``pub`` publishes a message given as YAML (``"{linear: {x: 0.2}}"``) at ``-r`` Hz, ``--once``
or ``-t`` times. Message types are found from the graph. Errors are one line on stderr and
exit status 1; Ctrl-C ends a command with status 2 (``signal.SIGINT``), as ros2cli does.

This module is the parser (ros2cli's verbs, flags and help texts); the verbs run in their
families' modules: ``topic_graph`` (list, info, type, find), ``topic_echo``, ``topic_pub`` and
``topic_rates`` (hz, bw, delay).
"""

from __future__ import annotations

import argparse

from kin_ros.commands import topic_echo, topic_graph, topic_pub, topic_rates
from kin_ros.commands.arguments import (
    add_spin_time_argument,
    add_window_argument,
    bounded_positive,
    positive_float,
    unsigned_int,
)
from kin_ros.commands.common import add_qos_arguments
from kin_ros.commands.graph_view import add_daemon_argument

__all__ = ['add_topic_parser', 'MIN_RATE', 'MAX_RATE']

#: The rates ``pub -r`` accepts (Hz): a period of at most about 17 minutes, at least 1 us.
MIN_RATE = 1e-3
MAX_RATE = 1e6


def add_topic_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros topic ...`` (ros2cli's ``ros2 topic`` verbs and flags)."""
    topic = sub.add_parser('topic', help='list, inspect, echo, measure and publish topics '
                                         '(ros2 topic)')
    verbs = topic.add_subparsers(dest='verb', required=True, metavar='VERB')

    p = verbs.add_parser('list', help='Output a list of available topics')
    p.add_argument('-t', '--show-types', action='store_true',
                   help='Additionally show the topic type')
    p.add_argument('-c', '--count-topics', action='store_true',
                   help='Only display the number of topics discovered')
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='Consider hidden topics as well')
    p.add_argument('-v', '--verbose', action='store_true',
                   help='List full details about each topic')
    add_daemon_argument(p)
    p.set_defaults(handler=topic_graph.cmd_list)

    p = verbs.add_parser('type', help="Print a topic's type")
    p.add_argument('topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='Consider hidden topics as well')
    add_daemon_argument(p)
    p.set_defaults(handler=topic_graph.cmd_type)

    p = verbs.add_parser('find', help='Output a list of available topics of a given type')
    p.add_argument('topic_type',
                   help="Name of the ROS topic type to filter for (e.g. 'std_msgs/msg/String')")
    p.add_argument('-c', '--count-topics', action='store_true',
                   help='Only display the number of topics discovered')
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='Consider hidden topics as well')
    add_daemon_argument(p)
    p.set_defaults(handler=topic_graph.cmd_find)

    p = verbs.add_parser('delay', help='Display delay of topic from timestamp in header')
    p.add_argument('topic', help='Topic name to calculate the delay for')
    add_window_argument(p, 10000)
    add_spin_time_argument(p)
    p.set_defaults(handler=topic_rates.cmd_delay)

    p = verbs.add_parser('info', help='Print information about a topic')
    p.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument('-v', '--verbose', action='store_true',
                   help='Print detailed information like the node name, node namespace, '
                        'topic type, GUID and QoS profile of the publishers and subscribers')
    add_daemon_argument(p)
    p.set_defaults(handler=topic_graph.cmd_info)

    p = verbs.add_parser('echo', help='Output messages from a topic')
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument('message_type', nargs='?',
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String'); default: the "
                        "topic's type on the graph")
    add_qos_arguments(p, 'subscribe', 'sensor_data')
    p.add_argument('--csv', action='store_true',
                   help='Output all recursive fields separated by commas (e.g. for plotting)')
    p.add_argument('--field', type=str, default=None,
                   help="Echo a selected field of a message. Use '.' to select sub-fields, "
                        "e.g. 'kin_ros topic echo /odom --field pose.pose.position'")
    p.add_argument('--full-length', '-f', action='store_true',
                   help='Output all elements for arrays, bytes, and strings longer than '
                        '--truncate-length')
    p.add_argument('--truncate-length', '-l', type=unsigned_int, default=None,
                   help='The length to truncate arrays, bytes, and strings to (default: 128)')
    p.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    p.add_argument('--no-str', action='store_true',
                   help="Don't print string fields of messages")
    p.add_argument('--flow-style', action='store_true',
                   help='Print collections in the flow style (not available with --csv)')
    p.add_argument('--no-lost-messages', action='store_true',
                   help="Don't report when a message is lost")
    p.add_argument('--raw', action='store_true', help='Echo the raw binary representation')
    p.add_argument('--filter', dest='filter_expr',
                   help='Python expression to filter the messages that are printed; it can use '
                        'Python builtins and m (the message)')
    p.add_argument('--once', action='store_true',
                   help='Print the first message received and then exit')
    p.add_argument('--timeout', metavar='N', type=positive_float, default=None,
                   help='Stop after N seconds (exit status 1 if no message came)')
    p.add_argument('--include-message-info', '-i', action='store_true',
                   help='Show the associated message info')
    add_spin_time_argument(p)
    p.set_defaults(handler=topic_echo.cmd_echo)

    p = verbs.add_parser('hz', help='Print the average publishing rate to screen')
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    add_window_argument(p, 10000, dest='window_size')
    p.add_argument('--filter', dest='filter_expr', default=None, metavar='EXPR',
                   help='only measure messages matching the specified Python expression')
    p.add_argument('--wall-time', dest='use_wtime', action='store_true',
                   help='calculate the rate with wall time (the default is ROS time)')
    add_spin_time_argument(p)
    p.set_defaults(handler=topic_rates.cmd_hz)

    p = verbs.add_parser('bw', help='Display the bandwidth used by a topic')
    p.add_argument('topic', help='Topic name to monitor for bandwidth utilization')
    add_window_argument(p, 100, maximum=True)
    add_spin_time_argument(p)
    p.set_defaults(handler=topic_rates.cmd_bw)

    p = verbs.add_parser('pub', help='Publish a message to a topic')
    p.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument('values', nargs='?', default='{}',
                   help="Values to fill the message with in YAML format (e.g. 'data: Hello "
                        "World'), otherwise the message is published with default values")
    p.add_argument('-r', '--rate', metavar='N', type=bounded_positive('rate', MIN_RATE, MAX_RATE),
                   default=1.0,
                   help=f'Publishing rate in Hz (default: 1; {MIN_RATE:g} to {MAX_RATE:g})')
    p.add_argument('-p', '--print', metavar='N', type=int, default=1,
                   help='Only print every N-th published message (default: 1)')
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument('-t', '--times', type=unsigned_int, default=0,
                       help='Publish this number of times and then exit')
    p.add_argument('-w', '--wait-matching-subscriptions', type=unsigned_int, default=None,
                   help='Wait until finding the specified number of matching subscriptions. '
                        'Defaults to 1 when using "-1"/"--once"/"--times", otherwise to 0.')
    p.add_argument('--keep-alive', metavar='N', type=positive_float, default=0.1,
                   help='Keep publishing node alive for N seconds after the last msg '
                        '(default: 0.1)')
    p.add_argument('--max-wait-time-secs', metavar='S', type=positive_float, default=None,
                   help='Maximum wait time in seconds for --wait-matching-subscriptions; '
                        'by default, wait forever')
    p.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(p, 'publish', 'default')
    add_spin_time_argument(p)
    p.set_defaults(handler=topic_pub.cmd_pub)
