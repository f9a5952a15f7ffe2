"""``kin_ros topic list|info|type|find``: ros2cli's graph verbs of ``ros2 topic``.

``list``, ``info``, ``type`` and ``find`` answer from the graph daemon's graph (unless
``--no-daemon``); ``info -v`` discovers the endpoints itself and prints each one's node, GUID and
QoS as ros2cli does.
"""

from __future__ import annotations

import argparse
from typing import Any

from kin_ros.commands.common import absolute_node_name, unknown, write_out

__all__ = ['cmd_list', 'cmd_info', 'cmd_type', 'cmd_find']


def cmd_list(ns: argparse.Namespace) -> int:
    """Print the topics (``-t`` with types, ``-c`` their number, ``-v`` by endpoint)."""
    from kin_ros.commands.graph_view import graph_snapshot
    g = graph_snapshot(ns)
    topics = sorted(g.topic_types(include_hidden=ns.include_hidden_topics).items())
    if ns.count_topics:
        print(len(topics))
        return 0
    if ns.verbose:
        if topics:   # ros2cli prints each block followed by an empty line
            for pub in (True, False):
                kind = 'publisher' if pub else 'subscriber'
                write_out(('Published' if pub else 'Subscribed') + ' topics:\n')
                for name, types in topics:
                    n = g.count_publishers(name) if pub else g.count_subscribers(name)
                    if n:
                        write_out(f" * {name} [{', '.join(types)}] {n} "
                                  f"{kind}{'s' if n > 1 else ''}\n")
                write_out('\n')
        return 0
    for name, types in topics:
        print(name + (f" [{', '.join(types)}]" if ns.show_types else ''))
    return 0


def _type_name(types: list[str]) -> str:
    return types[0] if len(types) == 1 else str(types)


def cmd_info(ns: argparse.Namespace) -> int:
    """Print a topic's type and endpoint counts (``-v``: every endpoint's details)."""
    if ns.verbose:
        return _info_verbose(ns)
    from kin_ros.commands.graph_view import graph_with
    name = absolute_node_name(ns.topic_name.rstrip('/') or '/')
    g = graph_with(ns, lambda g: name in g.topic_types())
    types = g.topic_types().get(name)
    if types is None:
        raise unknown('topic', name, g.topic_types(include_hidden=False))
    write_out(f'Type: {_type_name(types)}\n')
    write_out(f'Publisher count: {g.count_publishers(name)}\n')
    write_out(f'Subscription count: {g.count_subscribers(name)}\n')
    return 0


def _info_verbose(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph import CliNode
    with CliNode(ns) as cli:
        name, types = cli.require_topic(ns.topic_name)
        cli.settle(limit=1.0)   # let every endpoint of the topic be discovered
        # an endpoint can arrive before its node's name: wait for the names
        cli.wait_for(lambda: _node_names_known(cli.node, name), 3.0)
        write_out(f'Type: {_type_name(types)}\n\n')
        write_out(f'Publisher count: {cli.node.count_publishers(name)}\n\n')
        for info in cli.node.get_publishers_info_by_topic(name):
            write_out(f'{info}\n\n')
        write_out(f'Subscription count: {cli.node.count_subscribers(name)}\n\n')
        for info in cli.node.get_subscriptions_info_by_topic(name):
            write_out(f'{info}\n\n')
    return 0


def cmd_type(ns: argparse.Namespace) -> int:
    """Print a topic's type."""
    from kin_ros.commands.graph_view import graph_snapshot, print_types
    return print_types(graph_snapshot(ns).topic_types(ns.include_hidden_topics), ns.topic_name)


def cmd_find(ns: argparse.Namespace) -> int:
    """Print the topics of a type."""
    from kin_ros.commands.graph_view import graph_snapshot, print_found
    return print_found(graph_snapshot(ns).topic_types(ns.include_hidden_topics), ns.topic_type,
                       ns.count_topics)


def _node_names_known(node: Any, topic: str) -> bool:
    """Whether every endpoint of ``topic`` has its node's name (rmw says unknown before)."""
    infos = node.get_publishers_info_by_topic(topic) + node.get_subscriptions_info_by_topic(topic)
    return all(info.node_name != '_NODE_NAME_UNKNOWN_' for info in infos)
