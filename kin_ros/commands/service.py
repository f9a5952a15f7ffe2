"""``kin_ros service list|type|find|call``: ros2cli's ``ros2 service``.

``list``, ``type`` and ``find`` answer from the graph (the daemon's, unless ``--no-daemon``);
``call SERVICE TYPE [YAML]`` fills the request from YAML as ``topic pub`` does (one-line errors
naming the field), waits for the server, prints ``requester: making request: ...`` and
``response:`` with the answer, once or at ``-r`` Hz.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from typing import Any

from kin_ros.commands.arguments import bounded_positive
from kin_ros.commands.common import CommandError, close_names
from kin_ros.commands.graph_view import add_daemon_argument

__all__ = ['add_service_parser', 'service_class']

#: ``call -r`` accepts these rates (Hz), as ``topic pub -r``.
MIN_RATE = 1e-3
MAX_RATE = 1e3


def service_class(type_name: str) -> Any:
    """Return the installed service class of ``pkg/srv/Name`` (or ``pkg/Name``)."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'srv', parts[1]]
    if len(parts) != 3 or parts[1] != 'srv' or not all(p.isidentifier() for p in parts) \
            or parts[0] in sys.stdlib_module_names:
        raise CommandError(f"The passed service type is invalid: '{type_name}' (expected "
                           'pkg/srv/Name, e.g. std_srvs/srv/Trigger)')
    try:
        module = importlib.import_module(f'{parts[0]}.srv')
    except ImportError:
        raise CommandError(f"The passed service type is invalid: no Python package "
                           f"'{parts[0]}' with services") from None
    cls = getattr(module, parts[2], None)
    if cls is None:
        names = [n for n in dir(module) if hasattr(getattr(module, n), 'Request')]
        close = close_names(parts[2], names)
        raise CommandError(f"The passed service type is invalid: {parts[0]} has no service "
                           f"'{parts[2]}'" + (f" (did you mean {', '.join(close)}?)"
                                              if close else ''))
    if not (hasattr(cls, 'Request') and hasattr(cls, 'Response')):
        raise CommandError(f"The passed type is not a service: '{type_name}'")
    return cls


def _services(ns: argparse.Namespace) -> dict[str, list[str]]:
    from kin_ros.commands.graph_view import graph_snapshot
    return graph_snapshot(ns).service_types(include_hidden=ns.include_hidden_services)


def _cmd_list(ns: argparse.Namespace) -> int:
    services = sorted(_services(ns).items())
    if ns.count_services:
        print(len(services))
        return 0
    for name, types in services:
        print(name + (f" [{', '.join(types)}]" if ns.show_types else ''))
    return 0


def _cmd_type(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph_view import print_types
    return print_types(_services(ns), ns.service_name)


def _cmd_find(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph_view import print_found
    return print_found(_services(ns), ns.service_type, ns.count_services)


def _cmd_call(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph import CliNode
    from kin_ros.interfaces import message_from_yaml
    srv = service_class(ns.service_type)
    values = sys.stdin.read(4 << 20) if ns.stdin else ns.values
    request, _ = message_from_yaml(srv.Request, values)
    period = 1.0 / ns.rate if ns.rate else None
    with CliNode(ns) as cli:
        name = cli.expand_topic(ns.service_name)
        client = cli.node.create_client(srv, name)
        if not client.service_is_ready():
            print('waiting for service to become available...', flush=True)
            cli.spin_until(client.service_is_ready, None)
        while cli.context.ok():
            print(f'requester: making request: {request!r}\n', flush=True)
            started = time.monotonic()
            future = client.call_async(request)
            cli.spin_future(future, None)
            if future.exception() is not None:
                raise CommandError(f'Exception while calling service: {future.exception()!r}')
            print(f'response:\n{future.result()!r}\n', flush=True)
            if period is None:
                break
            cli.spin_for(max(0.0, started + period - time.monotonic()))
    return 0


def add_service_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros service ...`` (ros2cli's ``ros2 service``)."""
    service = sub.add_parser('service', help='list, find and call services (ros2 service)')
    verbs = service.add_subparsers(dest='verb', required=True, metavar='VERB')

    def graph_verb(name: str, text: str, handler: Any, count: bool) -> argparse.ArgumentParser:
        p = verbs.add_parser(name, help=text)
        if count:
            p.add_argument('-c', '--count-services', action='store_true',
                           help='Only display the number of services discovered')
        p.add_argument('--include-hidden-services', action='store_true',
                       help='Consider hidden services as well')
        add_daemon_argument(p)
        p.set_defaults(handler=handler)
        return p
    p = graph_verb('list', 'Output a list of available services', _cmd_list, True)
    p.add_argument('-t', '--show-types', action='store_true',
                   help='Additionally show the service type')
    p = graph_verb('type', "Output a service's type", _cmd_type, False)
    p.add_argument('service_name',
                   help="Name of the ROS service to get type (e.g. '/talker/list_parameters')")
    p = graph_verb('find', 'Output a list of available services of a given type', _cmd_find,
                   True)
    p.add_argument('service_type', help='Name of the ROS service type to filter for '
                                        "(e.g. 'rcl_interfaces/srv/ListParameters')")
    p = verbs.add_parser('call', help='Call a service')
    p.add_argument('service_name', help="Name of the ROS service to call to (e.g. "
                                        "'/add_two_ints')")
    p.add_argument('service_type', help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    group = p.add_mutually_exclusive_group()
    group.add_argument('values', nargs='?', default='{}',
                       help="Values to fill the service request with in YAML format (e.g. "
                            "'{a: 1, b: 2}'), otherwise the request has default values")
    group.add_argument('--stdin', action='store_true', help='Read values from standard input')
    p.add_argument('-r', '--rate', metavar='N', type=bounded_positive('rate', MIN_RATE, MAX_RATE),
                   default=None,
                   help='Repeat the call at a specific rate in Hz')
    p.add_argument('--spin-time', type=float, default=0.5, metavar='S', help=argparse.SUPPRESS)
    p.set_defaults(handler=_cmd_call)
