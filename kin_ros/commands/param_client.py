"""Calls of a node's parameter services for ``kin_ros param``, with ros2cli's timeouts.

``find_node`` looks ``NODE`` up on the graph (the daemon's unless ``--no-daemon``), waiting
``--timeout``; ``ParamClient`` calls its ``list_parameters``, ``get_parameters``,
``describe_parameters`` and ``set_parameters`` within ``--service-timeout``, sending a request
again when no answer came; ``DirectParams`` makes the command's own node on first use.
``add_node_arguments`` declares the flags all of these read.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from kin_ros.commands.arguments import bounded_positive
from kin_ros.commands.common import CommandError, absolute_node_name, close_names
from kin_ros.commands.graph_view import add_daemon_argument

__all__ = ['SERVICE_TIMEOUT', 'DISCOVERY_WAIT', 'RESEND_S', 'ParamClient', 'DirectParams',
           'find_node', 'add_node_arguments']

#: ``--service-timeout``'s default (s).
SERVICE_TIMEOUT = 5.0
#: How long a command's node may take to discover a service of a node on the graph (s).
DISCOVERY_WAIT = 5.0

#: Seconds before a parameter request without an answer is sent again (the requests are
#: idempotent: a get reads, a set sets the same value again).
RESEND_S = 2.0


class ParamClient:
    """Calls of one node's parameter services from a ``CliNode``, with timeouts."""

    def __init__(self, cli: Any, node: str, timeout: float):
        self.cli, self.node, self.timeout = cli, node, timeout
        self._clients: dict[str, Any] = {}

    def call(self, srv_type: Any, service: str, request: Any) -> Any:
        name = f'{self.node}/{service}'
        client = self._clients.get(service)
        if client is None:
            client = self._clients[service] = self.cli.node.create_client(srv_type, name)
        # The node was found (maybe in the daemon's graph): this command's own node needs its
        # own discovery of the service first, which --service-timeout does not bound.
        wait = max(self.timeout, DISCOVERY_WAIT)
        if not self.cli.spin_until(client.service_is_ready, wait):
            raise CommandError(f"node '{self.node}' does not offer {name} (waited "
                               f'{wait:g} s): it may not have parameter services')
        deadline = time.monotonic() + self.timeout
        while True:
            # A server that has not yet matched this new client's response reader drops its
            # answer (Fast DDS: "failed to send response (timeout)"): ask again.
            future = client.call_async(request)
            if self.cli.spin_future(future, min(RESEND_S, max(0.0, deadline - time.monotonic()))):
                break
            client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                raise CommandError(f"node '{self.node}' did not answer {name} within "
                                   f'{self.timeout:g} s (is it busy or blocked?)')
        if future.exception() is not None:
            raise CommandError(f'calling {name} failed: {future.exception()}')
        return future.result()

    def list(self, prefixes: list[str] | None = None) -> list[str]:
        from rcl_interfaces.srv import ListParameters
        request = ListParameters.Request(prefixes=list(prefixes or []), depth=0)
        return sorted(self.call(ListParameters, 'list_parameters', request).result.names)

    def get(self, names: list[str]) -> list[Any]:
        from rcl_interfaces.srv import GetParameters
        return list(self.call(GetParameters, 'get_parameters',
                              GetParameters.Request(names=names)).values)

    def describe(self, names: list[str]) -> list[Any]:
        from rcl_interfaces.srv import DescribeParameters
        return list(self.call(DescribeParameters, 'describe_parameters',
                              DescribeParameters.Request(names=names)).descriptors)

    def set(self, parameters: list[Any]) -> list[Any]:
        from rcl_interfaces.srv import SetParameters
        return list(self.call(SetParameters, 'set_parameters',
                              SetParameters.Request(parameters=parameters)).results)


def find_node(ns: argparse.Namespace) -> str:
    """Return the absolute name of ``NODE`` on the graph (waiting ``--timeout``), else error."""
    from kin_ros.commands.graph_view import graph_with
    full = absolute_node_name(ns.node_name)
    hidden = getattr(ns, 'include_hidden_nodes', False)
    g = graph_with(ns, lambda g: full in g.node_names(hidden), wait=ns.timeout)
    names = g.node_names(hidden)
    if full not in names:
        close = close_names(full, names)
        raise CommandError(f"Node not found: '{full}'"
                           + (f" (did you mean {', '.join(close)}?)" if close else ''))
    return full


class DirectParams:
    """A ``CliNode`` made when a verb first calls a service (``with DirectParams(ns) as d:``)."""

    def __init__(self, ns: argparse.Namespace):
        self.ns = ns
        self.cli: Any = None

    def params(self, node: str) -> ParamClient:
        if self.cli is None:
            from kin_ros.commands.graph import CliNode
            self.cli = CliNode(self.ns)
        return ParamClient(self.cli, node, self.ns.service_timeout)

    def __enter__(self) -> 'DirectParams':
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.cli is not None:
            self.cli.close()


#: ``--timeout`` and ``--service-timeout``: seconds, at most a day.
_SECONDS = bounded_positive('timeout', maximum=24 * 3600.0)


def add_node_arguments(p: argparse.ArgumentParser, optional: bool = False,
                       timeout: float = 5.0) -> None:
    """Add ``NODE``, ``--include-hidden-nodes``, the two timeouts and ``--no-daemon``."""
    p.add_argument('node_name', nargs='?' if optional else None, help='Name of the ROS node')
    p.add_argument('--include-hidden-nodes', action='store_true',
                   help='Consider hidden nodes as well')
    p.add_argument('--timeout', metavar='S', type=_SECONDS, default=timeout,
                   help=f'Wait S seconds for the node to appear (default: {timeout:g})')
    p.add_argument('--service-timeout', metavar='S', type=_SECONDS, default=SERVICE_TIMEOUT,
                   help='Wait S seconds for each parameter service call (default: 5)')
    add_daemon_argument(p)
