"""``kin_ros param list|get|set|dump``: ros2cli's ``ros2 param`` on a pip-only ROS.

Each verb calls the node's ``rcl_interfaces`` parameter services (``<node>/list_parameters``,
``get_parameters``, ``set_parameters``, ``describe_parameters``). ``dump`` prints YAML that
``--ros-args --params-file`` accepts (``/ns/node: ros__parameters: ...``, dotted names nested).
A node that is not on the graph, or that does not answer within ``--service-timeout``, is a
one-line error (exit status 1).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from kin_ros.commands.common import CommandError, close_names

__all__ = ['add_param_parser', 'parameter_value_to_python', 'nest_parameters']

SERVICE_TIMEOUT = 5.0

_TYPE_NAMES = {1: 'boolean', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte array',
               6: 'boolean array', 7: 'integer array', 8: 'double array', 9: 'string array',
               0: 'not set'}


def nest_parameters(values: dict[str, Any]) -> dict[str, Any]:
    """Nest dotted parameter names (``a.b.c``) as ``ros2 param dump`` writes them.

    A name that would clash with another one's group (both ``a`` and ``a.b``) stays flat.
    """
    out: dict[str, Any] = {}
    for name in sorted(values):
        *groups, leaf = name.split('.')
        d: Any = out
        for part in groups:
            d = d.setdefault(part, {}) if isinstance(d, dict) else None
            if not isinstance(d, dict):
                break
        if isinstance(d, dict) and leaf not in d:
            d[leaf] = values[name]
        else:
            out[name] = values[name]
    return out


def parameter_value_to_python(value: Any) -> Any:
    """Return the Python value of an ``rcl_interfaces/msg/ParameterValue`` (arrays as lists)."""
    fields = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
              5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
              8: 'double_array_value', 9: 'string_array_value'}
    field = fields.get(value.type)
    if field is None:
        return None
    v = getattr(value, field)
    if value.type == 5:
        return [b[0] if isinstance(b, bytes) else int(b) for b in v]
    return list(v) if value.type > 5 else v


#: Seconds before a parameter request without an answer is sent again (the requests are
#: idempotent: a get reads, a set sets the same value again).
RESEND_S = 2.0


class _Params:
    """Calls of one node's parameter services from a ``CliNode``, with timeouts."""

    def __init__(self, cli: Any, node: str, timeout: float):
        self.cli, self.node, self.timeout = cli, node, timeout
        self._clients: dict[str, Any] = {}

    def call(self, srv_type: Any, service: str, request: Any) -> Any:
        name = f'{self.node}/{service}'
        client = self._clients.get(service)
        if client is None:
            client = self._clients[service] = self.cli.node.create_client(srv_type, name)
        if not self.cli.spin_until(client.service_is_ready, self.timeout):
            raise CommandError(f"node '{self.node}' does not offer {name} (waited "
                               f'{self.timeout:g} s): it may not have parameter services')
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


def _open(cli: Any, ns: argparse.Namespace) -> _Params:
    full = cli.require_node(ns.node_name, wait=ns.timeout,
                            include_hidden=getattr(ns, 'include_hidden_nodes', False))
    return _Params(cli, full, ns.service_timeout)


def _cmd_list(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph import CliNode
    with CliNode(ns) as cli:
        if ns.node_name:
            targets = [_open(cli, ns)]
        else:
            cli.settle()
            services = {s for s, _ in cli.node.get_service_names_and_types()}
            targets = [_Params(cli, n, ns.service_timeout)
                       for n in cli.node_names(ns.include_hidden_nodes)
                       if f'{n}/list_parameters' in services]
        for params in targets:
            try:
                names = params.list(ns.param_prefixes)
            except CommandError as err:
                if ns.node_name:
                    raise
                print(err, file=sys.stderr)
                continue
            if not ns.node_name:
                print(f'{params.node}:')
            types = {}
            if ns.param_type and names:
                types = {d.name: _TYPE_NAMES.get(d.type, str(d.type))
                         for d in params.describe(names)}
            for name in names:
                print(f'  {name}' + (f' (type: {types.get(name)})' if ns.param_type else ''))
    return 0


_LABELS = {1: ('Boolean value is:', 'bool_value'), 2: ('Integer value is:', 'integer_value'),
           3: ('Double value is:', 'double_value'), 4: ('String value is:', 'string_value'),
           5: ('Byte values are:', 'byte_array_value'),
           6: ('Boolean values are:', 'bool_array_value'),
           7: ('Integer values are:', 'integer_array_value'),
           8: ('Double values are:', 'double_array_value'),
           9: ('String values are:', 'string_array_value')}


def _cmd_get(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph import CliNode
    with CliNode(ns) as cli:
        params = _open(cli, ns)
        values = params.get([ns.parameter_name])
        if not values or values[0].type == 0:
            print('Parameter not set.')
            close = close_names(ns.parameter_name, params.list())
            if close:
                print(f"{params.node} has no parameter '{ns.parameter_name}' (did you mean "
                      f"{', '.join(close)}?)", file=sys.stderr)
            return 1
        value = values[0]
        if value.type not in _LABELS:
            raise CommandError(f"Unknown parameter type '{value.type}'")
        label, field = _LABELS[value.type]
        shown = getattr(value, field)
        print(shown if ns.hide_type else f'{label} {shown}')
    return 0


def _coerce(value: Any, declared: int) -> Any:
    """Make an integer (array) a double (array) when the parameter is declared double."""
    if declared == 3 and value.type == 2:
        value.type, value.double_value = 3, float(value.integer_value)
    elif declared == 8 and value.type == 7:
        value.type, value.double_array_value = 8, [float(v) for v in value.integer_array_value]
    return value


def _cmd_set(ns: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    from kin_ros.commands.graph import CliNode
    pairs = ns.params_and_values
    if len(pairs) % 2:
        raise CommandError('Parameters must be provided as name/value pairs: name value '
                           f'[name value ...]. Got {len(pairs)} argument(s).')
    pairs = list(zip(pairs[::2], pairs[1::2]))
    with CliNode(ns) as cli:
        params = _open(cli, ns)
        declared = {d.name: d.type for d in params.describe([n for n, _ in pairs])}
        parameters = [Parameter(name=name, value=_coerce(get_parameter_value(text),
                                                         declared.get(name, 0)))
                      for name, text in pairs]
        results = params.set(parameters)
    failed = 0
    for (name, _), result in zip(pairs, results):
        prefix = f'{name}: ' if len(pairs) > 1 else ''
        if result.successful:
            print(prefix + 'Set parameter successful' + (f': {result.reason}'
                                                        if result.reason else ''))
        else:
            failed += 1
            print(prefix + 'Setting parameter failed' + (f': {result.reason}'
                                                        if result.reason else ''),
                  file=sys.stderr)
    return 1 if failed else 0


def _cmd_dump(ns: argparse.Namespace) -> int:
    import yaml

    from kin_ros.commands.graph import CliNode
    with CliNode(ns) as cli:
        params = _open(cli, ns)
        names = params.list()
        values = params.get(names) if names else []
    flat = {n: parameter_value_to_python(v) for n, v in zip(names, values) if v.type != 0}
    doc = {params.node: {'ros__parameters': nest_parameters(flat)}}
    print(yaml.safe_dump(doc, default_flow_style=False), end='')
    return 0


def _node_args(p: argparse.ArgumentParser, optional: bool = False) -> None:
    p.add_argument('node_name', nargs='?' if optional else None, help='Name of the ROS node')
    p.add_argument('--include-hidden-nodes', action='store_true',
                   help='Consider hidden nodes as well')
    p.add_argument('--timeout', metavar='S', type=float, default=5.0,
                   help='Wait S seconds for the node to appear (default: 5)')
    p.add_argument('--service-timeout', metavar='S', type=float, default=SERVICE_TIMEOUT,
                   help='Wait S seconds for each parameter service call (default: 5)')
    p.add_argument('--spin-time', type=float, default=0.5, metavar='S',
                   help='Spin time in seconds to wait for discovery (default: 0.5)')


def add_param_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros param list|get|set|dump`` (ros2cli's ``ros2 param``)."""
    param = sub.add_parser('param', help="list, get, set and dump a node's parameters "
                                         '(ros2 param)')
    verbs = param.add_subparsers(dest='verb', required=True, metavar='VERB')
    p = verbs.add_parser('list', help='Output a list of available parameters')
    _node_args(p, optional=True)
    p.add_argument('--param-prefixes', nargs='+', default=[],
                   help='Only list parameters with the provided prefixes')
    p.add_argument('--param-type', action='store_true',
                   help='Print parameter types with parameter names')
    p.set_defaults(handler=_cmd_list)
    p = verbs.add_parser('get', help='Get parameter')
    _node_args(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('--hide-type', action='store_true', help='Hide the type information')
    p.set_defaults(handler=_cmd_get)
    p = verbs.add_parser('set', help='Set parameter')
    _node_args(p)
    p.add_argument('params_and_values', nargs='+', metavar='name value',
                   help='Parameter name and value pair(s): name value [name value ...]')
    p.set_defaults(handler=_cmd_set)
    p = verbs.add_parser('dump', help='Print the parameters of a node as a --params-file YAML')
    _node_args(p)
    p.set_defaults(handler=_cmd_dump)
