"""The rclpy side shared by the ``kin_ros topic|node|param`` commands.

``CliNode`` is ros2cli's ``DirectNode`` without a daemon: a hidden node (``_kin_ros_cli_<pid>``)
in a context of its own, spun by the command's thread, that first waits for discovery: for
``--spin-time`` seconds and then until the graph stops changing (at most a few seconds more),
or, when the command names a topic or node, until that one appears. QoS options are
ros2cli's ``--qos-*``.
"""

from __future__ import annotations

import argparse
import copy
import os
import time
from typing import Any, Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPresetProfiles,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rclpy.validate_full_topic_name import validate_full_topic_name

from kin_ros.commands.common import CommandError, absolute_node_name, unknown
from kin_ros.interfaces.qos import adapt_to_offers
from kin_ros.ros.rclpy_internals import drain

__all__ = ['CliNode', 'Drain', 'received_ns', 'qos_from_args', 'adapt_qos', 'DEFAULT_SPIN_TIME',
           'GRAPH_TIMEOUT']

#: ros2cli's ``--spin-time`` default (seconds of discovery before a list is printed).
DEFAULT_SPIN_TIME = 0.5
#: How long a command waits for a named topic or node to appear before it gives up (s).
GRAPH_TIMEOUT = 5.0
#: The graph counts as settled when it has not changed for this long (s).
SETTLE_TIME = 0.5
#: Without a daemon, discovery of the other participants takes about half a second on this
#: machine (more under load): a list waits at least this long from start-up (s).
MIN_DISCOVERY = 1.0


class CliNode:
    """A hidden command-line node in its own context; ``with CliNode(args) as cli: ...``."""

    def __init__(self, args: argparse.Namespace | None = None, *, name: str | None = None):
        self.spin_time = float(getattr(args, 'spin_time', DEFAULT_SPIN_TIME) or 0.0)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node: Node = rclpy.create_node(
                name or f'_kin_ros_cli_{os.getpid()}', context=self.context,
                start_parameter_services=False, enable_rosout=False)
        except Exception:
            rclpy.try_shutdown(context=self.context)
            raise
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._started = time.monotonic()

    def __enter__(self) -> 'CliNode':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)

    # Spinning.
    def spin_once(self, timeout: float = 0.1) -> None:
        """Run at most one callback, waiting up to ``timeout`` seconds."""
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, done: Callable[[], bool], timeout: float | None) -> bool:
        """Spin until ``done()`` or ``timeout`` seconds (None: forever); return ``done()``."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not done():
            if not self.context.ok():
                return done()
            left = 0.1 if deadline is None else min(0.1, deadline - time.monotonic())
            if left <= 0:
                return done()
            self.spin_once(left)
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds``."""
        self.spin_until(lambda: False, seconds)

    def spin_future(self, future: Any, timeout: float | None) -> bool:
        """Spin until ``future`` is done or ``timeout`` seconds pass; return whether done."""
        return self.spin_until(future.done, timeout)

    # Discovery.
    def _snapshot(self) -> tuple:
        n = self.node
        return (tuple(sorted(n.get_node_names_and_namespaces())),
                tuple(sorted((t, tuple(ts)) for t, ts in n.get_topic_names_and_types())),
                tuple(sorted((t, tuple(ts)) for t, ts in n.get_service_names_and_types())))

    def settle(self, limit: float = 3.0) -> bool:
        """Spin until discovery looks done; return False if the graph was still changing.

        That is at least ``--spin-time`` (and ``MIN_DISCOVERY``) from start-up, and until
        another node has been seen and the graph has not changed for ``SETTLE_TIME``, or for
        as long as that first other node took to appear if longer (a loaded machine discovers
        slowly), and every node seen shows its endpoints; at most ``limit`` seconds after the
        minimum (an empty graph waits it all).
        """
        wait = max(self.spin_time, MIN_DISCOVERY)
        deadline = self._started + wait + limit
        last = self._snapshot()
        stable_since = time.monotonic()
        first_seen = 0.0 if len(last[0]) > 1 else None
        while time.monotonic() < deadline:
            now_t = time.monotonic()
            if first_seen is not None and now_t - self._started >= wait:
                quiet = min(2.0, max(SETTLE_TIME, first_seen))
                if now_t - stable_since >= quiet and self._endpoints_known():
                    return True
            self.spin_for(0.05)
            now = self._snapshot()
            if now != last:
                last, stable_since = now, time.monotonic()
                if first_seen is None and len(now[0]) > 1:
                    first_seen = stable_since - self._started
        return self._endpoints_known() and time.monotonic() - stable_since >= SETTLE_TIME

    def _endpoints_known(self) -> bool:
        return endpoints_known(self.node) and names_known(self.node)

    def _settle_more(self, extra: float = 2.0) -> None:
        """Settle, with at least ``extra`` seconds more from now for the rest of the graph."""
        self.settle(limit=time.monotonic() - self._started + extra)

    def wait_for(self, present: Callable[[], bool], timeout: float = GRAPH_TIMEOUT) -> bool:
        """Spin until ``present()`` (something named appeared) or ``timeout``; return it."""
        return self.spin_until(present, timeout)

    # Names.
    def expand_topic(self, topic: str) -> str:
        """Return the absolute name of ``topic`` (relative names are in ``/``)."""
        try:
            name = expand_topic_name(topic, self.node.get_name(), self.node.get_namespace())
            validate_full_topic_name(name)
        except Exception as err:  # noqa: BLE001 - rclpy raises several types for bad names
            raise CommandError(f"Invalid topic name '{topic}': {err}") from None
        return name

    def topic_types(self, include_hidden: bool = True) -> dict[str, list[str]]:
        """Return every topic on the graph and its types."""
        return {t: list(ts) for t, ts in self.node.get_topic_names_and_types()
                if include_hidden or not topic_or_service_is_hidden(t)}

    def node_names(self, include_hidden: bool = False) -> list[str]:
        """Return the full names (``/ns/name``) of the nodes on the graph, sorted."""
        names = []
        for name, ns in self.node.get_node_names_and_namespaces():
            if not name or (not include_hidden and name.startswith('_')):
                continue
            names.append(ns + ('' if ns.endswith('/') else '/') + name)
        return sorted(names)

    def require_topic(self, topic: str, wait: float = GRAPH_TIMEOUT) -> tuple[str, list[str]]:
        """Return ``(absolute name, types)`` of a topic on the graph, waiting up to ``wait``.

        An unknown topic is a ``CommandError`` naming the close topics that exist.
        """
        name = self.expand_topic(topic)
        if not self.wait_for(lambda: name in self.topic_types(), wait):
            self._settle_more()   # name the close topics of a fully discovered graph
            if name not in self.topic_types():
                raise unknown('topic', name, self.topic_types(include_hidden=False))
        return name, self.topic_types()[name]

    def require_node(self, node_name: str, wait: float = GRAPH_TIMEOUT,
                     include_hidden: bool = True) -> str:
        """Return the absolute name of a node on the graph (waiting up to ``wait`` for it)."""
        full = absolute_node_name(node_name)
        if not self.wait_for(lambda: full in self.node_names(include_hidden), wait):
            self._settle_more()
            if full not in self.node_names(include_hidden):
                raise unknown('node', full, self.node_names())
        return full


class Drain:
    """A subscription callback that also handles every message queued behind the first.

    rclpy's executor costs far more per message than taking one (about 5 ms against 0.4 ms on
    a loaded machine here), so a command that waits for the executor once per message falls
    behind at 1 kHz. ``Drain(fn)`` runs ``fn(msg, info)`` for the message the executor took,
    then takes the ones already queued itself, in order (at most ``limit`` per wake-up).
    ``info`` is rclpy's message info (``source_timestamp``, ``received_timestamp``, ...).
    A take that fails while the node's context is up raises.
    """

    def __init__(self, fn: Callable[[Any, Any], None], limit: int = 1000):
        self.fn = fn
        self.limit = limit
        self.subscription: Any = None
        self.context: Any = None

    def __call__(self, msg: Any, info: Any) -> None:
        self.fn(msg, info)
        sub = self.subscription
        if sub is None:
            return
        drain(sub, self.fn, self.limit, context=self.context)

    def subscribe(self, node: Node, msg_type: Any, topic: str, qos: QoSProfile,
                  **kwargs: Any) -> Any:
        """Create the subscription on ``node`` with this callback; return it."""
        self.context = node.context
        self.subscription = node.create_subscription(msg_type, topic, self, qos, **kwargs)
        return self.subscription


def received_ns(info: Any, fallback: Callable[[], int]) -> int:
    """Return the middleware's receive time of a message (ns), or ``fallback()`` without one."""
    stamp = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
    return int(stamp) if stamp else fallback()


# --- QoS ---------------------------------------------------------------------------------------

def _explicit(args: argparse.Namespace) -> bool:
    return any(getattr(args, k, None) is not None
               for k in ('qos_depth', 'qos_history', 'qos_reliability', 'qos_durability'))


def qos_from_args(args: argparse.Namespace) -> QoSProfile:
    """Return the preset ``--qos-profile`` with the explicit ``--qos-*`` settings applied."""
    # The presets are shared objects: change a copy.
    profile = copy.copy(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    if args.qos_history is not None:
        profile.history = HistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_reliability is not None:
        profile.reliability = ReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability is not None:
        profile.durability = DurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_depth is not None:
        if args.qos_depth < 0:
            raise CommandError(f'--qos-depth must be >= 0, got {args.qos_depth}')
        profile.depth = args.qos_depth
    return profile


def adapt_qos(cli: CliNode, topic: str, args: argparse.Namespace) -> QoSProfile:
    """Return the subscription QoS of ``ros2 topic echo``.

    With explicit ``--qos-*`` settings, those. Otherwise the profile, made reliable if every
    publisher offers reliable and transient-local if every publisher is, so that it matches
    all of them and receives latched messages (ros2cli's QoS auto-detection).
    """
    profile = qos_from_args(args)
    if _explicit(args):
        return profile
    return adapt_to_offers(cli.node.get_publishers_info_by_topic(topic), profile) or profile


def endpoints_known(node: Node) -> bool:
    """Whether every other node's endpoints have been discovered too.

    A node's name arrives before its publishers and subscriptions (separate discovery
    traffic); every rclpy node publishes ``/parameter_events``, so a node that shows no
    publisher yet is one whose endpoints are still on their way.
    """
    own = (node.get_name(), node.get_namespace())
    for name, namespace in node.get_node_names_and_namespaces():
        if (name, namespace) == own:
            continue
        try:
            if not node.get_publisher_names_and_types_by_node(name, namespace):
                return False
        except Exception:  # noqa: BLE001 - the node left between the two calls
            continue
    return True


def names_known(node: Node) -> bool:
    """Whether every endpoint's node has its name (rmw: ``_NODE_NAME_UNKNOWN_`` before)."""
    for topic, _ in node.get_topic_names_and_types():
        try:
            infos = node.get_publishers_info_by_topic(topic) + \
                node.get_subscriptions_info_by_topic(topic)
        except Exception:  # noqa: BLE001 - the topic went away meanwhile
            continue
        if any(i.node_name == '_NODE_NAME_UNKNOWN_' for i in infos):
            return False
    return True


# --- the whole graph at once (the daemon's answer, or a settled CliNode's) ---------------------

def graph_dict(node: Node, complete: bool, exclude_own: bool = False) -> dict[str, Any]:
    """Return the graph ``node`` sees: nodes with their endpoints, topics, services, counts.

    With ``exclude_own`` the node itself is left out (its name and its endpoints in the counts).
    Names and types are lists, so the dict travels over XML-RPC as it is.
    """
    from rclpy.action import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )
    n = node
    own = (n.get_name(), n.get_namespace())
    topics = [[t, list(ts)] for t, ts in n.get_topic_names_and_types()]
    nodes = []
    own_pubs: set[str] = set()
    own_subs: set[str] = set()
    for name, namespace in n.get_node_names_and_namespaces():
        try:
            entry = {
                'name': name, 'namespace': namespace,
                'publishers': n.get_publisher_names_and_types_by_node(name, namespace),
                'subscribers': n.get_subscriber_names_and_types_by_node(name, namespace),
                'services': n.get_service_names_and_types_by_node(name, namespace),
                'clients': n.get_client_names_and_types_by_node(name, namespace),
                'action_servers': get_action_server_names_and_types_by_node(n, name, namespace),
                'action_clients': get_action_client_names_and_types_by_node(n, name, namespace),
            }
        except Exception:  # noqa: BLE001 - the node left meanwhile
            continue
        if exclude_own and (name, namespace) == own:
            own_pubs = {t for t, _ in entry['publishers']}
            own_subs = {t for t, _ in entry['subscribers']}
            continue
        nodes.append({k: v if isinstance(v, str) else [[a, list(b)] for a, b in v]
                      for k, v in entry.items()})
    return {
        'nodes': nodes,
        'topics': topics,
        'services': [[s, list(ts)] for s, ts in n.get_service_names_and_types()],
        'publisher_counts': {t: n.count_publishers(t) - (t in own_pubs) for t, _ in topics},
        'subscriber_counts': {t: n.count_subscribers(t) - (t in own_subs) for t, _ in topics},
        'complete': complete,
    }
