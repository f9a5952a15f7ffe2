"""``kin_ros param list|get|set|describe|delete|dump|load``: ros2cli's ``ros2 param``.

Each verb calls the node's ``rcl_interfaces`` parameter services (``<node>/list_parameters``,
``get_parameters``, ``set_parameters``, ``describe_parameters``). ``dump`` prints YAML that
``--ros-args --params-file`` accepts (``/ns/node: ros__parameters: ...``, dotted names nested)
and ``load`` sets the parameters of such a file. A node that is not on the graph is ``Node not
found`` and one that does not answer within ``--service-timeout`` a one-line error (exit status
1). The nodes are looked up in the graph daemon's graph, and ``list`` has the daemon call
``list_parameters`` (its clients are already matched), unless ``--no-daemon``.

Here: the parser and list, get, set, delete, describe; ``param_file`` runs dump and load,
``param_client`` makes the service calls, ``param_values`` converts ``ParameterValue``s.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from kin_ros.commands import param_file
from kin_ros.commands.common import CommandError, close_names
from kin_ros.commands.param_client import DirectParams, add_node_arguments, find_node
from kin_ros.commands.param_file import nest_parameters
from kin_ros.commands.param_values import (
    TYPE_NAMES,
    coerce_to_declared,
    parameter_value_from_text,
    parameter_value_to_python,
    python_to_parameter_value,
)

__all__ = ['add_param_parser', 'parameter_value_to_python', 'nest_parameters',
           'parameter_value_from_text', 'python_to_parameter_value']


def _list_names(direct: DirectParams, ns: argparse.Namespace, node: str) -> list[str]:
    """``node``'s parameter names: through the daemon when one runs, else directly."""
    if not ns.no_daemon:
        from kin_ros.commands.daemon import DaemonClient
        client = DaemonClient(timeout=ns.service_timeout + 5.0)
        if client.identity() is not None:
            answer = client.call('list_parameters', node, list(ns.param_prefixes),
                                 ns.service_timeout)
            if isinstance(answer, dict) and 'names' in answer:
                return list(answer['names'])
            if isinstance(answer, dict) and 'error' in answer:
                raise CommandError(answer['error'])
    return direct.params(node).list(ns.param_prefixes)


def _cmd_list(ns: argparse.Namespace) -> int:
    import re

    from kin_ros.commands.graph_view import graph_snapshot
    try:
        pattern = re.compile(ns.filter[0]) if ns.filter else None
    except re.error as err:
        raise CommandError(f'--filter {ns.filter[0]!r} is not a regular expression: {err}') \
            from None
    if ns.node_name:
        targets = [find_node(ns)]
    else:
        g = graph_snapshot(ns)
        services = g.service_types()
        targets = [n for n in g.node_names(ns.include_hidden_nodes)
                   if f'{n}/list_parameters' in services]
    with DirectParams(ns) as direct:
        for node in targets:
            try:
                names = _list_names(direct, ns, node)
            except CommandError as err:
                if ns.node_name:
                    raise
                print(err, file=sys.stderr)
                continue
            if pattern is not None:
                names = [n for n in names if pattern.match(n)]
            if not ns.node_name and names:
                print(f'{node}:')
            types = {}
            if ns.param_type and names:
                types = {d.name: TYPE_NAMES.get(d.type, str(d.type))
                         for d in direct.params(node).describe(names)}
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


def _shown(value: Any, field: str) -> Any:
    """Return the value as ros2cli prints it: numeric arrays as lists (``[0.0, 1.0]``)."""
    v = getattr(value, field)
    return v.tolist() if hasattr(v, 'tolist') else (list(v) if value.type >= 6 else v)


def _cmd_get(ns: argparse.Namespace) -> int:
    full = find_node(ns)
    with DirectParams(ns) as direct:
        params = direct.params(full)
        values = params.get([ns.parameter_name])
        if not values:   # ros2cli: the node refused the request (undeclared parameter)
            print('Parameter not set', file=sys.stderr)
            close = close_names(ns.parameter_name, params.list())
            if close:
                print(f"{full} has no parameter '{ns.parameter_name}' (did you mean "
                      f"{', '.join(close)}?)", file=sys.stderr)
            return 1
        value = values[0]
        if value.type == 0:
            print('Parameter not set.')
            return 0
        if value.type not in _LABELS:
            raise CommandError(f"Unknown parameter type '{value.type}'")
        label, field = _LABELS[value.type]
        shown = _shown(value, field)
        print(shown if ns.hide_type else f'{label} {shown}')
    return 0


def _cmd_set(ns: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    pairs = ns.params_and_values
    if len(pairs) % 2:
        raise CommandError('Parameters must be provided as name/value pairs: name value '
                           f'[name value ...]. Got {len(pairs)} argument(s).')
    pairs = list(zip(pairs[::2], pairs[1::2]))
    values = [parameter_value_from_text(text) for _, text in pairs]
    full = find_node(ns)
    with DirectParams(ns) as direct:
        params = direct.params(full)
        declared = {d.name: d.type for d in params.describe([n for n, _ in pairs])}
        parameters = [Parameter(name=name, value=coerce_to_declared(value, declared.get(name, 0)))
                      for (name, _), value in zip(pairs, values)]
        results = params.set(parameters)
    return _report_set(pairs, results, 'Set parameter successful', 'Setting parameter failed')


def _report_set(pairs: list, results: list, ok: str, failed_text: str,
                prefix_one: bool = False) -> int:
    failed = 0
    for (name, _), result in zip(pairs, results):
        prefix = f'{name}: ' if len(pairs) > 1 or prefix_one else ''
        reason = f': {result.reason}' if result.reason else ''
        if result.successful:
            print(prefix + ok + reason)
        else:
            failed += 1
            print(prefix + failed_text + reason, file=sys.stderr)
    return 1 if failed else 0


def _cmd_delete(ns: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter, ParameterValue
    full = find_node(ns)
    with DirectParams(ns) as direct:
        results = direct.params(full).set([Parameter(name=ns.parameter_name,
                                                     value=ParameterValue(type=0))])
    return _report_set([(ns.parameter_name, None)], results, 'Deleted parameter successfully',
                       'Deleting parameter failed')


def _cmd_describe(ns: argparse.Namespace) -> int:
    full = find_node(ns)
    with DirectParams(ns) as direct:
        descriptors = direct.params(full).describe(list(ns.parameter_names))
    for d in descriptors:
        print('Parameter name:', d.name)
        print('  Type:', TYPE_NAMES.get(d.type, str(d.type)))
        if d.description:
            print('  Description:', d.description)
        print('  Constraints:')
        if d.read_only:
            print('    Read only: true')
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if ranges:
            print('    Min value:', ranges[0].from_value)
            print('    Max value:', ranges[0].to_value)
            if ranges[0].step:
                print('    Step:', ranges[0].step)
        if d.additional_constraints:
            print('    Additional constraints:', d.additional_constraints)
    return 0


def add_param_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros param ...`` (ros2cli's ``ros2 param``)."""
    param = sub.add_parser('param', help="list, get, set, describe, delete, dump and load a "
                                         "node's parameters (ros2 param)")
    verbs = param.add_subparsers(dest='verb', required=True, metavar='VERB')
    p = verbs.add_parser('list', help='Output a list of available parameters')
    add_node_arguments(p, optional=True)
    p.add_argument('--filter', nargs=1, metavar='REGEX',
                   help='Only parameters matching the regex expression will be showed. '
                        'Supports `re` regex syntax.')
    p.add_argument('--param-prefixes', nargs='+', default=[],
                   help='Only list parameters with the provided prefixes')
    p.add_argument('--param-type', action='store_true',
                   help='Print parameter types with parameter names')
    p.set_defaults(handler=_cmd_list)
    p = verbs.add_parser('get', help='Get parameter')
    add_node_arguments(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('--hide-type', action='store_true', help='Hide the type information')
    p.set_defaults(handler=_cmd_get)
    p = verbs.add_parser('set', help='Set parameter')
    add_node_arguments(p)
    p.add_argument('params_and_values', nargs='+', metavar='name value',
                   help='Parameter name and value pair(s): name value [name value ...]')
    p.set_defaults(handler=_cmd_set)
    p = verbs.add_parser('delete', help='Delete parameter')
    add_node_arguments(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.set_defaults(handler=_cmd_delete)
    p = verbs.add_parser('describe', help='Show descriptive information about declared '
                                          'parameters')
    add_node_arguments(p)
    p.add_argument('parameter_names', nargs='+', help='Names of the parameters')
    p.set_defaults(handler=_cmd_describe)
    p = verbs.add_parser('dump', help='Print the parameters of a node as a --params-file YAML')
    add_node_arguments(p)
    p.set_defaults(handler=param_file.cmd_dump)
    p = verbs.add_parser('load', help='Load parameter file for a node')
    add_node_arguments(p, timeout=1.0)
    p.add_argument('parameter_file', help='Parameter file')
    p.add_argument('--no-use-wildcard', action='store_true',
                   help="Do not load parameters in the '/**' namespace into the node")
    p.set_defaults(handler=param_file.cmd_load)
