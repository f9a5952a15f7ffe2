"""``kin_ros node list|info``: ros2cli's ``ros2 node`` on a pip-only ROS.

``list`` prints the full names of the nodes on the graph, sorted (``-a`` with hidden ones,
``-c`` the count); ``info NODE`` its subscribers, publishers, service servers and clients and
action servers and clients with their types, in ``ros2 node info``'s layout.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ['add_node_parser']

DUPLICATE_WARNING = ('WARNING: Be aware that there are nodes in the graph that share an exact '
                     'name, which can have unintended side effects.')


def _cmd_list(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph import CliNode
    with CliNode(ns) as cli:
        cli.settle()
        names = cli.node_names(include_hidden=ns.all)
    if ns.count_nodes:
        print(len(names))
    else:
        for name in names:
            print(name)
    if len(set(names)) != len(names):
        print(DUPLICATE_WARNING, file=sys.stderr)
    return 0


def _section(title: str, names_and_types: list, include_hidden: bool) -> None:
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    print(f'  {title}:')
    rows = [f'    {name}: {", ".join(types)}' for name, types in names_and_types
            if include_hidden or not topic_or_service_is_hidden(name)]
    print(*rows, sep='\n')


def _cmd_info(ns: argparse.Namespace) -> int:
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    from kin_ros.commands.common import split_node_name
    from kin_ros.commands.graph import CliNode
    with CliNode(ns) as cli:
        full = cli.require_node(ns.node_name, include_hidden=True)
        cli.settle(limit=1.0)
        count = cli.node_names(include_hidden=True).count(full)
        if count > 1:
            print(f'There are {count} nodes in the graph with the exact name "{full}". You are '
                  'seeing information about only one of them.', file=sys.stderr)
        namespace, name = split_node_name(full)
        n = cli.node
        hidden = ns.include_hidden
        print(full)
        _section('Subscribers', n.get_subscriber_names_and_types_by_node(name, namespace),
                 hidden)
        _section('Publishers', n.get_publisher_names_and_types_by_node(name, namespace), hidden)
        _section('Service Servers', n.get_service_names_and_types_by_node(name, namespace),
                 hidden)
        _section('Service Clients', n.get_client_names_and_types_by_node(name, namespace),
                 hidden)
        _section('Action Servers', get_action_server_names_and_types_by_node(n, name, namespace),
                 hidden)
        _section('Action Clients', get_action_client_names_and_types_by_node(n, name, namespace),
                 hidden)
    return 0


def add_node_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros node list|info`` (ros2cli's ``ros2 node``)."""
    node = sub.add_parser('node', help='list the nodes and show what one offers (ros2 node)')
    verbs = node.add_subparsers(dest='verb', required=True, metavar='VERB')
    p = verbs.add_parser('list', help='Output a list of available nodes')
    p.add_argument('-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    p.add_argument('-c', '--count-nodes', action='store_true',
                   help='Only display the number of nodes discovered')
    p.add_argument('--spin-time', type=float, default=0.5, metavar='S',
                   help='Spin time in seconds to wait for discovery (default: 0.5)')
    p.set_defaults(handler=_cmd_list)
    p = verbs.add_parser('info', help='Output information about a node')
    p.add_argument('node_name', help='Fully qualified node name to request information of')
    p.add_argument('--include-hidden', action='store_true',
                   help='Display hidden topics, services, and actions as well')
    p.add_argument('--spin-time', type=float, default=0.5, metavar='S',
                   help='Spin time in seconds to wait for discovery (default: 0.5)')
    p.set_defaults(handler=_cmd_info)
